//! Row results: the CSV every run writes and the table it prints.

use super::config::PaperValue;
use crate::abstraction::AbstractionStats;
use std::io::Write;
use std::path::Path;

/// Everything one row of an experiment measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RowResult {
    pub experiment: String,
    pub row: String,
    pub method: &'static str,
    pub timesteps: Vec<f64>,
    pub inputs: usize,
    pub actions: usize,
    /// The grid's actual cell size per dimension.
    pub cell_size: Vec<f64>,
    pub stats: AbstractionStats,
    pub build_s: f64,
    pub synth_s: f64,
    /// Cells with a finite value (targets included).
    pub domain_cells: usize,
    pub initial_cells: usize,
    pub target_cells: usize,
    pub obstacle_cells: usize,
    /// `L(C1)`, `None` when infeasible.
    pub guarantee: Option<f64>,
    pub paper: Option<PaperValue>,
    pub quick: bool,
}

/// The CSV columns, in order. Later stages add columns; these are never renamed.
pub const CSV_COLUMNS: &[&str] = &[
    "experiment",
    "row",
    "method",
    "timesteps",
    "inputs",
    "actions",
    "cells",
    "transitions",
    "self_loop_pairs",
    "build_s",
    "synth_s",
    "guarantee",
    "paper",
    "available_pairs",
    "self_loop_share",
    "mean_successors",
    "max_successors",
    "domain_cells",
    "initial_cells",
    "target_cells",
    "obstacle_cells",
    "cell_size",
    "quick",
];

fn join(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(";")
}

/// A CSV field, quoted when it holds a separator, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl RowResult {
    fn csv_fields(&self) -> Vec<String> {
        vec![
            self.experiment.clone(),
            self.row.clone(),
            self.method.to_string(),
            join(&self.timesteps),
            self.inputs.to_string(),
            self.actions.to_string(),
            self.stats.cells.to_string(),
            self.stats.transitions.to_string(),
            self.stats.self_loop_pairs.to_string(),
            format!("{:.6}", self.build_s),
            format!("{:.6}", self.synth_s),
            self.guarantee.map(|g| format!("{g}")).unwrap_or_default(),
            self.paper
                .as_ref()
                .map(PaperValue::render)
                .unwrap_or_default(),
            self.stats.available_pairs.to_string(),
            format!("{:.6}", self.stats.self_loop_share()),
            format!("{:.6}", self.stats.mean_successors()),
            self.stats.max_successors.to_string(),
            self.domain_cells.to_string(),
            self.initial_cells.to_string(),
            self.target_cells.to_string(),
            self.obstacle_cells.to_string(),
            join(&self.cell_size),
            self.quick.to_string(),
        ]
    }
}

/// Writes all rows to `path` atomically: a temporary file beside it, then a rename, so a crash
/// never leaves a half-written file and every finished row survives.
pub fn write_rows_csv(path: &Path, rows: &[RowResult]) -> std::io::Result<()> {
    let tmp = path.with_extension("csv.tmp");
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        writeln!(f, "{}", CSV_COLUMNS.join(","))?;
        for r in rows {
            let line: Vec<String> = r.csv_fields().iter().map(|s| field(s)).collect();
            writeln!(f, "{}", line.join(","))?;
        }
        f.into_inner()?.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// The guarantee as the paper prints it: two decimals, or "infeasible".
pub fn render_guarantee(g: Option<f64>) -> String {
    g.map(|g| format!("{g:.2}"))
        .unwrap_or_else(|| "infeasible".into())
}

/// A plain-text table of the rows, for the terminal.
pub fn render_table(title: &str, rows: &[RowResult]) -> String {
    let header = [
        "timesteps",
        "inputs",
        "actions",
        "cells",
        "transitions",
        "self-loop",
        "build s",
        "synth s",
        "guarantee",
        "paper",
    ];
    let body: Vec<[String; 10]> = rows
        .iter()
        .map(|r| {
            [
                r.row.clone(),
                r.inputs.to_string(),
                r.actions.to_string(),
                r.stats.cells.to_string(),
                r.stats.transitions.to_string(),
                format!("{:.1}%", 100.0 * r.stats.self_loop_share()),
                format!("{:.2}", r.build_s),
                format!("{:.2}", r.synth_s),
                render_guarantee(r.guarantee),
                r.paper.as_ref().map(PaperValue::render).unwrap_or_default(),
            ]
        })
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for line in &body {
        for (w, cell) in width.iter_mut().zip(line) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = format!("{title}\n");
    let render = |cells: &[String]| -> String {
        cells
            .iter()
            .zip(&width)
            .enumerate()
            .map(|(i, (c, w))| {
                if i == 0 {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
    };
    let head: Vec<String> = header.iter().map(|h| h.to_string()).collect();
    out += &render(&head);
    out.push('\n');
    out += &width
        .iter()
        .map(|w| "-".repeat(*w))
        .collect::<Vec<_>>()
        .join("  ");
    out.push('\n');
    for line in &body {
        out += &render(line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_separators_are_quoted() {
        assert_eq!(field("0.1, 0.2"), "\"0.1, 0.2\"");
        assert_eq!(field("a\"b"), "\"a\"\"b\"");
        assert_eq!(field("plain"), "plain");
    }
}
