//! The report's section on a growth-bound matrix the file gives: entry by entry beside the
//! bound derived from the equations and the largest Jacobian entries sampled over X, at the
//! inputs the file lists, and what the check of each row that uses it found.

use crate::plan::given_bound::{Verdict, check, given_at};
use crate::plan::schema::ExperimentConfig;
use crate::row_result::RowResult;
use std::fmt::Write as _;

/// The markdown section, or `None` where the file gives no matrix. `rows` are the finished
/// rows (none in `tempo system`), whose `growth_bound` column records each check.
pub fn given_bound_section(config: &ExperimentConfig, rows: &[RowResult]) -> Option<String> {
    let given = config.system.given_bound()?;
    let model = config.system.equations().ok()?;
    let entries = config.system.given_entries()?.ok()?;
    let (lower, upper) = config.state.cell_box();
    let source = given.source.as_deref().unwrap_or("the file's matrix");
    let mut out = format!(
        "Growth bound `L(u)` over X: derived from the equations (tempo) beside {source} \
         (given), and the largest entry of {} sampled Jacobians over X (sampled: \
         `df_i/dx_i` on the diagonal, `|df_i/dx_j|` off it). An entry marked **!** lies \
         below the sampled one, so it is not a bound.\n\n",
        given.samples
    );
    let mut below = [0usize; 2];
    let at = check(
        &model,
        &entries,
        (&lower, &upper),
        &given.inputs,
        given.samples,
        given.seed,
    );
    for (u, checks) in &at.at {
        let named: Vec<String> = model
            .inputs
            .iter()
            .zip(u)
            .map(|(name, v)| format!("{name} = {v}"))
            .collect();
        if let Err((i, j, v)) = given_at(&entries, u) {
            let _ = writeln!(
                out,
                "At {}, the given L[{i}][{j}] is {v}.\n",
                named.join(", ")
            );
            continue;
        }
        if checks.iter().any(|c| c.derived.is_none()) {
            let _ = writeln!(out, "At input {u:?} the derived bound failed.\n");
            continue;
        }
        let _ = writeln!(out, "Input {}:\n", named.join(", "));
        out += "| entry | tempo | given | sampled |\n| --- | --- | --- | --- |\n";
        for c in checks {
            let s = c.sampled;
            let mark = |v: f64, which: usize, below: &mut [usize; 2]| {
                if v < s {
                    below[which] += 1;
                    format!("{v:.6e} **!**")
                } else {
                    format!("{v:.6e}")
                }
            };
            let t = mark(c.derived.unwrap_or(f64::NAN), 0, &mut below);
            let r = mark(c.given, 1, &mut below);
            let _ = writeln!(
                out,
                "| L[{}][{}] ({} / {}) | {t} | {r} | {s:.6e} |",
                c.row, c.column, model.states[c.row], model.states[c.column]
            );
        }
        out.push('\n');
    }
    if !given.inputs.is_empty() {
        let _ = writeln!(
            out,
            "Entries below the sampled Jacobian: {} of tempo's, {} of the given matrix's, \
             over {} inputs.\n",
            below[0],
            below[1],
            given.inputs.len()
        );
    }
    let using: Vec<&RowResult> = rows
        .iter()
        .filter(|r| r.growth_bound.starts_with("given"))
        .collect();
    if !using.is_empty() {
        let unsound: Vec<String> = using
            .iter()
            .filter(|r| r.growth_bound == Verdict::Unsound.row_label())
            .map(|r| format!("`{}`", r.row))
            .collect();
        let _ = writeln!(
            out,
            "{} of {} rows build with the given matrix, checked at every input of the row \
             ({} samples of X each). {}\n",
            using.len(),
            rows.len(),
            given.samples,
            if unsound.is_empty() {
                "No entry is below a sampled Jacobian entry.".to_string()
            } else {
                format!(
                    "**Unsound:** an entry is below a sampled Jacobian entry in rows {}: \
                     their successors may miss reachable cells, and their guarantees are \
                     not guarantees.",
                    unsound.join(", ")
                )
            }
        );
    }
    Some(out)
}
