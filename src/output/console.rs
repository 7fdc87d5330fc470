//! The tables printed on the console after a run: the paper table, the audit of sampled rows,
//! the closed loop, and the summary of several experiments.

use crate::objective::SpecKind;
use crate::row_result::{PaperValue, RowResult};
use crate::simulate::MonteCarlo;
use crate::synthesis::uncovered::uncovered_lines;

/// The guarantee as the paper prints it: two decimals, or "infeasible".
pub fn render_guarantee(g: Option<f64>) -> String {
    g.map(|g| format!("{g:.2}"))
        .unwrap_or_else(|| "infeasible".into())
}

/// What a row found, as its tables print it: the guarantee of a reach-avoid row; a safety
/// row's invariant set (cells and share of X) and whether I lies in it; a reach-and-stay
/// row's guarantee (the cost of reaching the part of the target it can stay in) and the size
/// of that part; a temporal-logic row's guarantee (the cost of satisfying the formula) and
/// the size of its automaton and of the controller's memory.
pub fn render_outcome(r: &RowResult) -> String {
    let held = r.held_cells.unwrap_or(0);
    match r.spec {
        SpecKind::ReachAvoid => render_guarantee(r.guarantee),
        SpecKind::Safety => {
            let share = 100.0 * held as f64 / r.stats.cells.max(1) as f64;
            let initial = if r.guarantee.is_some() {
                "I inside"
            } else {
                "I not inside"
            };
            format!("invariant {held} cells ({share:.1}% of X), {initial}")
        }
        SpecKind::ReachAndStay => {
            format!("{} (stays in {held} cells)", render_guarantee(r.guarantee))
        }
        SpecKind::Ltl => format!(
            "{} (automaton {} states, memory {} sets)",
            render_guarantee(r.guarantee),
            r.automaton_states.unwrap_or(0),
            r.knowledge_sets.unwrap_or(0)
        ),
    }
}

/// A plain-text table of the rows, for the terminal: what each row built and found, the
/// seconds of each stage (build, synthesis, the checks after it with the certificate apart,
/// the Monte Carlo) and the initial cells the domain covers.
pub fn render_table(title: &str, rows: &[RowResult]) -> String {
    let header = [
        "row",
        "method",
        "inputs",
        "actions",
        "cells",
        "transitions",
        "self-loop",
        "build s",
        "synth s",
        "audit s",
        "cert s",
        "MC s",
        "I covered",
        "guarantee",
        "paper",
    ];
    let with_paper = rows.iter().any(|r| r.paper.is_some());
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let certificate_s = r.sampled.as_ref().map(|s| s.audit.certificate_s);
            let mut line = vec![
                r.row.clone(),
                match (r.sampled.is_some(), r.unproved_pairs) {
                    (true, _) => "sampled".to_string(),
                    (false, Some(0)) => "growth bound (validated)".to_string(),
                    (false, Some(n)) => format!("growth bound (validated, {n} pairs unproved)"),
                    (false, None) => "growth bound".to_string(),
                },
                r.inputs.to_string(),
                r.actions.to_string(),
                r.stats.cells.to_string(),
                r.stats.transitions.to_string(),
                format!("{:.1}%", 100.0 * r.stats.self_loop_share()),
                format!("{:.2}", r.build_s),
                format!("{:.2}", r.synth_s),
                format!("{:.2}", r.check_s - certificate_s.unwrap_or(0.0)),
                certificate_s.map_or("-".into(), |c| format!("{c:.2}")),
                format!("{:.2}", r.sim_s),
                format!("{} of {}", r.initial_in_domain, r.initial_cells),
                render_outcome(r),
            ];
            if with_paper {
                line.push(r.paper.as_ref().map(PaperValue::render).unwrap_or_default());
            }
            line
        })
        .collect();
    let head: Vec<String> = header
        .iter()
        .take(if with_paper {
            header.len()
        } else {
            header.len() - 1
        })
        .map(|h| h.to_string())
        .collect();
    format!("{title}\n{}", align(&head, &body))
}

