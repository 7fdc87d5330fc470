//! `results/REPORT.md`: every experiment's table with our numbers beside the paper's, a
//! paragraph of measured facts generated from the rows (so it never goes stale), and the
//! experiment file's own `notes` for what the numbers cannot say by themselves.

use super::certificate::{certificate_findings, certificate_table};
use super::console::{render_guarantee, render_outcome};
use super::findings::{between_samples_findings, local_bound_findings, measured};
use super::sensitivity_report::sensitivity_section;
use super::tables::md_row;
use super::tune::tune_table;
use crate::figures::DrawnFigure;
use crate::objective::SpecKind;
use crate::row_result::{PaperValue, RowResult};
use crate::synthesis::uncovered::uncovered_lines;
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
    /// The derived growth bound beside the file's matrix, rendered.
    pub given_bound: Option<String>,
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

/// Which rows' guarantees are proofs: one line before the table.
fn rigor_line(rows: &[RowResult]) -> String {
    let growth: Vec<&RowResult> = rows.iter().filter(|r| r.sampled.is_none()).collect();
    let validated: Vec<&RowResult> = growth
        .iter()
        .copied()
        .filter(|r| r.integration == "validated")
        .collect();
    let sampled = rows.len() - growth.len();
    let mut parts = Vec::new();
    if validated.len() == growth.len() && !growth.is_empty() {
        parts.push(
            "every growth-bound row is validated (each link of its chain enclosed, in \
                    outward arithmetic)"
                .to_string(),
        );
    } else if !validated.is_empty() {
        let names: Vec<String> = validated.iter().map(|r| format!("`{}`", r.row)).collect();
        parts.push(format!(
            "the growth-bound rows {} are validated (each link of their chain enclosed, in \
             outward arithmetic); the others rest on RK4 centres and floating-point radii",
            names.join(", ")
        ));
    } else if !growth.is_empty() {
        parts.push(
            "the growth-bound rows rest on RK4 centres and floating-point radii (`[integration] \
             method = \"validated\"` encloses every link)"
                .to_string(),
        );
    }
    let unproved: u64 = validated.iter().filter_map(|r| r.unproved_pairs).sum();
    if unproved > 0 {
        parts.push(format!(
            "{unproved} (cell, input) pairs of the validated rows could not be enclosed and \
             are unavailable"
        ));
    }
    if sampled > 0 {
        parts.push("sampled rows claim no guarantee; their audit measures it".to_string());
    }
    format!("Rigor: {}.", parts.join("; "))
}

/// What the outcome column means for rows that hold a set, and what their runs must do.
fn specification_line(rows: &[RowResult]) -> Option<String> {
    let kind = rows
        .iter()
        .map(|r| r.spec)
        .find(|&k| k != SpecKind::ReachAvoid)?;
    Some(match kind {
        SpecKind::Safety => "Specification: safety. The outcome column gives the maximal \
             controlled-invariant set of each row's abstraction (the cells from which some \
             action keeps every successor in the set, for ever), its share of X, and whether \
             every initial cell lies in it; the controller takes the safe action of the \
             longest timestep unless the file prefers the shortest. A closed-loop run succeeds \
             when it stays in the safe set at every sampling instant of the horizon (and, \
             under `avoid`, at every fine step between them); \"left set\" counts the runs \
             that did not."
            .to_string(),
        SpecKind::ReachAndStay => "Specification: reach and stay. The outcome column gives \
             the worst-case cost of reaching the target's maximal controlled-invariant part, \
             and that part's size; a closed-loop run succeeds when it arrives there within \
             its bound and then stays in the target for the horizon; \"left set\" counts \
             the runs that arrived and left."
            .to_string(),
        SpecKind::Ltl => "Specification: co-safe temporal logic. The outcome column gives \
             the worst-case cost of satisfying the formula from I, the states of its minimal \
             automaton, and how many sets of automaton states the controller's memory takes \
             (a cell across a region's boundary may read it or not, so the controller \
             remembers every state the run may be in). A closed-loop run succeeds when the \
             automaton, reading the true state at each sampling instant, accepts within the \
             bound; \"violated\" counts the runs whose word can no longer satisfy it, an \
             unpredicted run is one whose true reading the cell's labels rule out."
            .to_string(),
        SpecKind::ReachAvoid => return None,
    })
}

