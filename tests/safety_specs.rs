//! Safety and reach-and-stay through `tempo run`: the invariant set a row holds, the closed
//! loop that must stay in it for the horizon, the tube between samples, the controller file,
//! and the refusals of specifications that do not fit their kind.

mod common;

/// SCOTS's DC-DC boost converter on a coarse grid of SCOTS's points (8 x its eta).
const DCDC: &str = r#"
title = "dcdc"
[system]
kind = "ode"
states = ["i", "v"]
inputs = ["p"]
parameters = { xc = 70.0, xl = 3.0, rc = 0.005, rl = 0.05, ro = 1.0, vs = 1.0 }
f = [
  "-(rl + (p - 1) * ro * rc / (ro + rc)) / xl * i - (p - 1) * ro / (5 * (ro + rc)) / xl * v + vs / xl",
  "(p - 1) * 5 * ro / (ro + rc) / xc * i - v / (xc * (ro + rc))",
]
[state]
grid = "scots"
lower = [1.15, 5.45]
upper = [1.55, 5.85]
cell_size = [0.004, 0.004]
[input]
lower = [1.0]
upper = [2.0]
[integration]
max_substep = 0.1
[spec]
kind = "safety"
between_samples = "ignore"
initial = { lower = [1.2, 5.6], upper = [1.2, 5.6] }
safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.85] }]
[cost]
kind = "time"
[method]
kind = "growth_bound"
[simulation]
runs = 200
stress_runs = 2000
horizon = 60
[audit]
escape_pairs = 500
escape_samples = 20
[[rows]]
label = "0.5"
timesteps = [0.5]
inputs = [[1.0, 2.0]]
[[rows]]
label = "0.5, 1, 2"
timesteps = [0.5, 1.0, 2.0]
inputs = [[1.0, 2.0]]
[[rows]]
label = "0.5, 1, 2 (avoid)"
timesteps = [0.5, 1.0, 2.0]
inputs = [[1.0, 2.0]]
between_samples = "avoid"
"#;

fn number(rows: &common::Rows, row: usize, key: &str) -> f64 {
    let v = rows.field(row, key);
    v.parse()
        .unwrap_or_else(|_| panic!("row {row}: `{key}` = `{v}` is not a number"))
}

