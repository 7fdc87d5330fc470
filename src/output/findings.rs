//! The report's generated paragraphs of measured facts: local against global bounds, the
//! two between-samples semantics, and what the rows measured.

use super::console::render_guarantee;
use crate::row_result::{PaperValue, RowResult};
use std::fmt::Write as _;

/// The same abstraction (method, timesteps, inputs, cell size) under the other
/// between-samples specification, if the experiment has it.
fn twin<'a>(rows: &'a [RowResult], r: &RowResult) -> Option<&'a RowResult> {
    rows.iter().find(|o| {
        o.between_samples != r.between_samples
            && o.method == r.method
            && o.timesteps == r.timesteps
            && o.inputs == r.inputs
            && o.cell_size == r.cell_size
    })
}

/// What the `avoid` specification changes, read off the rows: per row against its `ignore`
/// twin, whether a temporal row beats the single timesteps of about its size, and the
/// data-driven row against the paper.
/// Rows under the local growth bound against the same row under the global one (same
/// group, the same setting but for the bound): guarantee, transitions, feasibility.
pub(super) fn local_bound_findings(rows: &[RowResult]) -> String {
    // A sweep axis over the bound leaves its value in the setting: compare the rest.
    let others = |r: &RowResult| -> Vec<(String, String)> {
        r.setting
            .iter()
            .filter(|(_, v)| *v != r.growth_bound)
            .cloned()
            .collect()
    };
    let global_twin = |l: &RowResult| {
        rows.iter().find(|g| {
            g.growth_bound == "global"
                && g.method == l.method
                && g.between_samples == l.between_samples
                && g.timesteps == l.timesteps
                && g.inputs == l.inputs
                && g.stats.cells == l.stats.cells
                && others(g) == others(l)
        })
    };
    let pairs: Vec<(&RowResult, &RowResult)> = rows
        .iter()
        .filter(|r| r.growth_bound == "local")
        .filter_map(|l| global_twin(l).map(|g| (g, l)))
        .collect();
    if pairs.is_empty() {
        return String::new();
    }
    let both: Vec<(f64, f64)> = pairs
        .iter()
        .filter_map(|(g, l)| Some((g.guarantee?, l.guarantee?)))
        .collect();
    let lower = both.iter().filter(|(g, l)| l < g).count();
    let higher = both.iter().filter(|(g, l)| l > g).count();
    let newly = pairs
        .iter()
        .filter(|(g, l)| g.guarantee.is_none() && l.guarantee.is_some())
        .count();
    let lost = pairs
        .iter()
        .filter(|(g, l)| g.guarantee.is_some() && l.guarantee.is_none())
        .count();
    let drop: Vec<f64> = pairs
        .iter()
        .filter(|(g, _)| g.stats.transitions > 0)
        .map(|(g, l)| 100.0 * (1.0 - l.stats.transitions as f64 / g.stats.transitions as f64))
        .collect();
    let gain: Vec<f64> = both.iter().map(|(g, l)| 100.0 * (g - l) / g).collect();
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{lo:.1}% to {hi:.1}%")
    };
    let failures: u64 = pairs
        .iter()
        .filter_map(|(_, l)| l.mc.as_ref().map(|m| m.failures()))
        .sum();
    let runs: u64 = pairs
        .iter()
        .filter_map(|(_, l)| l.mc.as_ref().map(|m| m.runs))
        .sum();
    let mut out = format!(
        " Local growth bounds against the global bound, {} pairs of rows: transitions fall by {}",
        pairs.len(),
        range(&drop)
    );
    if !both.is_empty() {
        let _ = write!(
            out,
            "; where both are feasible ({}), the local guarantee is lower in {lower} and higher \
             in {higher} (lower by {})",
            both.len(),
            range(&gain)
        );
    }
    let _ = write!(
        out,
        "; {newly} rows are feasible only under the local bound, {lost} only under the global \
         one. The closed loops of the local rows failed {failures} of {runs} runs from I."
    );
    out
}