/// Why the infeasible rows are infeasible: for each, the initial cells outside the
/// controller's domain (the first [`UNCOVERED_SHOWN`], with their boxes and reasons);
/// `None` when every row covers I.
pub fn render_uncovered(rows: &[RowResult]) -> Option<String> {
    let mut out = String::new();
    for r in rows.iter().filter(|r| !r.uncovered_initial.is_empty()) {
        out += &format!(
            "row `{}`: {} of {} initial cells have no value{}\n",
            r.row,
            r.uncovered_initial.len(),
            r.initial_cells,
            r.controller_file
                .as_ref()
                .map_or(String::new(), |f| format!(
                    " (the domain's controller is in {f})"
                ))
        );
        for line in uncovered_lines(&r.uncovered_initial, UNCOVERED_SHOWN) {
            out += &format!("  {line}\n");
        }
        if r.uncovered_initial.iter().any(|c| c.touches_face_only) {
            out += "  cells that meet I only on a face are initial cells because a bound of I \
                    lies on a grid line: shrink I slightly, or move the grid, to leave them out\n";
        }
    }
    (!out.is_empty()).then(|| out.trim_end().to_string())
}

/// Uncovered initial cells the console shows per row.
const UNCOVERED_SHOWN: usize = 10;

/// The audit of the sampled rows, for the terminal; `None` when there are none.
pub fn render_sampled_table(rows: &[RowResult]) -> Option<String> {
    let header = [
        "row",
        "N",
        "seed",
        "coverage",
        "inclusion",
        "miss share",
        "mass <=",
        "Good-Turing",
        "claimed",
        "certified",
        "cert. cells",
        "GB guarantee",
        "build s",
        "GB build s",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .filter_map(|r| r.sampled.as_ref().map(|s| (r, s)))
        .map(|(r, s)| {
            let a = &s.audit;
            vec![
                r.row.clone(),
                s.samples.to_string(),
                s.seed.to_string(),
                format!("{:.3}", a.coverage),
                a.inclusion_violations.to_string(),
                format!("{:.4}", a.validation_miss_share()),
                format!("{:.1e}", a.missing_mass_upper),
                format!("{:.1e}", a.good_turing),
                render_guarantee(r.guarantee),
                match a.certified_guarantee {
                    Some(g) => format!("{g:.2}"),
                    None if !r.spec.certifiable() => "not applicable".into(),
                    None => "not certified".into(),
                },
                format!("{:.1}%", 100.0 * a.certified_share),
                render_guarantee(s.gb_guarantee),
                format!("{:.2}", r.build_s),
                format!("{:.2}", s.gb_build_s),
            ]
        })
        .collect();
    if body.is_empty() {
        return None;
    }
    let head: Vec<String> = header.iter().map(|h| h.to_string()).collect();
    Some(format!(
        "Audit of the sampled rows (miss share: pairs with a fresh sample outside the abstraction; \
         mass: 95% upper bound of the missing probability mass)\n{}",
        align(&head, &body)
    ))
}

/// The closed-loop Monte Carlo of every row, for the terminal; `None` when no row has one.
pub fn render_closed_loop_table(rows: &[RowResult]) -> Option<String> {
    let header = [
        "row",
        "guarantee",
        "escaping pairs",
        "runs",
        "success [95% CI]",
        "obst",
        "left",
        "undef",
        "unpred",
        "over",
        "limit",
        "between",
        "inter",
        "mean cost",
        "max cost",
        "max ratio",
        "stress runs",
        "stress fail",
        "stress inter",
        "stress max ratio",
    ];
    let failures = |m: &MonteCarlo| m.failures().to_string();
    // Rows that hold a set count the runs that left it (safety: the safe set at a sampling
    // instant; reach-and-stay: the target after arriving).
    let holds = rows.iter().any(|r| r.spec.holds_a_set());
    // Temporal-logic rows count the runs whose word made the formula false.
    let temporal = rows.iter().any(|r| r.spec == SpecKind::Ltl);
    let body: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| r.mc.is_some() || r.stress.is_some())
        .map(|r| {
            let escaping = r.escapes.as_ref().map_or("-".to_string(), |e| {
                format!(
                    "{}/{} (by {:.2} cells)",
                    e.escaping_pairs, e.pairs_checked, e.max_excess_cells
                )
            });
            let mut line = vec![r.row.clone(), render_outcome(r), escaping];
            match &r.mc {
                Some(m) => {
                    line.extend([
                        m.runs.to_string(),
                        format!(
                            "{:.4} [{:.4}, {:.4}]",
                            m.success(),
                            m.success_interval.0,
                            m.success_interval.1
                        ),
                    ]);
                    line.extend(m.class_counts().map(|n| n.to_string()));
                    line.extend([
                        format!("{:.2}", m.mean_cost),
                        format!("{:.2}", m.max_cost),
                        format!("{:.3}", m.max_ratio),
                    ]);
                }
                None => line.extend(std::iter::repeat_n("-".to_string(), 13)),
            }
            match &r.stress {
                Some(m) => line.extend([
                    m.runs.to_string(),
                    failures(m),
                    m.intersample.to_string(),
                    format!("{:.3}", m.max_ratio),
                ]),
                None => line.extend(std::iter::repeat_n("-".to_string(), 4)),
            }
            if holds {
                for m in [&r.mc, &r.stress] {
                    line.push(m.as_ref().map_or("-".into(), |m| m.left_set.to_string()));
                }
            }
            if temporal {
                for m in [&r.mc, &r.stress] {
                    line.push(m.as_ref().map_or("-".into(), |m| m.violated.to_string()));
                }
            }
            line
        })
        .collect();
    if body.is_empty() {
        return None;
    }
    let mut head: Vec<String> = header.iter().map(|h| h.to_string()).collect();
    if holds {
        head.extend(["left set".to_string(), "stress left set".to_string()]);
    }
    if temporal {
        head.extend(["violated".to_string(), "stress violated".to_string()]);
    }
    Some(format!(
        "Soundness and closed loop: sampled trajectories escaping the growth-bound successors \
         (pairs, and how far outside the predicted box); runs of the concrete ODE from I, failures by class (obstacle, left the box, \
         undefined, unpredicted transition, over the bound, step limit, met an obstacle or left \
         the box between samples under `avoid`), runs crossing an obstacle between samples \
         (inter, a failure under `avoid` only); stress: runs from the whole domain\n{}",
        align(&head, &body)
    ))
}

