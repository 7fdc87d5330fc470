//! `results/REPORT.md`: every experiment's table with our numbers beside the paper's, a
//! paragraph of measured facts generated from the rows (so it never goes stale), and the
//! experiment file's own `notes` for what the numbers cannot say by themselves.

use super::config::PaperValue;
use super::results::{RowResult, render_guarantee};
use crate::figures::DrawnFigure;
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
}

fn paper(r: &RowResult) -> String {
    r.paper
        .as_ref()
        .map(PaperValue::render)
        .unwrap_or_else(|| "-".into())
}

fn md_row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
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
            "inputs",
            "actions",
            "transitions",
            "self-loops",
            "guarantee (ours)",
            "paper",
            "escaping pairs",
            "closed loop from I: success [95% CI]",
            "unpredicted",
            "inter-sample",
            "stress failures",
        ]
        .map(String::from),
    );
    out += &md_row(&vec!["---".to_string(); 13]);
    for r in rows {
        out += &md_row(&[
            r.row.clone(),
            r.method.to_string(),
            r.inputs.to_string(),
            r.actions.to_string(),
            r.stats.transitions.to_string(),
            format!("{:.1}%", 100.0 * r.stats.self_loop_share()),
            format!("**{}**", render_guarantee(r.guarantee)),
            paper(r),
            r.escapes.as_ref().map_or("-".into(), |e| {
                format!("{} / {}", e.escaping_pairs, e.pairs_checked)
            }),
            success(r),
            r.mc.as_ref()
                .map_or("-".into(), |m| m.unpredicted.to_string()),
            r.mc.as_ref()
                .map_or("-".into(), |m| m.intersample.to_string()),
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
        out += &main_table(&s.rows);
        out.push('\n');
        if let Some(t) = sampled_table(&s.rows) {
            out += "Audit of the sampled rows:\n\n";
            out += &t;
            out.push('\n');
        }
        let _ = writeln!(out, "{}\n", measured(&s.rows));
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
