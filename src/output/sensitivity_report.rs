//! The report's section on a sweep: how the row groups fare across its settings.

use super::console::render_guarantee;
use super::sensitivity::{Best, Pairing, Sensitivity, Verdict, summarize};
use super::tables::md_row;
use crate::row_result::RowResult;
use std::fmt::Write as _;

fn guarantee_cell(b: &Option<Best>) -> String {
    b.as_ref().map_or("infeasible".into(), |b| {
        format!("{:.2} ({})", b.guarantee, b.choice)
    })
}

/// The sensitivity summary: the spread per group, the comparison per setting, the rows
/// where the temporal group alone is feasible, and a paragraph of what the comparison
/// depends on, all computed from the rows.
pub(super) fn sensitivity_section(rows: &[RowResult], within: &[String]) -> String {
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