pub(super) fn between_samples_findings(rows: &[RowResult]) -> String {
    let avoid: Vec<&RowResult> = rows
        .iter()
        .filter(|r| r.between_samples == "avoid")
        .collect();
    if avoid.is_empty() {
        return String::new();
    }
    let heading = " Under `avoid` (no trajectory meets an obstacle or leaves X at any time):";
    let mut out = String::from(heading);
    let mut pairs = Vec::new();
    for r in &avoid {
        if let Some(i) = twin(rows, r) {
            let cost = match (i.guarantee, r.guarantee) {
                (Some(a), Some(b)) => format!("{a:.2} -> {b:.2} ({:+.1}%)", 100.0 * (b / a - 1.0)),
                (a, b) => format!("{} -> {}", render_guarantee(a), render_guarantee(b)),
            };
            pairs.push(format!(
                "{} {cost}, {} -> {} available pairs",
                r.timesteps
                    .iter()
                    .map(|t| format!("{t}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                i.stats.available_pairs,
                r.stats.available_pairs
            ));
        }
    }
    if !pairs.is_empty() {
        let _ = write!(out, " guarantee ignore -> avoid: {}.", pairs.join("; "));
    }
    let feasible = |r: &&&RowResult| r.method == "growth_bound" && r.guarantee.is_some();
    let single = avoid
        .iter()
        .filter(feasible)
        .filter(|r| r.timesteps.len() == 1)
        .min_by(|a, b| a.guarantee.partial_cmp(&b.guarantee).expect("finite"));
    let all_single: Vec<&&RowResult> = avoid
        .iter()
        .filter(|r| r.method == "growth_bound" && r.timesteps.len() == 1)
        .collect();
    for temporal in avoid
        .iter()
        .filter(|r| r.method == "growth_bound" && r.timesteps.len() > 1)
    {
        // Equal size: the single rows whose action count is within 10% of the temporal's.
        let peers: Vec<&&&RowResult> = all_single
            .iter()
            .filter(|s| {
                (s.actions as f64 - temporal.actions as f64).abs() <= 0.1 * temporal.actions as f64
            })
            .collect();
        if peers.is_empty() {
            continue;
        }
        let best_peer = peers
            .iter()
            .filter_map(|s| s.guarantee.map(|g| (g, &s.row)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let verdict = match (temporal.guarantee, best_peer) {
            (Some(t), Some((s, row))) if t < s => {
                format!("beats the best single timestep of equal size ({row}: {s:.2}) with {t:.2}")
            }
            (Some(t), Some((s, row))) => format!(
                "does not beat the best single timestep of equal size ({row}: {s:.2}): {t:.2}"
            ),
            (Some(t), None) => {
                format!("is feasible ({t:.2}) where no single timestep of equal size is")
            }
            (None, Some((s, row))) => format!(
                "is infeasible where a single timestep of equal size is feasible ({row}: {s:.2})"
            ),
            (None, None) => "is infeasible, as are the single timesteps of equal size".to_string(),
        };
        let _ = write!(
            out,
            " The temporal row {} ({} actions) {verdict}.",
            temporal.row, temporal.actions
        );
    }
    if single.is_none() && !all_single.is_empty() {
        out += " No single-timestep growth-bound row is feasible.";
    }
    for r in avoid.iter().filter(|r| r.method == "sampled") {
        let paper = match &r.paper {
            Some(PaperValue::Value(v)) => format!(" (paper: {v})"),
            _ => String::new(),
        };
        let _ = write!(
            out,
            " The data-driven row {} claims {}{paper}; {} (sample, timestep) pairs of its build \
             met a wall before the timestep",
            r.row,
            render_guarantee(r.guarantee),
            r.sampled.as_ref().map_or(0, |s| s.crossed_samples)
        );
        if let Some(m) = &r.mc {
            let _ = write!(
                out,
                ", and {} of {} closed loops from I failed ({} between samples)",
                m.failures(),
                m.runs,
                m.between_samples
            );
        }
        if let Some(m) = &r.stress {
            let _ = write!(
                out,
                ", {} of {} from the domain ({} between samples)",
                m.failures(),
                m.runs,
                m.between_samples
            );
        }
        out.push('.');
    }
    // Nothing to say under the heading (no ignore twin, no single row to compare with).
    if out.len() == heading.len() {
        return String::new();
    }
    out
}

/// Facts read off the rows: what is feasible, which row is best, what failed.
pub(super) fn measured(rows: &[RowResult]) -> String {
    let mut out = String::new();
    let bounded: Vec<&RowResult> = rows.iter().filter(|r| r.method == "growth_bound").collect();
    let feasible: Vec<&RowResult> = bounded
        .iter()
        .copied()
        .filter(|r| r.guarantee.is_some())
        .collect();
    if !bounded.is_empty() {
        let _ = write!(
            out,
            "Growth-bound rows: {} of {} feasible.",
            feasible.len(),
            bounded.len()
        );
        if let Some(best) = feasible
            .iter()
            .min_by(|a, b| a.guarantee.partial_cmp(&b.guarantee).expect("finite"))
        {
            let _ = write!(
                out,
                " The lowest guarantee is {:.2} ({}).",
                best.guarantee.expect("feasible"),
                best.row
            );
        }
        let escaping: u64 = bounded
            .iter()
            .filter_map(|r| r.escapes.as_ref())
            .map(|e| e.escaping_pairs)
            .sum();
        let checked: u64 = bounded
            .iter()
            .filter_map(|r| r.escapes.as_ref())
            .map(|e| e.pairs_checked)
            .sum();
        let excess = bounded
            .iter()
            .filter_map(|r| r.escapes.as_ref())
            .map(|e| e.max_excess_cells)
            .fold(0.0, f64::max);
        let _ = write!(
            out,
            " Soundness check: {escaping} of {checked} sampled (cell, action) pairs have an end \
             state outside their successors (at most {excess:.2} cells outside the predicted box)."
        );
    }
    let sampled: Vec<&RowResult> = rows.iter().filter(|r| r.method == "sampled").collect();
    if !sampled.is_empty() {
        let feasible: Vec<&&RowResult> = sampled.iter().filter(|r| r.guarantee.is_some()).collect();
        let certified = sampled
            .iter()
            .filter(|r| {
                r.sampled
                    .as_ref()
                    .is_some_and(|s| s.audit.certified_guarantee.is_some())
            })
            .count();
        let _ = write!(
            out,
            "{}Sampled rows (no guarantee by construction): {} of {} feasible on their own \
             abstraction, {certified} certified on the growth-bound one.",
            if out.is_empty() { "" } else { " " },
            feasible.len(),
            sampled.len()
        );
    }
    // The closed loop, method by method: a sampled row's failures say nothing of the growth
    // bound's, and the other way round.
    for (method, name) in [("growth_bound", "growth-bound"), ("sampled", "sampled")] {
        let runs: Vec<&RowResult> = rows
            .iter()
            .filter(|r| r.method == method && r.mc.is_some())
            .collect();
        if runs.is_empty() {
            continue;
        }
        let total: u64 = runs
            .iter()
            .map(|r| r.mc.as_ref().expect("filtered").runs)
            .sum();
        let failed: u64 = runs
            .iter()
            .map(|r| r.mc.as_ref().expect("filtered").failures())
            .sum();
        let inter: u64 = runs
            .iter()
            .map(|r| r.mc.as_ref().expect("filtered").intersample)
            .sum();
        let _ = write!(
            out,
            "{}Closed loop from I of the {} feasible {name} rows: {failed} of {total} runs \
             failed; {inter} crossed an obstacle between sampling instants.",
            if out.is_empty() { "" } else { " " },
            runs.len()
        );
    }
    out
}
