//! Why results could not be written or read back.

use super::finished::FinishedError;
use crate::figures::FigureError;
use crate::plan::ConfigError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{experiment}")]
    Figure {
        experiment: String,
        source: FigureError,
    },
    #[error("{path}: no finished rows: run the experiment first")]
    NotRun { path: PathBuf },
    #[error(transparent)]
    Finished(#[from] FinishedError),
}

impl OutputError {
    /// A closure for `map_err` on a write of `path`.
    pub fn writing(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + use<> {
        let path = path.to_path_buf();
        move |source| OutputError::Write { path, source }
    }
}
