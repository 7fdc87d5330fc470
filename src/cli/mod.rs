//! The `tempo` command line: its arguments, and one function per command.

mod args;
mod bench;
mod check;
mod run_files;
mod system;

pub use args::Cli;

use anyhow::{Context, Result, bail};
use args::Command;
use run_files::{
    Invocation, paper_experiments, print_figures, run_files, section, write_experiment_report,
};
use tempo::output::report::{ReportHeader, write_report};
use tempo::output::{redraw_figures, tune::tune_table};
use tempo::plan::schema::TuneConfig;
use tempo::plan::{Experiment, experiment_files};
use tempo::run::{simulate_controller_file, tune_experiment};

/// A closed loop of `tempo simulate` that ended other than in the target within its bound:
/// the command exits with [`SimulationFailed::EXIT_CODE`].
#[derive(Debug, thiserror::Error)]
#[error("the closed loop did not succeed")]
pub struct SimulationFailed;

impl SimulationFailed {
    pub const EXIT_CODE: u8 = 3;
}

/// Runs the command the line names.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reproduce {
            quick,
            experiments,
            common,
        } => {
            let files = paper_experiments(&experiments)?;
            let sections = run_files(&files, quick, None, &[], &common, Invocation::Reproduce)?;
            if common.shard.is_some() {
                return Ok(()); // the report is written by the merge
            }
            let report = common.out.join("REPORT.md");
            let header = ReportHeader {
                command: format!("tempo reproduce{}", if quick { " --quick" } else { "" }),
                quick,
                single: false,
            };
            write_report(&report, &sections, &header)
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
            run_files(&files, quick, rows, &set, &common, Invocation::Run).map(|_| ())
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
            let config = TuneConfig {
                row,
                budget,
                candidates,
                search,
            };
            let outcome = tune_experiment(&exp, &config, quick, &out, true)?;
            print!("{}", tune_table(&outcome));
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
            let run = simulate_controller_file(&controller, &from, substep, max_steps)?;
            print!("{}", run.text);
            if !run.outcome.is_success() {
                // A script tells a run that failed from a command that could not run.
                eprintln!(
                    "the closed loop did not succeed: it {}",
                    run.outcome.describe()
                );
                return Err(SimulationFailed.into());
            }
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
            let quick_flag = if quick { " --quick" } else { "" };
            let mut sections = Vec::new();
            for file in &files {
                let exp = Experiment::load(file)?;
                let output = redraw_figures(&exp, &out, quick)?;
                print_figures(&out, &exp, &output.figures);
                let section = section(&exp, output);
                // Each experiment's own report, beside its rows.
                let command = format!(
                    "tempo figures {}{quick_flag}, from the rows of an earlier run",
                    file.display()
                );
                write_experiment_report(&out, &section, command, quick)?;
                sections.push(section);
            }
            if whole_report {
                let report = out.join("REPORT.md");
                let header = ReportHeader {
                    command: format!("tempo figures{quick_flag}, from the rows of an earlier run"),
                    quick,
                    single: false,
                };
                write_report(&report, &sections, &header)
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
            None => bench::bench(json, &out, targets),
        },
        Command::Check {
            files,
            quick,
            set,
            shards,
            force,
        } => check::check(&files, quick, &set, shards, force),
        Command::System { file } => system::system(&file),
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
