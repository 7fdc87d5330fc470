//! Bad experiment files are refused before any work, with the file and the key named.

use std::path::Path;
use tempo::experiment::{Experiment, validate};

const GOOD: &str = r#"
title = "test"
[system]
kind = "pendulum"
g = 9.81
l = 1.0
[state]
lower = [-3.2, -10.0]
upper = [6.3, 10.0]
cell_size = [0.2, 0.2]
[input]
lower = [-6.0]
upper = [6.0]
[integration]
max_substep = 0.01
[spec]
initial = { lower = [-0.1, -0.5], upper = [0.1, 0.5] }
targets = [{ lower = [2.8, -1.0], upper = [3.4, 1.0] }]
[cost]
kind = "effort"
epsilon = 1e-9
[[rows]]
timesteps = [0.1, 0.2]
input_step = [1.5]
"#;

/// The error message for `GOOD` with `from` replaced by `to`.
fn error_for(from: &str, to: &str) -> String {
    assert!(
        GOOD.contains(from),
        "the test edits a line that exists: {from}"
    );
    let text = GOOD.replacen(from, to, 1);
    let file = Path::new("experiments/broken.toml");
    match Experiment::parse(file, &text) {
        Err(e) => e.to_string(),
        Ok(exp) => match validate(&exp, false, false) {
            Err(e) => e.to_string(),
            Ok(()) => panic!("accepted a bad file: {from} -> {to}"),
        },
    }
}

fn assert_names(message: &str, words: &[&str]) {
    assert!(
        message.contains("experiments/broken.toml"),
        "no file in: {message}"
    );
    for w in words {
        assert!(message.contains(w), "`{w}` missing from: {message}");
    }
}

#[test]
fn the_good_file_is_accepted() {
    let exp = Experiment::parse(Path::new("good.toml"), GOOD).unwrap();
    validate(&exp, false, false).unwrap();
    validate(&exp, true, false).unwrap();
}

#[test]
fn missing_key() {
    let m = error_for("max_substep = 0.01\n", "");
    assert_names(&m, &["max_substep"]);
}

#[test]
fn unknown_key_is_refused_not_ignored() {
    let m = error_for(
        "max_substep = 0.01",
        "max_substep = 0.01\nmax_substeps = 0.1",
    );
    assert_names(&m, &["max_substeps"]);
}

#[test]
fn wrong_dimension() {
    let m = error_for("cell_size = [0.2, 0.2]", "cell_size = [0.2, 0.2, 0.2]");
    assert_names(&m, &["state.cell_size", "expected 2 values", "found 3"]);
    let m = error_for("input_step = [1.5]", "input_step = [1.5, 1.5]");
    assert_names(&m, &["rows[0].input_step", "expected 1 values"]);
    let m = error_for(
        "initial = { lower = [-0.1, -0.5], upper = [0.1, 0.5] }",
        "initial = { lower = [-0.1], upper = [0.1, 0.5] }",
    );
    assert_names(&m, &["spec.initial.lower"]);
}

#[test]
fn lower_above_upper() {
    let m = error_for("upper = [6.3, 10.0]", "upper = [6.3, -11.0]");
    assert_names(&m, &["state.lower", "dimension 1", "above upper bound"]);
}

#[test]
fn non_positive_step_or_timestep() {
    let m = error_for("cell_size = [0.2, 0.2]", "cell_size = [0.2, 0.0]");
    assert_names(&m, &["state.cell_size[1]", "positive"]);
    let m = error_for("timesteps = [0.1, 0.2]", "timesteps = [0.1, -0.2]");
    assert_names(&m, &["rows[0].timesteps[1]", "positive"]);
    let m = error_for("max_substep = 0.01", "max_substep = 0");
    assert_names(&m, &["max_substep"]);
    let m = error_for("input_step = [1.5]", "input_step = [-1.5]");
    assert_names(&m, &["rows[0].input", "step"]);
    let m = error_for("timesteps = [0.1, 0.2]", "timesteps = [0.1, 0.1]");
    assert_names(&m, &["rows[0].timesteps", "twice"]);
}

#[test]
fn unknown_system() {
    let m = error_for("kind = \"pendulum\"", "kind = \"quadrotor\"");
    assert_names(&m, &["quadrotor", "pendulum", "vehicle"]);
}

#[test]
fn impossible_specifications() {
    let m = error_for(
        "initial = { lower = [-0.1, -0.5], upper = [0.1, 0.5] }",
        "initial = { lower = [-0.1, -0.5], upper = [0.1, 50.0] }",
    );
    assert_names(&m, &["spec.initial", "not inside the state box"]);
    let m = error_for(
        "targets = [{ lower = [2.8, -1.0], upper = [3.4, 1.0] }]",
        "targets = [{ lower = [2.8, -1.0], upper = [3.4, 1.0] }]\nobstacles = [{ lower = [3.0, 0.0], upper = [4.0, 1.0] }]",
    );
    assert_names(&m, &["spec.obstacles[0]", "meets the target"]);
    let m = error_for("epsilon = 1e-9", "epsilon = 0.0");
    assert_names(&m, &["cost.epsilon", "positive"]);
}

#[test]
fn grid_too_large_is_refused_with_the_number() {
    let m = error_for("cell_size = [0.2, 0.2]", "cell_size = [1e-6, 1e-6]");
    assert_names(&m, &["state.cell_size", "cells"]);
}

#[test]
fn a_row_too_large_for_memory_is_refused_with_the_estimate() {
    // 2.1e9 cells x 9 actions: terabytes, more than any machine this runs on.
    let text = GOOD.replacen("cell_size = [0.2, 0.2]", "cell_size = [0.0003, 0.0003]", 1);
    let exp = Experiment::parse(Path::new("experiments/broken.toml"), &text).unwrap();
    let message = validate(&exp, false, false).unwrap_err().to_string();
    assert_names(
        &message,
        &["needs an estimated", "GiB", "--force", "0.1, 0.2"],
    );
    // --force skips the estimate (the run itself is not attempted here).
    validate(&exp, false, true).unwrap();
}