fn main_table(rows: &[RowResult]) -> String {
    let with_paper = rows.iter().any(|r| r.paper.is_some());
    let mut header: Vec<String> = [
        "timesteps [s]",
        "method",
        "between samples",
        "inputs",
        "actions",
        "transitions",
        "self-loops",
        "domain cells",
        "initial cells covered",
        "guarantee (ours)",
        "paper",
        "escaping pairs",
        "closed loop from I: success [95% CI]",
        "unpredicted",
        "crossed between samples",
        "stress failures",
    ]
    .map(String::from)
    .to_vec();
    if !with_paper {
        header.retain(|h| h != "paper");
    }
    let mut out = md_row(&header);
    out += &md_row(&vec!["---".to_string(); header.len()]);
    for r in rows {
        let mut line = vec![
            r.row.clone(),
            r.method.to_string(),
            r.between_samples.clone(),
            r.inputs.to_string(),
            r.actions.to_string(),
            r.stats.transitions.to_string(),
            format!("{:.1}%", 100.0 * r.stats.self_loop_share()),
            r.domain_cells.to_string(),
            format!("{} of {}", r.initial_in_domain, r.initial_cells),
            format!("**{}**", render_outcome(r)),
        ];
        if with_paper {
            line.push(paper(r));
        }
        line.extend([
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
        out += &md_row(&line);
    }
    out
}

/// The initial cells of each infeasible row that have no value, with their boxes and why
/// (the first [`UNCOVERED_LISTED`] of each row).
fn uncovered_section(rows: &[RowResult]) -> String {
    let mut out = String::new();
    for r in rows.iter().filter(|r| !r.uncovered_initial.is_empty()) {
        let _ = writeln!(
            out,
            "Row `{}` is infeasible: {} of its {} initial cells have no value.\n",
            r.row,
            r.uncovered_initial.len(),
            r.initial_cells
        );
        for line in uncovered_lines(&r.uncovered_initial, UNCOVERED_LISTED) {
            let _ = writeln!(out, "- {line}");
        }
        out.push('\n');
    }
    out
}

const UNCOVERED_LISTED: usize = 10;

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
            match a.certified_guarantee {
                Some(g) => format!("{g:.2}"),
                // The certification evaluates a controller's worst-case cost to a target.
                None if !r.spec.certifiable() => "not applicable".into(),
                None => format!("not certified ({:.1}% of cells)", 100.0 * a.certified_share),
            },
            format!("{:.2}", r.build_s),
            format!("{:.2}", s.gb_build_s),
        ]);
    }
    Some(out)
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

/// Where a report sits and what wrote it, for its header and its links.
#[derive(Clone, Debug)]
pub struct ReportHeader {
    /// The command that wrote it, as the reader would type it.
    pub command: String,
    /// `--quick` settings.
    pub quick: bool,
    /// The report of one experiment, in its own folder (links are then relative to it);
    /// else the report of several, one folder above theirs.
    pub single: bool,
}

pub fn write_report(
    path: &Path,
    sections: &[ReportSection],
    header: &ReportHeader,
) -> std::io::Result<()> {
    let mut out = if header.single {
        let title = sections.first().map_or("", |s| s.title.as_str());
        format!("# {title}\n\n")
    } else {
        String::from("# tempo: reproduction report\n\n")
    };
    let _ = write!(out, "Generated by `{}`", header.command);
    if header.quick {
        out += " **with `--quick` settings (coarse grids)";
        if sections
            .iter()
            .any(|s| s.rows.iter().any(|r| r.paper.is_some()))
        {
            out += ": not the paper's numbers";
        }
        out += "**";
    }
    let rows_file = if header.single {
        "`rows.csv`"
    } else {
        "`<experiment>/rows.csv`"
    };
    let _ = write!(
        out,
        ". Every number below is read from {rows_file}; the paragraph under each table is \
         generated from the same rows, the notes after it come from the experiment file.\n\n"
    );
    for s in sections {
        let folder = if header.single {
            String::new()
        } else {
            format!("{}/", s.name)
        };
        if !header.single {
            let _ = writeln!(out, "## {}\n", s.title);
        }
        let _ = writeln!(
            out,
            "Experiment `{}` ({}); raw rows in `{folder}rows.csv`.\n",
            s.name, s.file
        );
        let _ = writeln!(out, "{}\n", rigor_line(&s.rows));
        if let Some(line) = specification_line(&s.rows) {
            let _ = writeln!(out, "{line}\n");
        }
        // A sensitivity summary stands for its rows (hundreds of them): their tables and
        // each infeasible row's uncovered cells stay in rows.csv.
        if let Some(within) = &s.sensitivity {
            out += &sensitivity_section(&s.rows, within);
        } else {
            out += &main_table(&s.rows);
            out.push('\n');
            out += &uncovered_section(&s.rows);
        }
        if let Some(r) = &s.given_bound {
            out += r;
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
                    let _ = writeln!(out, "![{}]({folder}{})\n", f.title, f.file);
                    let _ = writeln!(out, "*{}* (`{folder}{}`)\n", f.title, f.file);
                }
                Some(reason) => {
                    let _ = writeln!(out, "Figure *{}* was not drawn: {reason}.\n", f.title);
                }
            }
        }
    }
    std::fs::write(path, out)
}
