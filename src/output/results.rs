//! Every results file of an experiment, written from its finished rows.

use super::error::OutputError;
use super::finished::{FinishedRow, write_finished};
use super::provenance::{Provenance, write_provenance};
use super::rows::{RowWitnesses, write_rows_csv, write_rows_parquet, write_witnesses_csv};
use super::tables::{table_latex, table_markdown};
use crate::atomic_file::write_atomic;
use crate::figures::DrawnFigure;
use crate::row_result::RowResult;
use crate::tune_result::TuneOutcome;
use std::path::Path;

pub fn write_text(path: &Path, text: &str) -> std::io::Result<()> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
}

/// What a run of an experiment produced.
#[derive(Clone, Debug)]
pub struct ExperimentOutput {
    pub rows: Vec<RowResult>,
    pub figures: Vec<DrawnFigure>,
    /// The timestep search of a `[tune]` section.
    pub tune: Option<TuneOutcome>,
}

/// Every results file of an experiment from its finished rows (in the file's order):
/// rows.csv, rows.parquet, rows.jsonl, witnesses.csv, table.md, table.tex and run.json.
/// Rewritten after each row, so that an interrupted run loses no finished row.
pub fn write_results(
    dir: &Path,
    title: &str,
    finished: &[FinishedRow],
    provenance: &Provenance,
) -> Result<(), OutputError> {
    let io_error = OutputError::writing;
    let results: Vec<RowResult> = finished.iter().map(|f| f.result.clone()).collect();
    let witnesses: Vec<RowWitnesses> = finished
        .iter()
        .filter_map(|f| f.witnesses.clone())
        .collect();
    let csv = dir.join("rows.csv");
    write_rows_csv(&csv, &results).map_err(io_error(&csv))?;
    let parquet = dir.join("rows.parquet");
    write_rows_parquet(&csv, &parquet).map_err(io_error(&parquet))?;
    let jsonl = dir.join("rows.jsonl");
    write_finished(&jsonl, finished).map_err(io_error(&jsonl))?;
    if !witnesses.is_empty() {
        let witnesses_csv = dir.join("witnesses.csv");
        write_witnesses_csv(&witnesses_csv, &witnesses).map_err(io_error(&witnesses_csv))?;
    }
    let md = dir.join("table.md");
    write_text(&md, &table_markdown(title, &results)).map_err(io_error(&md))?;
    let tex = dir.join("table.tex");
    write_text(&tex, &table_latex(title, &results)).map_err(io_error(&tex))?;
    let run_json = dir.join("run.json");
    write_provenance(&run_json, provenance).map_err(io_error(&run_json))
}
