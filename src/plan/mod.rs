//! What to run: an experiment file's schema, its loading (`--set` key paths, sweeps), the
//! checked row plans, the timestep search's settings, what each row will cost, and which
//! shard runs it. Nothing here runs a row; [`crate::run`] does.

mod claims;
pub mod dispatch;
pub mod estimate;
mod fields;
pub mod given_bound;
pub mod key_path;
pub mod kind_cells;
pub mod load;
pub mod models;
pub mod periodic;
pub mod problem;
mod row_plan;
pub mod sampled_pairs;
mod sampling;
pub mod schema;
pub mod scots_grid;
pub mod search;
pub mod shards;
pub mod sharing;
pub mod sweep;
mod system_config;
mod temporal_spec;
mod validate;
mod validated_rows;

pub use claims::check_flow_to;
pub use dispatch::{SystemTask, ode_system, with_system};
pub use load::{Experiment, Override};
pub use problem::{Problem, RowMethod, RowPlan, SimulationPlan};
pub use schema::ConfigError;
pub use validate::validate;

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
