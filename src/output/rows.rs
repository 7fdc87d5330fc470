//! Row results: the CSV every run writes and the table it prints.

use crate::atomic_file::write_atomic;
use crate::audit::Witness;
use crate::row_result::PaperValue;
use crate::row_result::RowResult;
use crate::simulate::MonteCarlo;
use std::path::Path;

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
    "samples",
    "seed",
    "policy",
    "coverage",
    "inclusion_violations",
    "validation_miss_share",
    "missing_mass_upper",
    "good_turing",
    "certified_guarantee",
    "corners",
    "validation_samples",
    "validated_pairs",
    "validation_miss_lo",
    "validation_miss_hi",
    "missing_mass",
    "controller_pairs",
    "controller_miss_share",
    "certified_share",
    "misses_found",
    "coverage_by_timestep",
    "gb_transitions",
    "gb_build_s",
    "gb_guarantee",
    "audit_s",
    "mc_runs",
    "mc_success",
    "mc_success_lo",
    "mc_success_hi",
    "mc_obstacle",
    "mc_left_domain",
    "mc_undefined",
    "mc_unpredicted",
    "mc_over_bound",
    "mc_step_limit",
    "mc_intersample",
    "mc_mean_cost",
    "mc_max_cost",
    "mc_max_ratio",
    "stress_runs",
    "stress_success",
    "stress_success_lo",
    "stress_success_hi",
    "stress_obstacle",
    "stress_left_domain",
    "stress_undefined",
    "stress_unpredicted",
    "stress_over_bound",
    "stress_step_limit",
    "stress_intersample",
    "stress_mean_cost",
    "stress_max_cost",
    "stress_max_ratio",
    "sim_s",
    "controller",
    "escape_pairs",
    "escape_samples",
    "escaping_pairs",
    "escaping_samples",
    "escape_max_excess",
    "between_samples",
    "mc_between_samples",
    "stress_between_samples",
    "crossed_samples",
    "validation_crossings",
    "controller_crossings",
    "escape_unsafe_samples",
    "group",
    "setting",
    "max_substep",
    "growth_bound",
    "integration",
    "unproved_pairs",
    "pac_confidence",
    "pac_steps",
    "pac_violation_upper",
    "pac_samples_needed",
    "pac_pairs",
    "pac_samples",
    "pac_misses",
    "pac_domain_violation_upper",
    "pac_check",
    "pac_from_initial",
    "pac_initial_outcome",
    "pac_first_step_pairs",
    "build_shared_with",
    "check_s",
    "certificate_s",
    "initial_in_domain",
    "uncovered_initial",
    "spec",
    "safe_cells",
    "held_cells",
    "mc_left_set",
    "stress_left_set",
    "automaton_states",
    "knowledge_sets",
    "mc_violated",
    "stress_violated",
];

/// Columns of one Monte Carlo batch.
const MC_COLUMNS: usize = 14;

