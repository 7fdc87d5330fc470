//! What a run is asked to do (the command line's choices) and where it writes.

use super::error::RunError;
use crate::plan::Experiment;
use crate::plan::shards::ShardRun;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Apply the experiment's `[quick]` overrides.
    pub quick: bool,
    /// Results go to `<out_dir>/<experiment>/`.
    pub out_dir: PathBuf,
    pub show_progress: bool,
    /// Run only these rows (1-based); all when `None`.
    pub rows: Option<Vec<usize>>,
    /// Reuse finished rows of a previous run (`rows.jsonl`) whose settings are unchanged.
    pub resume: bool,
    /// Run only this shard's rows and leave them for `--merge` (`None`: every row).
    pub shard: Option<ShardRun>,
    /// Build rows that differ only between samples (`ignore`, `avoid`) in one pass; off,
    /// every row is built on its own (each row's `build_s` its own build's time).
    pub share_builds: bool,
    /// What each row's controller is written as besides tempo's own JSON and CSV.
    pub controller_format: ControllerFormat,
}

/// The controller files a run writes per row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ControllerFormat {
    /// tempo's JSON header and CSV table (what `tempo simulate` and the figures read).
    #[default]
    Tempo,
    /// Also SCOTS v0.2's `StaticController` file, `rowNN.scs`.
    Scots,
}

/// `<out_dir>/<experiment>`, created if missing.
pub(super) fn results_dir(out_dir: &Path, exp: &Experiment) -> Result<PathBuf, RunError> {
    let dir = out_dir.join(&exp.name);
    std::fs::create_dir_all(&dir).map_err(|source| RunError::Io {
        path: dir.clone(),
        source,
    })?;
    Ok(dir)
}
