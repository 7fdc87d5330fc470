//! The `tempo` command line.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use tempo::experiment::report::{ReportSection, write_report};
use tempo::experiment::results::{render_closed_loop_table, render_sampled_table, render_summary};
use tempo::experiment::shard::{Shard, ShardRun, fragment_path};
use tempo::experiment::simulate_controller_file;
use tempo::experiment::{
    Experiment, ExperimentOutput, Override, RunOptions, experiment_files, merge_experiment,
    redraw_figures, render_table, run_experiment, validate, work_units,
};
use tempo::figures::DrawnFigure;

#[derive(Parser)]
#[command(
    name = "tempo",
    version,
    about = "Symbolic optimal control with temporal abstractions"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every experiment that regenerates a table of the paper.
    Reproduce {
        /// Coarser settings (each experiment's `[quick]` section), for a fast check.
        #[arg(long)]
        quick: bool,
        /// Folder of experiment files.
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Run experiment files.
    Run {
        /// Experiment files (TOML).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Coarser settings (each experiment's `[quick]` section), for a fast check.
        #[arg(long)]
        quick: bool,
        /// Run only these rows (1-based, comma-separated); rows.csv then holds only them.
        #[arg(long, value_delimiter = ',')]
        rows: Option<Vec<usize>>,
        /// Set a key of the files to a TOML value, as if the file said it (repeatable):
        /// `--set state.cell_size=[0.1,0.1,0.2]`, `--set rows[2].samples=50`. The same checks
        /// apply; run.json records it. Results go to the same folder: add --out to keep
        /// the committed ones.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        #[command(flatten)]
        common: Common,
    },
    /// Load an exported controller and run one closed loop, printing the trajectory.
    Simulate {
        /// The controller's JSON header (results/<experiment>/controllers/rowNN.json).
        #[arg(long)]
        controller: PathBuf,
        /// Start state, comma-separated (e.g. 0.4,0.4,0).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        from: Vec<f64>,
        /// RK4 substep of the simulation [s].
        #[arg(long, default_value_t = 0.001)]
        substep: f64,
        /// Sampling instants after which the run stops (step limit).
        #[arg(long, default_value_t = 100_000)]
        max_steps: u32,
    },
    /// Search timestep sets within an action budget for the lowest guarantee on one row's
    /// system, grid and specification; prints every set evaluated and writes tune.csv and
    /// tune.json beside the experiment's results.
    Tune {
        /// The experiment file (TOML).
        file: PathBuf,
        /// Label of the row whose system, grid, specification and growth bound are used.
        #[arg(long)]
        row: String,
        /// At most this many actions (inputs x timesteps) per set; the input grid of a set
        /// is resized to it.
        #[arg(long)]
        budget: usize,
        /// Candidate timesteps [s], comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        candidates: Vec<f64>,
        /// `greedy` (forward selection) or `exhaustive` (every subset within the budget).
        #[arg(long, default_value = "greedy", value_parser = parse_search)]
        search: tempo::experiment::tune::Search,
        /// Coarser settings (the experiment's `[quick]` section).
        #[arg(long)]
        quick: bool,
        /// Set a key of the file to a TOML value, as `tempo run --set` does (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        /// Results folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Redraw the figures (and the report) from the rows of a previous run, running nothing.
    Figures {
        /// Experiment files; every paper experiment (and REPORT.md) when none is given.
        files: Vec<PathBuf>,
        /// Read the results of a `--quick` run (each experiment's `[quick]` settings).
        #[arg(long)]
        quick: bool,
        /// Folder of the experiment files.
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
        /// Results folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Measure the performance targets, each in a process of its own, and write
    /// results/bench.md with the scaling figure.
    Bench {
        /// Also write the measurements as JSON: a list of
        /// {"target", "measured", "limit", "unit", "met"}.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Folder for bench.md and scaling.svg (written when every target runs).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Run only these targets (comma-separated).
        #[arg(long, value_delimiter = ',')]
        targets: Option<Vec<String>>,
        /// Run one target in this process and print its report as JSON (what the parent
        /// process spawns).
        #[arg(long, hide = true)]
        child: Option<String>,
    },
    /// List the experiments of a folder and their rows.
    List {
        /// Folder of the experiment files.
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
}

#[derive(clap::Args)]
struct Common {
    /// Run even when a row's estimated memory exceeds what the machine has available.
    #[arg(long)]
    force: bool,
    /// Keep the finished rows of a previous run (rows.jsonl) whose settings are unchanged,
    /// and run only the others.
    #[arg(long)]
    resume: bool,
    /// Results folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard I of N of the rows (balanced by estimated cost) and leave them in
    /// <out>/<experiment>/shards/ for --merge; `slurm` takes I and N from the task of a
    /// SLURM job array.
    #[arg(long, value_name = "I/N|slurm", conflicts_with = "merge")]
    shard: Option<String>,
    /// Assemble the results of the finished shards of a sharded run into the files, figures
    /// (and report) a single run writes, running nothing.
    #[arg(long)]
    merge: bool,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The whole chain on one line, without a backtrace: these are the user's errors.
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reproduce {
            quick,
            experiments,
            common,
        } => {
            let files = paper_experiments(&experiments)?;
            let sections = run_files(&files, quick, None, &[], &common)?;
            if common.shard.is_some() {
                return Ok(()); // the report is written by the merge
            }
            let report = common.out.join("REPORT.md");
            write_report(&report, &sections, quick)
                .with_context(|| format!("cannot write {}", report.display()))?;
            println!("report written to {}", report.display());
            Ok(())
        }
        Command::Run {
            files,
            quick,
            rows,
            set,
            common,
        } => {
            if let Some(r) = &rows
                && r.contains(&0)
            {
                bail!("--rows counts from 1");
            }
            if rows.is_some() && (common.shard.is_some() || common.merge) {
                bail!("--rows cannot be combined with --shard or --merge: shards split all rows");
            }
            run_files(&files, quick, rows, &set, &common).map(|_| ())
        }
        Command::Tune {
            file,
            row,
            budget,
            candidates,
            search,
            quick,
            set,
            out,
        } => {
            let exp = Experiment::load_with(&file, &set)?;
            let config = tempo::experiment::config::TuneConfig {
                row,
                budget,
                candidates,
                search,
            };
            let outcome = tempo::experiment::runner::tune_experiment(
                &exp,
                &config,
                quick,
                &out,
                std::io::stderr().is_terminal(),
            )?;
            print!("{}", tempo::experiment::tune::tune_table(&outcome));
            println!(
                "search written to {}",
                out.join(&exp.name).join("tune.csv").display()
            );
            Ok(())
        }
        Command::Simulate {
            controller,
            from,
            substep,
            max_steps,
        } => {
            if !(substep.is_finite() && substep > 0.0) {
                bail!("--substep must be positive, found {substep}");
            }
            if max_steps == 0 {
                bail!("--max-steps must be at least 1");
            }
            print!(
                "{}",
                simulate_controller_file(&controller, &from, substep, max_steps)?
            );
            Ok(())
        }
        Command::Figures {
            files,
            quick,
            experiments,
            out,
        } => {
            let whole_report = files.is_empty();
            let files = if whole_report {
                paper_experiments(&experiments)?
            } else {
                files
            };
            let options = RunOptions {
                quick,
                out_dir: out.clone(),
                show_progress: false,
                rows: None,
                resume: true,
                shard: None,
            };
            let mut sections = Vec::new();
            for file in &files {
                let exp = Experiment::load(file)?;
                let output = redraw_figures(&exp, &options)?;
                print_figures(&options.out_dir, &exp, &output.figures);
                sections.push(section(&exp, output));
            }
            if whole_report {
                let report = out.join("REPORT.md");
                write_report(&report, &sections, quick)
                    .with_context(|| format!("cannot write {}", report.display()))?;
                println!("report written to {}", report.display());
            }
            Ok(())
        }
        Command::Bench {
            json,
            out,
            targets,
            child,
        } => match child {
            Some(target) => {
                let report = tempo::bench::run_target(&target)?;
                println!("{}", serde_json::to_string(&report)?);
                Ok(())
            }
            None => bench(json, &out, targets),
        },
        Command::List { experiments } => {
            for file in experiment_files(&experiments)
                .with_context(|| format!("cannot read folder {}", experiments.display()))?
            {
                let exp = Experiment::load(&file)?;
                let mark = if exp.config.paper { " (paper)" } else { "" };
                println!("{}{}: {}", exp.name, mark, exp.config.title);
                for i in 0..exp.config.rows.len() {
                    println!("  {}", exp.row_label(i));
                }
            }
            Ok(())
        }
    }
}

fn parse_search(text: &str) -> Result<tempo::experiment::tune::Search, String> {
    match text {
        "greedy" => Ok(tempo::experiment::tune::Search::Greedy),
        "exhaustive" => Ok(tempo::experiment::tune::Search::Exhaustive),
        other => Err(format!(
            "expected `greedy` or `exhaustive`, found `{other}`"
        )),
    }
}

fn parse_override(text: &str) -> Result<Override, String> {
    Override::parse(text)
}

fn paper_experiments(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for file in
        experiment_files(dir).with_context(|| format!("cannot read folder {}", dir.display()))?
    {
        if Experiment::load(&file)?.config.paper {
            out.push(file);
        }
    }
    if out.is_empty() {
        bail!(
            "no experiment in {} is marked `paper = true`",
            dir.display()
        );
    }
    Ok(out)
}

fn run_files(
    files: &[PathBuf],
    quick: bool,
    rows: Option<Vec<usize>>,
    overrides: &[Override],
    common: &Common,
) -> Result<Vec<ReportSection>> {
    if let Some(n) = common.threads {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    // Every file is checked before any work starts.
    let mut experiments = Vec::new();
    for file in files {
        let exp = Experiment::load_with(file, overrides)?;
        validate(&exp, quick, common.force)?;
        if let Some(r) = rows.as_ref().and_then(|r| r.iter().max())
            && *r > exp.config.rows.len()
        {
            bail!(
                "--rows {r}: {} has {} rows",
                file.display(),
                exp.config.rows.len()
            );
        }
        experiments.push(exp);
    }
    let options = RunOptions {
        quick,
        out_dir: common.out.clone(),
        show_progress: std::io::stderr().is_terminal(),
        rows,
        resume: common.resume,
        shard: None,
    };
    // A shard's share of every experiment, from the same assignment every shard computes.
    let shards = match &common.shard {
        Some(text) => {
            let shard = Shard::parse(text, |name| std::env::var(name).ok())?;
            let units = work_units(&experiments, quick)?;
            Some(ShardRun::plan(&units, experiments.len(), shard))
        }
        None => None,
    };
    let mut sections = Vec::new();
    for (i, exp) in experiments.iter().enumerate() {
        if let Some(plans) = &shards {
            let plan = &plans[i];
            let options = RunOptions {
                shard: Some(plan.clone()),
                ..options.clone()
            };
            let output = run_experiment(exp, &options)?;
            println!(
                "shard {}: {} of the rows of {} written to {}",
                plan.shard,
                output.rows.len(),
                exp.name,
                fragment_path(&options.out_dir.join(&exp.name), plan.shard).display()
            );
            continue;
        }
        let output = if common.merge {
            merge_experiment(exp, &options)?
        } else {
            run_experiment(exp, &options)?
        };
        let rows = &output.rows;
        let title = format!(
            "{}{}",
            exp.config.title,
            if quick { " (quick settings)" } else { "" }
        );
        println!("{}", render_table(&title, rows));
        if let Some(audit) = render_sampled_table(rows) {
            println!("{audit}");
        }
        if let Some(closed_loop) = render_closed_loop_table(rows) {
            println!("{closed_loop}");
        }
        println!(
            "rows written to {}",
            options.out_dir.join(&exp.name).join("rows.csv").display()
        );
        print_figures(&options.out_dir, exp, &output.figures);
        println!();
        sections.push(section(exp, output));
    }
    if sections.len() > 1 {
        let all: Vec<(String, Vec<_>)> = sections
            .iter()
            .map(|s| (s.name.clone(), s.rows.clone()))
            .collect();
        println!("{}", render_summary(&all));
    }
    Ok(sections)
}

fn section(exp: &Experiment, output: ExperimentOutput) -> ReportSection {
    ReportSection {
        name: exp.name.clone(),
        title: exp.config.title.clone(),
        file: exp.file.display().to_string(),
        notes: exp.config.notes.clone(),
        rows: output.rows,
        figures: output.figures,
        sensitivity: exp.config.sensitivity.as_ref().map(|s| s.within.clone()),
        tune: output.tune.map(|t| {
            (
                exp.config
                    .tune
                    .as_ref()
                    .map(|c| c.row.clone())
                    .unwrap_or_default(),
                t,
            )
        }),
    }
}

/// Where each figure went, or why it was not drawn.
fn print_figures(out: &Path, exp: &Experiment, figures: &[DrawnFigure]) {
    for f in figures {
        let path = out.join(&exp.name).join(&f.file);
        match &f.skipped {
            None => println!("figure written to {}", path.display()),
            Some(reason) => eprintln!("figure {} not drawn: {reason}", path.display()),
        }
    }
}

/// Runs the benchmark targets, one child process each, and reports them.
fn bench(json: Option<PathBuf>, out: &Path, targets: Option<Vec<String>>) -> Result<()> {
    use tempo::bench::{Measurement, TARGETS, TargetReport, render_markdown};
    let all = targets.is_none();
    let targets: Vec<String> =
        targets.unwrap_or_else(|| TARGETS.iter().map(|t| t.to_string()).collect());
    for t in &targets {
        if !TARGETS.contains(&t.as_str()) {
            bail!("unknown benchmark target `{t}`; the targets are {TARGETS:?}");
        }
    }
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let started = tempo::experiment::provenance::now_utc();
    let commit = tempo::experiment::provenance::git_commit(Path::new("."), out)
        .unwrap_or_else(|| "unknown".into());
    let mut measurements: Vec<Measurement> = Vec::new();
    let mut scaling = Vec::new();
    for t in &targets {
        let spinner = if std::io::stderr().is_terminal() {
            indicatif::ProgressBar::new_spinner()
        } else {
            indicatif::ProgressBar::hidden()
        };
        spinner.set_message(format!("bench: {t}"));
        spinner.enable_steady_tick(std::time::Duration::from_millis(200));
        let output = std::process::Command::new(&exe)
            .args(["bench", "--child", t])
            .output()
            .with_context(|| format!("cannot start the `{t}` benchmark"))?;
        spinner.finish_and_clear();
        if !output.status.success() {
            bail!(
                "the `{t}` benchmark failed: {}",
                String::from_utf8_lossy(&output.stderr).trim()
            );
        }
        let report: TargetReport = serde_json::from_slice(&output.stdout)
            .with_context(|| format!("the `{t}` benchmark printed no report"))?;
        for m in &report.measurements {
            println!(
                "{:<52} {:>12} {:<12} limit {:>10}  {}",
                m.target,
                tempo::bench::number(m.measured),
                m.unit,
                tempo::bench::number(m.limit),
                if m.met { "met" } else { "NOT MET" }
            );
        }
        measurements.extend(report.measurements);
        scaling.extend(report.scaling);
    }
    if let Some(path) = json {
        let list: Vec<serde_json::Value> = measurements
            .iter()
            .map(|m| {
                serde_json::json!({
                    "target": m.target,
                    "measured": m.measured,
                    "limit": m.limit,
                    "unit": m.unit,
                    "met": m.met,
                })
            })
            .collect();
        std::fs::write(&path, serde_json::to_string_pretty(&list)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if all {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let machine = tempo::experiment::provenance::Machine::this();
        let mut md = String::from("# tempo: performance targets\n\n");
        md += &format!(
            "Generated by `cargo run --release -- bench` ({started}), each target in a process \
             of its own, on {} ({} threads, {:.1} GiB), crate {} at commit {}.\n\n",
            machine.cpu_model,
            rayon::current_num_threads(),
            machine.memory_bytes as f64 / 1073741824.0,
            env!("CARGO_PKG_VERSION"),
            commit
        );
        md += &render_markdown(&measurements);
        if !scaling.is_empty() {
            let svg = tempo::figures::scaling::render(
                &scaling,
                "Vehicle, 49 actions at 0.3 s: growth-bound build against grid size",
            )?;
            std::fs::write(out.join("scaling.svg"), svg)
                .with_context(|| format!("cannot write {}", out.join("scaling.svg").display()))?;
            md += "\n| cells | transitions | build s | solve s | peak MB, build and solve |\n\
                   | --- | --- | --- | --- | --- |\n";
            for p in &scaling {
                md += &format!(
                    "| {} | {} | {:.3} | {:.3} | {:.0} |\n",
                    p.cells,
                    p.transitions,
                    p.build_s,
                    p.solve_s,
                    p.peak_bytes as f64 / 1e6
                );
            }
            md += "\n![Scaling](scaling.svg)\n";
        }
        let path = out.join("bench.md");
        std::fs::write(&path, md).with_context(|| format!("cannot write {}", path.display()))?;
        println!("written to {}", path.display());
    }
    Ok(())
}