fn mc_fields(mc: Option<&MonteCarlo>) -> Vec<String> {
    let Some(m) = mc else {
        return vec![String::new(); MC_COLUMNS];
    };
    let mut fields = vec![
        m.runs.to_string(),
        format!("{:.6}", m.success()),
        format!("{:.6}", m.success_interval.0),
        format!("{:.6}", m.success_interval.1),
    ];
    // The classes of the first columns; `between_samples` came later and is at the end.
    fields.extend(
        [
            m.obstacle,
            m.left_domain,
            m.undefined,
            m.unpredicted,
            m.over_bound,
            m.step_limit,
            m.intersample,
        ]
        .map(|n| n.to_string()),
    );
    fields.extend([
        format!("{:.6}", m.mean_cost),
        format!("{:.6}", m.max_cost),
        format!("{:.6}", m.max_ratio),
    ]);
    fields
}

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
        let mut fields = vec![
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
        ];
        let optional = |v: Option<f64>| v.map(|g| format!("{g}")).unwrap_or_default();
        match &self.sampled {
            None => fields.extend(std::iter::repeat_n(String::new(), SAMPLED_COLUMNS)),
            Some(s) => {
                let a = &s.audit;
                fields.extend([
                    s.samples.to_string(),
                    s.seed.to_string(),
                    s.policy.to_string(),
                    format!("{:.6}", a.coverage),
                    a.inclusion_violations.to_string(),
                    format!("{:.6}", a.validation_miss_share()),
                    format!("{:.3e}", a.missing_mass_upper),
                    format!("{:.3e}", a.good_turing),
                    optional(a.certified_guarantee),
                    s.corners.to_string(),
                    s.validation_samples_per_pair.to_string(),
                    a.validated_pairs.to_string(),
                    format!("{:.6}", a.miss_share_interval.0),
                    format!("{:.6}", a.miss_share_interval.1),
                    format!("{:.3e}", a.missing_mass()),
                    a.controller_pairs.to_string(),
                    format!("{:.6}", a.controller_miss_share()),
                    format!("{:.6}", a.certified_share),
                    a.misses_found.to_string(),
                    a.coverage_per_timestep
                        .iter()
                        .map(|c| format!("{c:.4}"))
                        .collect::<Vec<_>>()
                        .join(";"),
                    s.gb_transitions.to_string(),
                    format!("{:.6}", s.gb_build_s),
                    optional(s.gb_guarantee),
                    format!("{:.6}", s.audit_s),
                ]);
            }
        }
        fields.extend(mc_fields(self.mc.as_ref()));
        fields.extend(mc_fields(self.stress.as_ref()));
        fields.push(format!("{:.6}", self.sim_s));
        fields.push(self.controller_file.clone().unwrap_or_default());
        match &self.escapes {
            None => fields.extend(std::iter::repeat_n(String::new(), 5)),
            Some(e) => fields.extend([
                e.pairs_checked.to_string(),
                e.samples.to_string(),
                e.escaping_pairs.to_string(),
                e.escaping_samples.to_string(),
                format!("{:.6}", e.max_excess_cells),
            ]),
        }
        fields.push(self.between_samples.clone());
        for mc in [&self.mc, &self.stress] {
            fields.push(
                mc.as_ref()
                    .map(|m| m.between_samples.to_string())
                    .unwrap_or_default(),
            );
        }
        match &self.sampled {
            None => fields.extend(std::iter::repeat_n(String::new(), 3)),
            Some(s) => fields.extend([
                s.crossed_samples.to_string(),
                s.audit.validation_crossings.to_string(),
                s.audit.controller_crossings.to_string(),
            ]),
        }
        fields.push(
            self.escapes
                .as_ref()
                .and_then(|e| e.unsafe_samples)
                .map(|n| n.to_string())
                .unwrap_or_default(),
        );
        fields.push(self.group.clone());
        fields.push(self.setting_text());
        fields.push(format!("{}", self.max_substep));
        fields.push(self.growth_bound.clone());
        fields.push(self.integration.clone());
        fields.push(self.unproved_pairs.map_or(String::new(), |n| n.to_string()));
        let audit = self.sampled.as_ref().map(|s| &s.audit);
        let pac = audit.and_then(|a| a.pac.as_ref());
        fields.push(pac.map_or(String::new(), |c| format!("{}", c.confidence)));
        fields.push(pac.map_or(String::new(), |c| c.steps.to_string()));
        fields.push(pac.map_or(String::new(), |c| format!("{:.6e}", c.violation_upper)));
        fields.push(
            audit
                .and_then(|a| a.pac_samples_needed)
                .map_or(String::new(), |m| m.to_string()),
        );
        fields.push(pac.map_or(String::new(), |c| c.pairs.to_string()));
        fields.push(pac.map_or(String::new(), |c| c.samples.to_string()));
        fields.push(pac.map_or(String::new(), |c| c.misses.to_string()));
        fields.push(
            audit
                .and_then(|a| a.pac_domain.as_ref())
                .map_or(String::new(), |c| format!("{:.6e}", c.violation_upper)),
        );
        fields.push(self.pac_check().map_or(String::new(), |c| c.text()));
        fields.push(self.pac_from_initial().unwrap_or_default().to_string());
        fields.push(
            audit
                .and_then(|a| a.from_point.as_ref())
                .map_or(String::new(), |p| p.text()),
        );
        fields.push(pac.map_or(String::new(), |c| c.first_step_pairs.to_string()));
        fields.push(self.build_shared_with.clone().unwrap_or_default());
        fields.push(format!("{:.6}", self.check_s));
        fields.push(
            self.sampled
                .as_ref()
                .map_or(String::new(), |s| format!("{:.6}", s.audit.certificate_s)),
        );
        fields.push(self.initial_in_domain.to_string());
        fields.push(uncovered_field(&self.uncovered_initial));
        fields.push(self.spec.name().to_string());
        let count = |n: Option<usize>| n.map_or(String::new(), |n| n.to_string());
        fields.push(count(self.safe_cells));
        fields.push(count(self.held_cells));
        for m in [&self.mc, &self.stress] {
            fields.push(m.as_ref().map_or(String::new(), |m| m.left_set.to_string()));
        }
        fields.push(count(self.automaton_states));
        fields.push(count(self.knowledge_sets));
        for m in [&self.mc, &self.stress] {
            fields.push(m.as_ref().map_or(String::new(), |m| m.violated.to_string()));
        }
        fields
    }
}

