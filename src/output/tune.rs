//! The timestep search's files: tune.csv, tune.json and its Markdown table.

use super::error::OutputError;
use super::results::write_text;
use crate::tune_result::TuneOutcome;

/// The timestep search a previous `[tune]` run left in `dir/tune.json`, if any.
pub fn read_tune(dir: &std::path::Path) -> Option<TuneOutcome> {
    let text = std::fs::read_to_string(dir.join("tune.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The search as a Markdown table (printed by `tempo tune`, and in the report).
pub fn tune_table(outcome: &TuneOutcome) -> String {
    let mut out = String::from(
        "| step | timesteps | inputs per dim | actions | transitions | guarantee | domain cells | \
         pass build s | solve s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for (i, e) in outcome.evaluations.iter().enumerate() {
        let mark = if i == outcome.best { "**" } else { "" };
        out += &format!(
            "| {} | {mark}{}{mark} | {} | {} | {} | {mark}{}{mark} | {} | {:.2} | {:.2} |\n",
            e.step,
            e.label(),
            e.inputs_per_dim,
            e.actions,
            e.transitions,
            e.guarantee
                .map_or("infeasible".to_string(), |g| format!("{g:.2}")),
            e.domain,
            e.pass_build_s,
            e.solve_s,
        );
    }
    out
}

/// `tune.csv`: every evaluated set, in order, the best marked.
pub fn tune_csv(outcome: &TuneOutcome) -> String {
    let mut out = String::from(
        "step,timesteps,inputs_per_dim,actions,transitions,guarantee,domain,pass_build_s,\
         solve_s,best\n",
    );
    for (i, e) in outcome.evaluations.iter().enumerate() {
        out += &format!(
            "{},\"{}\",{},{},{},{},{},{:.3},{:.3},{}\n",
            e.step,
            e.label(),
            e.inputs_per_dim,
            e.actions,
            e.transitions,
            e.guarantee
                .map_or("infeasible".to_string(), |g| format!("{g:.6}")),
            e.domain,
            e.pass_build_s,
            e.solve_s,
            i == outcome.best
        );
    }
    out
}

/// Writes a search as `tune.csv` and `tune.json` in `dir`.
pub fn write_tune(dir: &std::path::Path, outcome: &TuneOutcome) -> Result<(), OutputError> {
    let csv = dir.join("tune.csv");
    write_text(&csv, &tune_csv(outcome)).map_err(OutputError::writing(&csv))?;
    let json = dir.join("tune.json");
    let text = serde_json::to_string_pretty(outcome).expect("an outcome serializes");
    write_text(&json, &text).map_err(OutputError::writing(&json))
}
