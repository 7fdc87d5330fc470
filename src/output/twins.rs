//! The report's comparison of an experiment with its twin: the same rows on the same
//! problem with the system given another way (written as equations, say). Row by row:
//! transitions, guarantee and build time, and a sentence on where they differ.

use super::console::render_guarantee;
use super::tables::md_row;
use crate::row_result::RowResult;
use std::fmt::Write as _;

/// The table and paragraph comparing `rows` with `twin_rows` of experiment `twin`, rows
/// matched by label.
pub fn twin_section(twin: &str, rows: &[RowResult], twin_rows: &[RowResult]) -> String {
    let pairs: Vec<(&RowResult, &RowResult)> = rows
        .iter()
        .filter_map(|r| Some((r, twin_rows.iter().find(|t| t.row == r.row)?)))
        .collect();
    if pairs.is_empty() {
        return format!("No row of `{twin}` has a label of this experiment's rows.\n\n");
    }
    let mut out = format!("Beside the same rows of `{twin}` (its system given by hand):\n\n");
    out += &md_row(
        &[
            "row",
            "method",
            "transitions, by hand",
            "transitions, here",
            "difference",
            "guarantee, by hand",
            "guarantee, here",
            "build s, by hand",
            "build s, here",
        ]
        .map(String::from),
    );
    out += &md_row(&vec!["---".to_string(); 9]);
    let (mut same, mut same_guarantee) = (0, 0);
    for (r, t) in &pairs {
        let diff = r.stats.transitions as i64 - t.stats.transitions as i64;
        same += usize::from(diff == 0);
        let printed = |g: Option<f64>| render_guarantee(g);
        same_guarantee += usize::from(printed(r.guarantee) == printed(t.guarantee));
        out += &md_row(&[
            r.row.clone(),
            r.method.clone(),
            t.stats.transitions.to_string(),
            r.stats.transitions.to_string(),
            format!("{diff:+}"),
            printed(t.guarantee),
            printed(r.guarantee),
            format!("{:.2}", t.build_s),
            format!("{:.2}", r.build_s),
        ]);
    }
    let _ = write!(
        out,
        "\n{same} of {} rows have the same number of transitions and {same_guarantee} the same \
         guarantee to the printed digit.",
        pairs.len()
    );
    let differing: Vec<String> = pairs
        .iter()
        .filter(|(r, t)| r.stats.transitions != t.stats.transitions)
        .map(|(r, t)| {
            let why = if r.method == "sampled" {
                "sampled: the end states differ in their last bits (RK4 here where the file \
                 gives no flow)"
            } else {
                "growth bound: the derived enclosure is wider by rounding"
            };
            format!(
                "{} ({:+} transitions; {why})",
                r.row,
                r.stats.transitions as i64 - t.stats.transitions as i64
            )
        })
        .collect();
    if !differing.is_empty() {
        let _ = write!(out, " They differ in {}.", differing.join("; "));
    }
    out += "\n\n";
    out
}
