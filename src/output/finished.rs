//! A finished row as `rows.jsonl` and the shard fragments keep it: everything the results
//! files, the figures and a resumed or merged run read back.

use super::rows::RowWitnesses;
use crate::row_result::RowResult;
use crate::simulate::RecordedRun;
use std::path::{Path, PathBuf};

/// A finished row as `rows.jsonl` keeps it, for `--resume` and for merging shards.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FinishedRow {
    /// Fingerprint of everything the row's numbers depend on.
    pub key: String,
    pub result: RowResult,
    pub witnesses: Option<RowWitnesses>,
    /// Closed-loop runs recorded for the figures.
    #[serde(default)]
    pub runs: Vec<RecordedRun>,
}

/// A line of a rows file that does not read back.
#[derive(Debug, thiserror::Error)]
#[error("{path}, line {line}: cannot read this row file: {message}")]
pub struct FinishedError {
    pub path: PathBuf,
    pub line: usize,
    pub message: String,
}

/// The rows of a `rows.jsonl` file; none when the file does not exist.
pub fn load_finished(path: &Path) -> Result<Vec<FinishedRow>, FinishedError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(Vec::new()); // nothing finished yet
    };
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| FinishedError {
                path: path.to_path_buf(),
                line: i + 1,
                message: e.to_string(),
            })
        })
        .collect()
}

/// Writes `rows` as `rows.jsonl` does: one JSON object per line, atomically.
pub fn write_finished(path: &Path, rows: &[FinishedRow]) -> std::io::Result<()> {
    crate::atomic_file::write_atomic(path, |f| {
        for row in rows {
            let line = serde_json::to_string(row).map_err(std::io::Error::other)?;
            writeln!(f, "{line}")?;
        }
        Ok(())
    })
}
