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
