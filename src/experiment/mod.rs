//! Experiments: files, checks, the runner and its results.

pub mod config;
pub mod controller_file;
pub mod finished;
pub mod key_path;
pub mod load;
pub mod model;
mod pac_report;
pub mod problem;
pub mod provenance;
pub mod report;
pub mod results;
pub mod runner;
pub mod sensitivity;
pub mod shard;
pub mod sweep;
pub mod tables;
pub mod tune;

pub use config::ConfigError;
pub use controller_file::simulate_controller_file;
pub use load::{Experiment, Override};
pub use results::{RowResult, render_table};
pub use runner::{
    ExperimentOutput, RunError, RunOptions, merge_experiment, redraw_figures, run_experiment,
    validate, work_units,
};

use std::path::{Path, PathBuf};

/// The experiment files of a folder, sorted by name.
pub fn experiment_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    Ok(files)
}