#[test]
fn a_safety_row_holds_its_invariant_set_for_the_horizon() {
    let dir = common::scratch("safety-dcdc");
    let rows = common::run_rows(&dir, "dcdc", DCDC);
    for r in 0..3 {
        assert_eq!(rows.field(r, "spec"), "safety");
        let (held, safe, cells) = (
            number(&rows, r, "held_cells"),
            number(&rows, r, "safe_cells"),
            number(&rows, r, "cells"),
        );
        assert!(
            0.0 < held && held <= safe && safe <= cells,
            "row {r}: {held} {safe} {cells}"
        );
        // The domain is the invariant set, and I lies in it.
        assert_eq!(number(&rows, r, "domain_cells"), held);
        assert_eq!(rows.field(r, "guarantee"), "0");
        // Every run from I and from all over the set stays in the safe set for 60 steps.
        for batch in ["mc", "stress"] {
            assert_eq!(
                number(&rows, r, &format!("{batch}_success")),
                1.0,
                "row {r} {batch}"
            );
            assert_eq!(number(&rows, r, &format!("{batch}_left_set")), 0.0);
        }
        assert_eq!(number(&rows, r, "escaping_pairs"), 0.0);
    }
    // More actions cannot shrink a greatest fixed point: the temporal set's 0.5 s actions
    // are the single timestep's.
    let held = |r| number(&rows, r, "held_cells");
    assert!(held(1) >= held(0), "{} < {}", held(1), held(0));
    // The tube between samples only removes actions.
    assert!(held(2) <= held(1), "{} > {}", held(2), held(1));
    assert_eq!(number(&rows, 2, "mc_between_samples"), 0.0);
    assert_eq!(number(&rows, 2, "stress_between_samples"), 0.0);
    // The controller file says what it holds, and `tempo simulate` follows it.
    let header = dir.join("out-dcdc/dcdc/controllers/row02.json");
    let text = std::fs::read_to_string(&header).unwrap();
    assert!(text.contains("\"kind\": \"safety\"") && text.contains("\"horizon\": 60"));
    let (ok, stdout, stderr) = common::tempo(&[
        "simulate",
        "--controller",
        header.to_str().unwrap(),
        "--from",
        "1.2,5.6",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("stayed in the set for the horizon after 60 steps"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_safe_set_smaller_than_x_keeps_runs_out_of_the_rest() {
    // The safe box leaves out a band of high voltage: the invariant set keeps out of it.
    let smaller = DCDC.replace(
        "safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.85] }]",
        "safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.75] }]",
    );
    let dir = common::scratch("safety-smaller");
    let rows = common::run_rows(&dir, "smaller", &smaller);
    let whole = common::run_rows(&dir, "whole", DCDC);
    for r in 0..3 {
        assert!(number(&rows, r, "safe_cells") < number(&whole, r, "safe_cells"));
        let held = number(&rows, r, "held_cells");
        assert!(
            0.0 < held && held < number(&whole, r, "held_cells"),
            "row {r}"
        );
        assert_eq!(number(&rows, r, "stress_left_set"), 0.0, "row {r}");
        assert_eq!(number(&rows, r, "stress_success"), 1.0, "row {r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reach_and_stay_reaches_the_held_part_of_the_target_and_stays() {
    let text = DCDC
        .replace("kind = \"safety\"", "kind = \"reach_and_stay\"")
        .replace(
            "safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.85] }]",
            "targets = [{ lower = [1.25, 5.6], upper = [1.55, 5.84] }]",
        );
    let dir = common::scratch("reach-and-stay");
    let rows = common::run_rows(&dir, "stay", &text);
    for r in 0..3 {
        assert_eq!(rows.field(r, "spec"), "reach_and_stay");
        let held = number(&rows, r, "held_cells");
        assert!(
            0.0 < held && held <= number(&rows, r, "target_cells"),
            "row {r}"
        );
        let guarantee = number(&rows, r, "guarantee");
        assert!(guarantee > 0.0);
        // Runs arrive within their bound and stay in the target for the horizon.
        assert_eq!(number(&rows, r, "mc_success"), 1.0, "row {r}");
        assert_eq!(number(&rows, r, "mc_left_set"), 0.0);
        assert_eq!(number(&rows, r, "stress_left_set"), 0.0);
        assert_eq!(number(&rows, r, "stress_success"), 1.0, "row {r}");
        assert!(number(&rows, r, "mc_max_ratio") <= 1.0 + 1e-9);
    }
    // More timesteps reach the held part no later.
    assert!(number(&rows, 1, "guarantee") <= number(&rows, 0, "guarantee"));
    let _ = std::fs::remove_dir_all(&dir);
}

fn refused(from: &str, to: &str) -> String {
    let m = common::edited_refusal(DCDC, "dcdc.toml", from, to);
    assert!(m.contains("experiments/dcdc.toml"), "no file in: {m}");
    m
}

#[test]
fn a_specification_that_does_not_fit_its_kind_is_refused() {
    let safe = "safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.85] }]";
    let m = refused(
        safe,
        &format!("{safe}\ntargets = [{{ lower = [1.3, 5.6], upper = [1.4, 5.7] }}]"),
    );
    common::assert_says(&m, &["spec.targets", "no target", "reach_and_stay"]);
    let m = refused("kind = \"safety\"", "kind = \"reach_avoid\"");
    common::assert_says(&m, &["spec.targets", "at least one target", "safety"]);
    let m = refused(
        "kind = \"safety\"",
        "kind = \"reach_avoid\"\ntargets = [{ lower = [1.3, 5.6], upper = [1.4, 5.7] }]",
    );
    common::assert_says(&m, &["spec.safe", "only a safety specification"]);
    let m = refused("horizon = 60", "horizon = 0");
    common::assert_says(&m, &["simulation.horizon", "at least 1"]);
}

#[test]
fn a_safe_box_with_where_is_refused_under_avoid_and_read_at_samples_under_ignore() {
    let with_where = DCDC.replace(
        "upper = [1.55, 5.85] }]",
        "upper = [1.55, 5.85], where = [\"i + v <= 7.3\"] }]",
    );
    let avoid = with_where.replace(
        "between_samples = \"ignore\"\ninitial",
        "between_samples = \"avoid\"\ninitial",
    );
    let m = common::refusal("dcdc.toml", &avoid);
    common::assert_says(&m, &["spec.safe[0].where", "avoid", "obstacle"]);
    let dir = common::scratch("safety-where");
    let ignore_rows_only = |text: &str| {
        let avoid_row = "[[rows]]\nlabel = \"0.5, 1, 2 (avoid)\"";
        text[..text.find(avoid_row).expect("the avoid row")].to_string()
    };
    let cut = common::run_rows(&dir, "cut", &ignore_rows_only(&with_where));
    let whole = common::run_rows(&dir, "whole", DCDC);
    for r in 0..2 {
        assert!(number(&cut, r, "safe_cells") < number(&whole, r, "safe_cells"));
        assert_eq!(number(&cut, r, "stress_left_set"), 0.0, "row {r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The timestep of each cell's action in a row's controller table (the last column).
fn timesteps_by_cell(csv: &std::path::Path) -> std::collections::HashMap<String, f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            (
                fields[0].to_string(),
                fields[fields.len() - 1].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_preferred_timestep_is_the_longest_safe_one_or_the_shortest() {
    let dir = common::scratch("safety-prefer");
    let longest = common::run_rows(&dir, "longest", DCDC);
    let shortest_text = DCDC.replace(
        "kind = \"safety\"",
        "kind = \"safety\"\nprefer = \"shortest\"",
    );
    let shortest = common::run_rows(&dir, "shortest", &shortest_text);
    // The invariant set does not depend on the choice.
    for r in 0..3 {
        assert_eq!(
            longest.field(r, "held_cells"),
            shortest.field(r, "held_cells")
        );
        assert_eq!(number(&shortest, r, "stress_success"), 1.0, "row {r}");
    }
    let table = |name: &str| dir.join(format!("out-{name}/{name}/controllers/row02.csv"));
    let (long, short) = (
        timesteps_by_cell(&table("longest")),
        timesteps_by_cell(&table("shortest")),
    );
    assert_eq!(long.len(), short.len(), "the same cells");
    let mut longer = 0;
    for (cell, tau) in &long {
        assert!(*tau >= short[cell], "cell {cell}: {tau} < {}", short[cell]);
        longer += usize::from(*tau > short[cell]);
    }
    assert!(
        longer * 2 > long.len(),
        "most cells have a choice: {longer} of {}",
        long.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tempo check` warns when the safe set holds no whole cell.
#[test]
fn tempo_check_warns_of_a_safe_set_without_cells() {
    let dir = common::scratch("safety-check");
    let file = dir.join("dcdc.toml");
    let text = DCDC.replacen(
        "safe = [{ lower = [1.15, 5.45], upper = [1.55, 5.85] }]",
        "safe = [{ lower = [1.2, 5.6], upper = [1.201, 5.601] }]",
        1,
    );
    assert_ne!(text, DCDC);
    std::fs::write(&file, &text).unwrap();
    let (ok, stdout, stderr) = common::tempo(&["check", file.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    common::assert_says(&stdout, &["the safe set holds no whole cell"]);
}
