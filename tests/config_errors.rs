//! Bad experiment files are refused before any work, with the file and the key named.

mod common;

use std::path::Path;
use tempo::plan::{Experiment, validate};

const GOOD: &str = concat!(
    r#"
title = "test"
[system]
kind = "ode"
states = ["theta", "omega"]
inputs = ["u"]
parameters = { g = 9.81, l = 1.0 }
f = ["omega", "-(g / l) * sin(theta) + u"]
"#,
    crate::pendulum_problem!()
);

/// The error message for `GOOD` with `from` replaced by `to`, from the library and from
/// `tempo run` and `tempo check`.
fn error_for(from: &str, to: &str) -> String {
    common::edited_refusal(GOOD, "broken.toml", from, to)
}

fn assert_names(message: &str, words: &[&str]) {
    common::assert_names(message, "broken.toml", words)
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
    let m = error_for("kind = \"ode\"", "kind = \"quadrotor\"");
    assert_names(&m, &["quadrotor", "ode"]);
}

#[test]
fn a_retired_built_in_system_says_how_to_write_it() {
    for (kind, example) in [
        ("pendulum", "experiments/pendulum.toml"),
        ("vehicle", "experiments/path_planning.toml"),
    ] {
        let m = error_for(
            "kind = \"ode\"",
            &format!("kind = \"{kind}\"\ng = 9.81\nl = 1.0"),
        );
        assert_names(&m, &["system.kind", kind, "retired", "equations", example]);
    }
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

const FIGURE: &str = "[[figures]]\nkind = \"value_map\"\nrow = \"0.1, 0.2\"\ntitle = \"v\"\n";

#[test]
fn a_figure_of_a_row_that_does_not_exist_is_refused_with_the_labels() {
    let to = FIGURE.replace("0.1, 0.2", "0.3");
    let m = error_for("[[rows]]", &format!("{to}\n[[rows]]"));
    assert_names(
        &m,
        &["figures[0].row", "no row is labelled `0.3`", "\"0.1, 0.2\""],
    );
}

#[test]
fn a_figure_kind_that_shows_one_row_must_name_it_and_others_must_not() {
    let m = error_for(
        "[[rows]]",
        &format!("{}\n[[rows]]", FIGURE.replace("row = \"0.1, 0.2\"\n", "")),
    );
    assert_names(&m, &["figures[0].row", "shows one row"]);
    let m = error_for(
        "[[rows]]",
        &format!("{}\n[[rows]]", FIGURE.replace("value_map", "sweep")),
    );
    assert_names(&m, &["figures[0].row", "shows every row: remove `row`"]);
}

#[test]
fn two_figures_in_one_file_and_unknown_kinds_are_refused() {
    let m = error_for("[[rows]]", &format!("{FIGURE}{FIGURE}\n[[rows]]"));
    assert_names(&m, &["figures[1].name", "value_map.svg"]);
    let m = error_for(
        "[[rows]]",
        &format!("{}\n[[rows]]", FIGURE.replace("value_map", "pie_chart")),
    );
    assert_names(&m, &["pie_chart", "kind"]);
}

#[test]
fn a_value_map_of_a_three_dimensional_state_is_refused() {
    let text = GOOD
        .replace(
            "states = [\"theta\", \"omega\"]\ninputs = [\"u\"]",
            "states = [\"x\", \"y\", \"theta\"]\ninputs = [\"speed\", \"turn\"]",
        )
        .replace(
            "f = [\"omega\", \"-(g / l) * sin(theta) + u\"]",
            "f = [\"speed * cos(theta)\", \"speed * sin(theta)\", \"turn\"]",
        )
        .replace("[-3.2, -10.0]", "[0.0, 0.0, -3.5]")
        .replace("[6.3, 10.0]", "[10.0, 10.0, 3.5]")
        .replace("cell_size = [0.2, 0.2]", "cell_size = [0.5, 0.5, 0.5]")
        .replace("[-6.0]", "[-1.0, -1.0]")
        .replace("[6.0]", "[1.0, 1.0]")
        .replace(
            "lower = [-0.1, -0.5], upper = [0.1, 0.5]",
            "lower = [1.0, 1.0, 0.0], upper = [1.0, 1.0, 0.0]",
        )
        .replace(
            "lower = [2.8, -1.0], upper = [3.4, 1.0]",
            "lower = [8.0, 8.0, -3.5], upper = [9.0, 9.0, 3.5]",
        )
        .replace("input_step = [1.5]", "input_step = [1.0, 1.0]")
        + FIGURE;
    let exp = Experiment::parse(Path::new("experiments/broken.toml"), &text).unwrap();
    let m = validate(&exp, false, false).unwrap_err().to_string();
    assert_names(&m, &["figures[0].kind", "2-dimensional state"]);
}

#[test]
fn an_unknown_between_samples_value_is_refused_with_the_choices() {
    let m = error_for("[spec]\n", "[spec]\nbetween_samples = \"sometimes\"\n");
    assert_names(&m, &["between_samples", "sometimes", "ignore", "avoid"]);
    let m = error_for(
        "input_step = [1.5]",
        "input_step = [1.5]\nbetween_samples = 1",
    );
    assert_names(&m, &["between_samples"]);
}

#[test]
fn between_samples_defaults_to_avoid_and_a_row_may_override_it() {
    use tempo::plan::Problem;
    use tempo::spec::BetweenSamples;
    let exp = Experiment::parse(Path::new("good.toml"), GOOD).unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert!(
        problem
            .rows
            .iter()
            .all(|r| r.between_samples == BetweenSamples::Avoid)
    );
    let text = GOOD.replacen(
        "input_step = [1.5]",
        "input_step = [1.5]\nbetween_samples = \"ignore\"",
        1,
    );
    let exp = Experiment::parse(Path::new("good.toml"), &text).unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert_eq!(problem.rows[0].between_samples, BetweenSamples::Ignore);
}

#[test]
fn certificate_settings_out_of_range_are_refused_with_the_key() {
    let sampled = |setting: &str| {
        format!(
            "[method]\nkind = \"sampled\"\n[sampling]\nsamples = 5\nseed = 1\n{setting}\n[[rows]]"
        )
    };
    for (setting, key) in [
        ("pac_confidence = 1.0", "sampling.pac_confidence"),
        ("pac_confidence = 0.0", "sampling.pac_confidence"),
        ("pac_target = 0.0", "sampling.pac_target"),
        ("pac_target = 1.5", "sampling.pac_target"),
    ] {
        let message = error_for("[[rows]]", &sampled(setting));
        assert_names(&message, &[key, "(0, 1)"]);
    }
    let message = error_for("[[rows]]", &sampled("pac_samples = -3"));
    assert_names(&message, &["pac_samples"]);
}