/// The uncovered initial cells as one field: `id:reason` for the first
/// [`UNCOVERED_LISTED`], then how many more (each cell's box is in rows.jsonl and the report).
fn uncovered_field(cells: &[crate::synthesis::uncovered::UncoveredCell]) -> String {
    let mut parts: Vec<String> = cells
        .iter()
        .take(UNCOVERED_LISTED)
        .map(|c| {
            let reason = serde_json::to_value(c.reason)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            format!("{}:{reason}", c.cell)
        })
        .collect();
    if cells.len() > UNCOVERED_LISTED {
        parts.push(format!("+{} more", cells.len() - UNCOVERED_LISTED));
    }
    parts.join(";")
}

/// Uncovered initial cells a row's CSV field names one by one.
const UNCOVERED_LISTED: usize = 20;

/// Columns present only on sampled rows (empty on growth-bound rows).
const SAMPLED_COLUMNS: usize = 24;

/// The counterexamples of one sampled row.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowWitnesses {
    pub experiment: String,
    pub row: String,
    /// Controller pairs first.
    pub witnesses: Vec<Witness>,
    /// `(timestep, input)` of every action of the row.
    pub actions: Vec<(f64, Vec<f64>)>,
}

/// Writes the counterexamples of every row: controller pairs first within each row.
pub fn write_witnesses_csv(path: &Path, rows: &[RowWitnesses]) -> std::io::Result<()> {
    write_atomic(path, |f| {
        writeln!(
            f,
            "experiment,row,source,cell,action,input,timestep,on_controller,start,end,reached,\
             between_samples"
        )?;
        for r in rows {
            for w in &r.witnesses {
                let (tau, input) = &r.actions[w.action.index()];
                writeln!(
                    f,
                    "{},{},{},{},{},{},{},{},{},{},{},{}",
                    field(&r.experiment),
                    field(&r.row),
                    w.source.name(),
                    w.cell.0,
                    w.action.0,
                    join(input),
                    tau,
                    w.on_controller,
                    join(&w.start),
                    join(&w.end),
                    w.reached.map(|c| c.0.to_string()).unwrap_or_default(),
                    w.between_samples.as_deref().map(join).unwrap_or_default()
                )?;
            }
        }
        Ok(())
    })
}

/// Writes all rows to `path` atomically: a temporary file beside it, then a rename, so a crash
/// never leaves a half-written file and every finished row survives.
pub fn write_rows_csv(path: &Path, rows: &[RowResult]) -> std::io::Result<()> {
    write_atomic(path, |f| {
        writeln!(f, "{}", CSV_COLUMNS.join(","))?;
        for r in rows {
            let line: Vec<String> = r.csv_fields().iter().map(|s| field(s)).collect();
            writeln!(f, "{}", line.join(","))?;
        }
        Ok(())
    })
}

/// `rows.parquet` from `rows.csv`, written atomically: polars reads the CSV (the column
/// types inferred from every line, empty fields as nulls) and writes Parquet, so the two
/// files always hold the same rows.
pub fn write_rows_parquet(csv: &Path, parquet: &Path) -> std::io::Result<()> {
    use polars_io::prelude::{CsvReadOptions, ParquetWriter, SerReader};
    let mut frame = CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(None)
        .try_into_reader_with_file_path(Some(csv.to_path_buf()))
        .and_then(|reader| reader.finish())
        .map_err(std::io::Error::other)?;
    write_atomic(parquet, |f| {
        ParquetWriter::new(f)
            .finish(&mut frame)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })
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
