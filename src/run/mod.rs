//! Running it: the rows of an experiment through the pipeline's stages, the timestep search,
//! shards and their merge, progress bars, and `tempo simulate`. Reads the plans of
//! [`crate::plan`] and writes through [`crate::output`].

pub mod error;
pub mod experiment;
pub mod merge;
mod options;
mod progress;
mod recorded_runs;
pub mod row_setup;
pub mod search;
pub mod shards;
pub mod simulate_file;
pub mod stages;

pub use error::RunError;
pub use experiment::run_experiment;
pub use merge::merge_experiment;
pub use options::{ControllerFormat, RunOptions};
pub use search::tune_experiment;
pub use simulate_file::simulate_controller_file;
