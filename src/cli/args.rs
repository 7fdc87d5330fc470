//! The command line as clap reads it: the commands and their flags. Flags that take
//! numbers accept a leading minus, so that a negative value reaches tempo's own check and
//! its message instead of being read as an unknown flag.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use tempo::plan::Override;
use tempo::plan::search::Search;
use tempo::run::ControllerFormat;

#[derive(Parser)]
#[command(
    name = "tempo",
    version,
    about = "Symbolic optimal control with temporal abstractions"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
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
        #[arg(long, default_value_t = 0.001, allow_hyphen_values = true)]
        substep: f64,
        /// Sampling instants after which the run stops (step limit).
        #[arg(long, default_value_t = 100_000, allow_hyphen_values = true)]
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
        #[arg(long, allow_hyphen_values = true)]
        budget: usize,
        /// Candidate timesteps [s], comma-separated.
        #[arg(
            long,
            value_delimiter = ',',
            required = true,
            allow_hyphen_values = true
        )]
        candidates: Vec<f64>,
        /// `greedy` (forward selection) or `exhaustive` (every subset within the budget).
        #[arg(long, default_value = "greedy", value_parser = parse_search)]
        search: Search,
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
    /// results/bench.md, bench.json (the same measurements) and the scaling figure.
    Bench {
        /// Also write this run's measurements as JSON here (with --targets, say: bench.json
        /// is written only when every target runs).
        #[arg(long)]
        json: Option<PathBuf>,
        /// Folder for bench.md, bench.json and scaling.svg (written when every target runs).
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
    /// Read, check and expand experiment files (sweeps, --set) as `run` would, and print
    /// every row with its settings, estimated memory and seconds per stage, warnings about
    /// its sets and grid, and its shard under --shards; runs nothing. A bad file gets the
    /// error `run` gives.
    Check {
        /// Experiment files (TOML).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Coarser settings (each experiment's `[quick]` section).
        #[arg(long)]
        quick: bool,
        /// Set a key of the files to a TOML value, as `tempo run --set` does (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        /// Show which shard of N runs each row under `--shard I/N` (the files together
        /// form the run, as with `tempo run FILE...`).
        #[arg(long, value_name = "N", allow_hyphen_values = true)]
        shards: Option<u32>,
        /// Check as `run --force` would: do not refuse a row for its estimated memory.
        #[arg(long)]
        force: bool,
    },
    /// Show what is derived from a system written as equations: the Jacobian, the growth
    /// bound L(u) over X at the input box's corners, the invariant dimensions, and the
    /// sampled-Jacobian check, run on the spot.
    System {
        /// The experiment file (TOML) with `[system] kind = "ode"`.
        file: PathBuf,
    },
    /// List the experiments of a folder and their rows.
    List {
        /// Folder of the experiment files.
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
}

#[derive(clap::Args)]
pub struct Common {
    /// Run even when a row's estimated memory exceeds what the machine has available.
    #[arg(long)]
    pub force: bool,
    /// Keep the finished rows of a previous run (rows.jsonl) whose settings are unchanged,
    /// and run only the others.
    #[arg(long)]
    pub resume: bool,
    /// Build every row on its own, so that each row's build time is its own build's: by
    /// default rows that differ only in `between_samples` (ignore, avoid) share one pass,
    /// the same abstractions bit for bit, and both report that pass's time.
    #[arg(long)]
    pub build_rows_apart: bool,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// `tempo` (JSON header + CSV table per row) or `scots`: also SCOTS v0.2's
    /// StaticController file rowNN.scs, which SCOTS's C++ and MATLAB readers load.
    #[arg(long, default_value = "tempo", value_parser = parse_controller_format)]
    pub controller_format: ControllerFormat,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Run only shard I of N of the rows (balanced by estimated cost) and leave them in
    /// <out>/<experiment>/shards/ for --merge; `slurm` takes I and N from the task of a
    /// SLURM job array.
    #[arg(long, value_name = "I/N|slurm", conflicts_with = "merge")]
    pub shard: Option<String>,
    /// Assemble the results of the finished shards of a sharded run into the files, figures
    /// (and report) a single run writes, running nothing.
    #[arg(long)]
    pub merge: bool,
}

fn parse_controller_format(text: &str) -> Result<ControllerFormat, String> {
    match text {
        "tempo" => Ok(ControllerFormat::Tempo),
        "scots" => Ok(ControllerFormat::Scots),
        other => Err(format!("expected `tempo` or `scots`, found `{other}`")),
    }
}

fn parse_search(text: &str) -> Result<Search, String> {
    match text {
        "greedy" => Ok(Search::Greedy),
        "exhaustive" => Ok(Search::Exhaustive),
        other => Err(format!(
            "expected `greedy` or `exhaustive`, found `{other}`"
        )),
    }
}

fn parse_override(text: &str) -> Result<Override, String> {
    Override::parse(text)
}
