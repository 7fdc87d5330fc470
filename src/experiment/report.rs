//! `results/REPORT.md`: every experiment's table with our numbers beside the paper's, a
//! paragraph of measured facts generated from the rows (so it never goes stale), and the
//! experiment file's own `notes` for what the numbers cannot say by themselves.

use super::config::PaperValue;
use super::pac_report::{certificate_findings, certificate_table};
use super::results::{RowResult, render_guarantee};
use super::sensitivity::{Best, Pairing, Sensitivity, Verdict, summarize};
use super::tables::md_row;
use super::tune::tune_table;
use crate::figures::DrawnFigure;
use crate::tune_result::TuneOutcome;
use std::fmt::Write as _;
use std::path::Path;

/// One experiment's part of the report.
pub struct ReportSection {
    pub name: String,
    pub title: String,
    pub file: String,
    pub notes: Option<String>,
    pub rows: Vec<RowResult>,
    pub figures: Vec<DrawnFigure>,
    /// The `within` axes when the experiment asks for a sensitivity summary: then the
    /// summary replaces the table of every row (the rows stay in rows.csv).
    pub sensitivity: Option<Vec<String>>,
    /// The timestep search of a `[tune]` section and the label of the row it searched from.
    pub tune: Option<(String, TuneOutcome)>,
}

fn paper(r: &RowResult) -> String {
    r.paper
        .as_ref()
        .map(PaperValue::render)
        .unwrap_or_else(|| "-".into())
}

fn success(r: &RowResult) -> String {
    r.mc.as_ref().map_or("-".into(), |m| {
        format!(
            "{:.2}% [{:.2}, {:.2}]",
            100.0 * m.success(),
            100.0 * m.success_interval.0,
            100.0 * m.success_interval.1
        )
    })
}

fn main_table(rows: &[RowResult]) -> String {
    let mut out = md_row(
        &[
            "timesteps [s]",
            "method",
            "between samples",
            "inputs",
            "actions",
            "transitions",
            "self-loops",
            "domain cells",
            "guarantee (ours)",
            "paper",
            "escaping pairs",
            "closed loop from I: success [95% CI]",
            "unpredicted",
            "crossed between samples",
            "stress failures",
        ]
        .map(String::from),
    );
    out += &md_row(&vec!["---".to_string(); 15]);
    for r in rows {
        out += &md_row(&[
            r.row.clone(),
            r.method.to_string(),
            r.between_samples.clone(),
            r.inputs.to_string(),
            r.actions.to_string(),
            r.stats.transitions.to_string(),
            format!("{:.1}%", 100.0 * r.stats.self_loop_share()),
            r.domain_cells.to_string(),
            format!("**{}**", render_guarantee(r.guarantee)),
            paper(r),
            r.escapes.as_ref().map_or("-".into(), |e| {
                format!("{} / {}", e.escaping_pairs, e.pairs_checked)
            }),
            success(r),
            r.mc.as_ref()
                .map_or("-".into(), |m| m.unpredicted.to_string()),
            r.mc.as_ref().map_or("-".into(), |m| {
                if r.between_samples == "avoid" {
                    format!("{} (failures)", m.between_samples)
                } else {
                    m.intersample.to_string()
                }
            }),
            r.stress
                .as_ref()
                .map_or("-".into(), |m| format!("{} / {}", m.failures(), m.runs)),
        ]);
    }
    out
}

