//! The `tempo` command line.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use tempo::experiment::results::render_sampled_table;
use tempo::experiment::{
    Experiment, RunOptions, experiment_files, render_table, run_experiment, validate,
};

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
        #[arg(long)]
        quick: bool,
        #[command(flatten)]
        common: Common,
    },
    /// List the experiments of a folder and their rows.
    List {
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
}

#[derive(clap::Args)]
struct Common {
    /// Results folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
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
            run_files(&files, quick, &common)
        }
        Command::Run {
            files,
            quick,
            common,
        } => run_files(&files, quick, &common),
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

fn run_files(files: &[PathBuf], quick: bool, common: &Common) -> Result<()> {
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
        let exp = Experiment::load(file)?;
        validate(&exp, quick)?;
        experiments.push(exp);
    }
    let options = RunOptions {
        quick,
        out_dir: common.out.clone(),
        show_progress: std::io::stderr().is_terminal(),
    };
    for exp in &experiments {
        let rows = run_experiment(exp, &options)?;
        let title = format!(
            "{}{}",
            exp.config.title,
            if quick { " (quick settings)" } else { "" }
        );
        println!("{}", render_table(&title, &rows));
        if let Some(audit) = render_sampled_table(&rows) {
            println!("{audit}");
        }
        println!(
            "rows written to {}\n",
            options.out_dir.join(&exp.name).join("rows.csv").display()
        );
    }
    Ok(())
}
