//! Running experiment files (`run`, `reproduce`) and printing what they produced.

use super::args::Common;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use tempo::figures::DrawnFigure;
use tempo::output::ExperimentOutput;
use tempo::output::console::{
    render_closed_loop_table, render_sampled_table, render_summary, render_table, render_uncovered,
};
use tempo::output::report::{ReportHeader, ReportSection, write_report};
use tempo::plan::estimate::work_units;
use tempo::plan::shards::{Shard, ShardRun};
use tempo::plan::{Experiment, Override, experiment_files, validate};
use tempo::run::shards::fragment_path;
use tempo::run::{RunOptions, merge_experiment, run_experiment};

pub fn paper_experiments(dir: &Path) -> Result<Vec<PathBuf>> {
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

/// The command behind a run, as a report's header names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Invocation {
    Run,
    Reproduce,
}

/// The command line that produced an experiment's results, as the reader would type it.
fn command_line(
    invocation: Invocation,
    exp: &Experiment,
    quick: bool,
    rows: Option<&[usize]>,
) -> String {
    let mut line = match invocation {
        Invocation::Reproduce => "tempo reproduce".to_string(),
        Invocation::Run => format!("tempo run {}", exp.file.display()),
    };
    if quick {
        line += " --quick";
    }
    if let Some(rows) = rows {
        let list: Vec<String> = rows.iter().map(usize::to_string).collect();
        line += &format!(" --rows {}", list.join(","));
    }
    // The `--set` overrides, as the experiment (and run.json) records them.
    for o in &exp.overrides {
        line += &format!(" --set {o}");
    }
    line
}

pub fn run_files(
    files: &[PathBuf],
    quick: bool,
    rows: Option<Vec<usize>>,
    overrides: &[Override],
    common: &Common,
    invocation: Invocation,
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
        // A bar on a terminal, a line a minute in a log.
        show_progress: true,
        rows,
        resume: common.resume,
        shard: None,
        share_builds: !common.build_rows_apart,
        controller_format: common.controller_format,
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
        if let Some(uncovered) = render_uncovered(rows) {
            println!("{uncovered}");
        }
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
        let section = section(exp, output);
        let command = command_line(invocation, exp, quick, options.rows.as_deref());
        write_experiment_report(&options.out_dir, &section, command, quick)?;
        println!();
        sections.push(section);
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

pub fn section(exp: &Experiment, output: ExperimentOutput) -> ReportSection {
    let given_bound = tempo::output::given_bound::given_bound_section(&exp.config, &output.rows);
    ReportSection {
        name: exp.name.clone(),
        title: exp.config.title.clone(),
        file: exp.file.display().to_string(),
        notes: exp.config.notes.clone(),
        rows: output.rows,
        figures: output.figures,
        sensitivity: exp.config.sensitivity.as_ref().map(|s| s.within.clone()),
        given_bound,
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

/// The report of one experiment, `<out>/<experiment>/REPORT.md`, headed by `command`.
pub fn write_experiment_report(
    out: &Path,
    section: &ReportSection,
    command: String,
    quick: bool,
) -> Result<()> {
    let report = out.join(&section.name).join("REPORT.md");
    let header = ReportHeader {
        command,
        quick,
        single: true,
    };
    write_report(&report, std::slice::from_ref(section), &header)
        .with_context(|| format!("cannot write {}", report.display()))?;
    println!("report written to {}", report.display());
    Ok(())
}

/// Where each figure went, or why it was not drawn.
pub fn print_figures(out: &Path, exp: &Experiment, figures: &[DrawnFigure]) {
    for f in figures {
        let path = out.join(&exp.name).join(&f.file);
        match &f.skipped {
            None => println!("figure written to {}", path.display()),
            Some(reason) => eprintln!("figure {} not drawn: {reason}", path.display()),
        }
    }
}