fn sampled_table(rows: &[RowResult]) -> Option<String> {
    let sampled: Vec<&RowResult> = rows.iter().filter(|r| r.sampled.is_some()).collect();
    if sampled.is_empty() {
        return None;
    }
    let mut out = md_row(
        &[
            "row",
            "N",
            "seed",
            "coverage",
            "inclusion violations",
            "pairs with a miss [95% CI]",
            "missing mass (95% upper)",
            "Good-Turing",
            "claimed",
            "certified",
            "build s",
            "growth-bound build s",
        ]
        .map(String::from),
    );
    out += &md_row(&vec!["---".to_string(); 12]);
    for r in sampled {
        let s = r.sampled.as_ref().expect("filtered");
        let a = &s.audit;
        out += &md_row(&[
            r.row.clone(),
            s.samples.to_string(),
            s.seed.to_string(),
            format!("{:.3}", a.coverage),
            a.inclusion_violations.to_string(),
            format!(
                "{:.2}% [{:.2}, {:.2}]",
                100.0 * a.validation_miss_share(),
                100.0 * a.miss_share_interval.0,
                100.0 * a.miss_share_interval.1
            ),
            format!("{:.1e}", a.missing_mass_upper),
            format!("{:.1e}", a.good_turing),
            render_guarantee(r.guarantee),
            a.certified_guarantee.map_or(
                format!("not certified ({:.1}% of cells)", 100.0 * a.certified_share),
                |g| format!("{g:.2}"),
            ),
            format!("{:.2}", r.build_s),
            format!("{:.2}", s.gb_build_s),
        ]);
    }
    Some(out)
}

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
fn local_bound_findings(rows: &[RowResult]) -> String {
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

fn between_samples_findings(rows: &[RowResult]) -> String {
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
fn measured(rows: &[RowResult]) -> String {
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
    let runs: Vec<&RowResult> = rows.iter().filter(|r| r.mc.is_some()).collect();
    if !runs.is_empty() {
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
            " Closed loop from I: {failed} of {total} runs failed over the {} feasible rows; \
             {inter} crossed an obstacle between sampling instants.",
            runs.len()
        );
    }
    out
}

fn guarantee_cell(b: &Option<Best>) -> String {
    b.as_ref().map_or("infeasible".into(), |b| {
        format!("{:.2} ({})", b.guarantee, b.choice)
    })
}

/// The sensitivity summary: the spread per group, the comparison per setting, the rows
/// where the temporal group alone is feasible, and a paragraph of what the comparison
/// depends on, all computed from the rows.
fn sensitivity_section(rows: &[RowResult], within: &[String]) -> String {
    let summary = summarize(rows, within);
    let mut out = String::from("Per row group, over every setting and every input grid:\n\n");
    out += &md_row(&[
        "group".into(),
        "rows".into(),
        "feasible".into(),
        "min".into(),
        "median".into(),
        "max".into(),
        "feasible, crossing a wall from I".into(),
    ]);
    out += "|---|---:|---:|---:|---:|---:|---:|\n";
    for g in &summary.groups {
        let (lo, mid, hi) = match g.spread {
            Some((a, b, c)) => (format!("{a:.2}"), format!("{b:.2}"), format!("{c:.2}")),
            None => ("-".into(), "-".into(), "-".into()),
        };
        out += &md_row(&[
            g.group.clone(),
            g.rows.to_string(),
            g.feasible.to_string(),
            lo,
            mid,
            hi,
            g.crossing.to_string(),
        ]);
    }
    let Some(first) = summary.settings.first() else {
        out += "\nNo group has more than one timestep: nothing to compare.\n\n";
        return out;
    };
    let axes: Vec<&str> = first.setting.iter().map(|(n, _)| n.as_str()).collect();
    let _ = writeln!(
        out,
        "\nPer setting (one value of every axis but {}): the temporal group against the best \
         single-timestep row of the same setting.\n",
        if within.is_empty() {
            "none".to_string()
        } else {
            within
                .iter()
                .map(|w| format!("`{w}`"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    let mut header: Vec<String> = vec!["temporal group".into()];
    header.extend(axes.iter().map(|a| a.to_string()));
    header.extend(
        [
            "temporal feasible",
            "temporal best",
            "single feasible",
            "single best",
            "verdict",
        ]
        .map(String::from),
    );
    out += &md_row(&header);
    out += &format!("|{}\n", "---|".repeat(header.len()));
    for c in &summary.settings {
        let mut cells = vec![c.temporal_group.clone()];
        cells.extend(c.setting.iter().map(|(_, v)| v.clone()));
        cells.extend([
            format!("{} of {}", c.temporal_feasible, c.temporal_rows),
            guarantee_cell(&c.temporal_best),
            format!("{} of {}", c.single_feasible, c.single_rows),
            guarantee_cell(&c.single_best),
            c.verdict.describe().into(),
        ]);
        out += &md_row(&cells);
    }
    out.push('\n');
    if !summary.pairings.is_empty() {
        out += &pairing_table(&summary);
    }
    out += &sensitivity_findings(&summary, rows, within);
    out.push_str("\n\n");
    out
}

/// Settings that favour the temporal group with each choice of its `within` axes held
/// against each choice of the single rows': rows the temporal choices, columns the single.
fn pairing_table(summary: &Sensitivity) -> String {
    let mut singles: Vec<&str> = Vec::new();
    for p in &summary.pairings {
        if !singles.contains(&p.single_choice.as_str()) {
            singles.push(&p.single_choice);
        }
    }
    let mut out = String::from(
        "The same comparison with the input grids held fixed: settings where the temporal \
         group with the grid of the row beats the single rows with the grid of the column \
         (or is feasible where none of them is), and settings where they beat it:\n\n",
    );
    let mut header = vec!["temporal group, grid".to_string()];
    header.extend(singles.iter().map(|s| format!("singles, {s}")));
    out += &md_row(&header);
    out += &format!("|{}\n", "---|".repeat(header.len()));
    let mut current: Option<(&str, &str)> = None;
    let mut cells: Vec<String> = Vec::new();
    for p in &summary.pairings {
        let key = (p.temporal_group.as_str(), p.temporal_choice.as_str());
        if current != Some(key) {
            if !cells.is_empty() {
                out += &md_row(&cells);
            }
            cells = vec![format!("{}, {}", key.0, key.1)];
            current = Some(key);
        }
        cells.push(format!(
            "{} better, {} worse of {}",
            p.favouring, p.against, p.settings
        ));
    }
    if !cells.is_empty() {
        out += &md_row(&cells);
    }
    out.push('\n');
    out
}

/// What the pairings say of the `within` choices: per temporal choice, the range over the
/// single rows' choices of the settings it wins and loses.
fn grid_dependence(summary: &Sensitivity) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut seen: Vec<(&str, &str)> = Vec::new();
    for p in &summary.pairings {
        let key = (p.temporal_group.as_str(), p.temporal_choice.as_str());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let same: Vec<_> = summary
            .pairings
            .iter()
            .filter(|q| (q.temporal_group.as_str(), q.temporal_choice.as_str()) == key)
            .collect();
        let range = |f: &dyn Fn(&&Pairing) -> usize| {
            let lo = same.iter().map(f).min().unwrap_or(0);
            let hi = same.iter().map(f).max().unwrap_or(0);
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo} to {hi}")
            }
        };
        parts.push(format!(
            "with {} it is better in {} and worse in {} of {} settings",
            key.1,
            range(&|q| q.favouring),
            range(&|q| q.against),
            p.settings
        ));
    }
    if parts.is_empty() {
        return String::new();
    }
    format!(
        "With the grids held fixed (against each grid of the single rows): {}. ",
        parts.join("; ")
    )
}

fn sensitivity_findings(summary: &Sensitivity, rows: &[RowResult], within: &[String]) -> String {
    let n = summary.settings.len();
    let counts = summary.verdict_counts();
    let mut out = format!("Of the {n} settings: ");
    out += &counts
        .iter()
        .map(|(v, k)| format!("{} in {k}", v.describe()))
        .collect::<Vec<_>>()
        .join(", ");
    out += ". ";
    let favouring = summary
        .settings
        .iter()
        .filter(|s| s.verdict.favours_temporal())
        .count();
    if favouring == 0 {
        out += "The paper's conclusion (the temporal abstraction feasible where single \
                timesteps of the same size are not, or better than them) holds in none of \
                the settings. ";
    } else {
        // An axis the conclusion depends on: every favouring setting has one value of it.
        let by_value = summary.by_axis_value();
        let mut needs = Vec::new();
        for (name, value, fav, total) in &by_value {
            let others_favour = by_value
                .iter()
                .any(|(n2, v2, f2, _)| n2 == name && v2 != value && *f2 > 0);
            if *fav == favouring && !others_favour && *total < n {
                needs.push(format!("{name} = {value}"));
            }
        }
        let _ = write!(
            out,
            "The paper's conclusion holds in {favouring} of {n} settings{}. ",
            if needs.is_empty() {
                String::new()
            } else {
                format!(", all of them with {}", needs.join(" and "))
            }
        );
        let shares: Vec<String> = by_value
            .iter()
            .map(|(name, value, fav, total)| format!("{name} = {value}: {fav} of {total}"))
            .collect();
        let _ = write!(
            out,
            "Settings that support it, per axis value: {}. ",
            shares.join("; ")
        );
        let against = summary.shared_by(|s| !s.verdict.favours_temporal());
        if favouring < n && !against.is_empty() {
            let _ = write!(
                out,
                "Every setting where it does not hold has {}. ",
                against
                    .iter()
                    .map(|(name, value)| format!("{name} = {value}"))
                    .collect::<Vec<_>>()
                    .join(" and ")
            );
        }
    }
    out += &grid_dependence(summary);
    let crossing: usize = summary.groups.iter().map(|g| g.crossing).sum();
    if crossing > 0 {
        let _ = write!(
            out,
            "{crossing} feasible rows have a closed loop from I that crosses a wall between \
             sampling instants (allowed under `ignore`): their guarantees are for paths \
             through walls. "
        );
    }
    // The temporal rows feasible where every single row of their setting is infeasible.
    let only: Vec<String> = summary
        .settings
        .iter()
        .filter(|s| s.verdict == Verdict::TemporalOnly)
        .flat_map(|s| {
            rows.iter().filter(move |r| {
                r.group == s.temporal_group
                    && r.guarantee.is_some()
                    && r.setting
                        .iter()
                        .filter(|(name, _)| !within.contains(name))
                        .eq(s.setting.iter())
            })
        })
        .map(|r| format!("{} ({})", r.row, render_guarantee(r.guarantee)))
        .collect();
    if !only.is_empty() {
        let _ = write!(
            out,
            "Temporal rows feasible where every single row of their setting is infeasible: {}.",
            only.join("; ")
        );
    }
    out
}

/// The timestep search: every set it evaluated, and a sentence on the best against the row
/// it started from (both are rows of the table above, closed loop included).
fn tune_section(base: &str, outcome: &TuneOutcome, rows: &[RowResult]) -> String {
    let best = outcome.best();
    let mut out = format!(
        "Timestep search from row `{base}` ({} sets evaluated; each set's input grid resized \
         to the budget, one build per set size serving all its sets):\n\n",
        outcome.evaluations.len()
    );
    out += &tune_table(outcome);
    out.push('\n');
    let show = |g: Option<f64>| g.map_or("infeasible".to_string(), |g| format!("{g:.2}"));
    let tuned = rows
        .iter()
        .find(|r| r.row == format!("tuned: {}", best.label()));
    let reference = rows.iter().find(|r| r.row == base);
    let _ = write!(
        out,
        "The best set found is {{{}}} with {} inputs per dimension ({} actions): guarantee {}",
        best.label(),
        best.inputs_per_dim,
        best.actions,
        show(best.guarantee)
    );
    if let Some(r) = reference {
        let _ = write!(out, ", against {} for row `{base}`", show(r.guarantee));
    }
    match tuned.and_then(|t| t.mc.as_ref()) {
        Some(mc) => {
            let _ = write!(
                out,
                ". Its row `tuned: {}` ran {} closed-loop runs from I: {} failed.",
                best.label(),
                mc.runs,
                mc.failures()
            );
        }
        None => out += ".",
    }
    out += "\n\n";
    out
}

pub fn write_report(path: &Path, sections: &[ReportSection], quick: bool) -> std::io::Result<()> {
    let mut out = String::from("# tempo: reproduction report\n\n");
    out += "Generated by `cargo run --release -- reproduce`";
    if quick {
        out += " **with `--quick` settings (coarse grids): not the paper's numbers**";
    }
    out += ". Every number below is read from `results/<experiment>/rows.csv`; the paragraph \
            under each table is generated from the same rows, the notes after it come from \
            the experiment file.\n\n";
    for s in sections {
        let _ = writeln!(out, "## {}\n", s.title);
        let _ = writeln!(
            out,
            "Experiment `{}` ({}); raw rows in `{}/rows.csv`.\n",
            s.name, s.file, s.name
        );
        if let Some(within) = &s.sensitivity {
            out += &sensitivity_section(&s.rows, within);
        } else {
            out += &main_table(&s.rows);
            out.push('\n');
        }
        if let Some((base, outcome)) = &s.tune {
            out += &tune_section(base, outcome, &s.rows);
        }
        if let Some(t) = sampled_table(&s.rows) {
            out += "Audit of the sampled rows:\n\n";
            out += &t;
            out.push('\n');
        }
        if let Some(t) = certificate_table(&s.rows) {
            out += "Probabilistic certificate of the sampled controllers against their closed \
                    loop:\n\n";
            out += &t;
            let _ = writeln!(out, "\n{}\n", certificate_findings(&s.rows));
        }
        if s.sensitivity.is_none() {
            let _ = writeln!(
                out,
                "{}{}{}\n",
                measured(&s.rows),
                between_samples_findings(&s.rows),
                local_bound_findings(&s.rows)
            );
        }
        if let Some(n) = &s.notes {
            let _ = writeln!(out, "{}\n", n.trim());
        }
        for f in &s.figures {
            match &f.skipped {
                None => {
                    let _ = writeln!(out, "![{}]({}/{})\n", f.title, s.name, f.file);
                    let _ = writeln!(out, "*{}* (`{}/{}`)\n", f.title, s.name, f.file);
                }
                Some(reason) => {
                    let _ = writeln!(out, "Figure *{}* was not drawn: {reason}.\n", f.title);
                }
            }
        }
    }
    std::fs::write(path, out)
}
