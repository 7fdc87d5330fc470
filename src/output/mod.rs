//! Writing it out: rows.csv, rows.parquet and rows.jsonl, the Markdown and LaTeX tables,
//! console tables, REPORT.md with its generated paragraphs, the sensitivity and
//! certificate summaries, figures, controller files and provenance. Everything here reads
//! finished rows; nothing runs one.

mod certificate;
pub mod console;
pub mod controller_file;
pub mod error;
pub mod figures;
mod findings;
pub mod finished;
pub mod given_bound;
pub mod memory_file;
pub mod provenance;
pub mod report;
pub mod results;
pub mod rows;
pub mod scots_file;
pub mod sensitivity;
mod sensitivity_report;
pub mod tables;
pub mod tune;

pub use error::OutputError;
pub use figures::redraw_figures;
pub use results::{ExperimentOutput, write_results};
