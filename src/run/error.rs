//! Why a run stopped.

use super::shards::MergeError;
use crate::abstraction::AbstractionError;
use crate::output::OutputError;
use crate::output::finished::FinishedError;
use crate::plan::ConfigError;
use crate::plan::search::TuneError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{experiment}, row {row}")]
    Abstraction {
        experiment: String,
        row: String,
        source: AbstractionError,
    },
    #[error(transparent)]
    Merge(#[from] MergeError),
    #[error("{path}, line {line}: cannot resume from this file: {message}")]
    Resume {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{experiment}: the timestep search failed")]
    Tune {
        experiment: String,
        source: TuneError,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("cannot write {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl From<FinishedError> for RunError {
    fn from(e: FinishedError) -> Self {
        RunError::Resume {
            path: e.path,
            line: e.line,
            message: e.message,
        }
    }
}