/// One line per row of every experiment run: the figures a reader looks for first.
pub fn render_summary(experiments: &[(String, Vec<RowResult>)]) -> String {
    let header: Vec<String> = [
        "experiment",
        "row",
        "method",
        "guarantee",
        "paper",
        "closed loop from I",
        "stress failures",
    ]
    .map(String::from)
    .to_vec();
    let body: Vec<Vec<String>> = experiments
        .iter()
        .flat_map(|(name, rows)| {
            rows.iter().map(move |r| {
                vec![
                    name.clone(),
                    r.row.clone(),
                    r.method.clone(),
                    render_outcome(r),
                    r.paper.as_ref().map(PaperValue::render).unwrap_or_default(),
                    r.mc.as_ref().map_or("-".into(), |m| {
                        format!("{:.2}% success", 100.0 * m.success())
                    }),
                    r.stress
                        .as_ref()
                        .map_or("-".into(), |m| format!("{} / {}", m.failures(), m.runs)),
                ]
            })
        })
        .collect();
    format!("Summary\n{}", align(&header, &body))
}

/// Left-aligns the first column, right-aligns the others.
/// A plain-text table: the first column left-aligned, the others right-aligned.
pub fn align(header: &[String], body: &[Vec<String>]) -> String {
    let left: Vec<bool> = (0..header.len()).map(|i| i == 0).collect();
    align_columns(header, body, &left)
}

/// A plain-text table whose columns are left-aligned where `left` says so, else
/// right-aligned.
pub fn align_columns(header: &[String], body: &[Vec<String>], left: &[bool]) -> String {
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for line in body {
        for (w, cell) in width.iter_mut().zip(line) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let render = |cells: &[String]| -> String {
        cells
            .iter()
            .zip(&width)
            .enumerate()
            .map(|(i, (c, w))| {
                if left.get(i).copied().unwrap_or(false) {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = render(header);
    out.push('\n');
    out += &width
        .iter()
        .map(|w| "-".repeat(*w))
        .collect::<Vec<_>>()
        .join("  ");
    out.push('\n');
    for line in body {
        out += &render(line);
        out.push('\n');
    }
    out
}
