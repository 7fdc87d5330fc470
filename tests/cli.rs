//! The command line as a new user meets it: each error said once, negative numbers reaching
//! tempo's own checks, and `tempo check` listing the rows `run` runs.

mod common;

use common::{cli_error, split_csv, tempo};
use std::path::Path;
use tempo::plan::Experiment;
use tempo::plan::estimate::row_summaries;

#[test]
fn a_repeated_clause_is_seen() {
    let line = "error: tune_pendulum: the timestep search failed: a budget of 0 actions leaves \
                no input for a single timestep: a budget of 0 actions leaves no input for a \
                single timestep";
    assert_eq!(common::repeated_clauses(line).len(), 1);
    assert!(common::repeated_clauses("error: a.toml: key `x`: must be positive").is_empty());
}

#[test]
fn a_search_that_cannot_run_says_why_once() {
    let out = common::scratch("cli-tune");
    let out = out.display().to_string();
    let tune = |extra: &[&str]| {
        let mut args = vec![
            "tune",
            "experiments/pendulum.toml",
            "--row",
            "0.1",
            "--out",
            &out,
        ];
        args.extend(extra);
        cli_error(&args)
    };
    let budget = tune(&["--budget", "0", "--candidates", "0.1"]);
    assert_eq!(
        budget
            .matches("a budget of 0 actions leaves no input")
            .count(),
        1,
        "{budget}"
    );
    let nan = tune(&["--budget", "45", "--candidates=0.1,nan"]);
    assert_eq!(
        nan.matches("is not positive and finite").count(),
        1,
        "{nan}"
    );
    // A leading minus is a value, not a flag: tempo's own check speaks.
    let negative = tune(&["--budget", "45", "--candidates", "-0.1,0.2"]);
    assert!(
        negative.contains("candidate timestep -0.1 is not positive and finite"),
        "{negative}"
    );
    let budget = tune(&["--budget", "-3", "--candidates", "0.1"]);
    assert!(
        budget.contains("-3") && !budget.contains("unexpected argument"),
        "{budget}"
    );
}

#[test]
fn negative_numbers_reach_the_checks_of_every_numeric_flag() {
    let substep = cli_error(&[
        "simulate",
        "--controller",
        "results/pendulum/controllers/row06.json",
        "--from",
        "0,0",
        "--substep",
        "-0.5",
    ]);
    assert!(substep.contains("--substep must be positive"), "{substep}");
    let threads = cli_error(&["run", "experiments/pendulum.toml", "--threads", "-1"]);
    assert!(!threads.contains("unexpected argument"), "{threads}");
    let rows = cli_error(&["run", "experiments/pendulum.toml", "--rows", "-1"]);
    assert!(!rows.contains("unexpected argument"), "{rows}");
    let shards = cli_error(&["check", "experiments/pendulum.toml", "--shards", "-2"]);
    assert!(!shards.contains("unexpected argument"), "{shards}");
}

#[test]
fn a_file_that_does_not_load_is_named_once() {
    let missing = cli_error(&["check", "experiments/no_such_file.toml"]);
    assert!(
        missing.contains("experiments/no_such_file.toml"),
        "{missing}"
    );
    let set = cli_error(&[
        "check",
        "experiments/pendulum.toml",
        "--set",
        "state.cell_size=[0.1]",
    ]);
    assert!(set.contains("state.cell_size"), "{set}");
}

/// The labels `tempo check` prints for one experiment, in its order: the second column of
/// each row line of the experiment's table.
fn checked_labels(stdout: &str, name: &str, rows: usize) -> Vec<String> {
    let start = stdout
        .lines()
        .position(|l| l.starts_with(&format!("{name}: ")))
        .unwrap_or_else(|| panic!("no table for {name} in:\n{stdout}"));
    // Header and rule, then one line per row.
    stdout
        .lines()
        .skip(start + 3)
        .take(rows)
        .map(|l| l.to_string())
        .collect()
}

#[test]
fn check_lists_the_rows_that_run_ran_in_the_same_order() {
    let files = tempo::plan::experiment_files(Path::new("experiments")).unwrap();
    let mut compared = 0;
    for file in &files {
        let exp = Experiment::load(file).unwrap();
        let file_text = file.display().to_string();
        let (ok, stdout, stderr) = tempo(&["check", &file_text]);
        assert!(ok, "{file_text}: {stderr}");
        let rows = row_summaries(&exp, false).unwrap();
        let lines = checked_labels(&stdout, &exp.name, rows.len());
        for (i, (line, row)) in lines.iter().zip(&rows).enumerate() {
            assert!(
                line.starts_with(&format!("{:>3}  {}  ", i + 1, row.label)),
                "{file_text}, row {}: `{line}`",
                i + 1
            );
        }
        assert_eq!(
            stdout.contains("+ the tuned row"),
            exp.config.tune.is_some(),
            "{file_text}"
        );
        // The committed results are what a full `run` of the file ran: the same labels in
        // the same order, the search's tuned row last.
        let csv = Path::new("results").join(&exp.name).join("rows.csv");
        let Ok(text) = std::fs::read_to_string(&csv) else {
            continue;
        };
        let mut lines = text.lines();
        let header = split_csv(lines.next().unwrap());
        let label = header.iter().position(|h| h == "row").unwrap();
        let mut ran: Vec<String> = lines.map(|l| split_csv(l)[label].clone()).collect();
        if exp.config.tune.is_some() {
            let tuned = ran.pop().unwrap();
            assert!(tuned.starts_with("tuned: "), "{}: {tuned}", csv.display());
        }
        let listed: Vec<String> = rows.iter().map(|r| r.label.clone()).collect();
        assert_eq!(listed, ran, "{}", file.display());
        compared += 1;
    }
    assert!(
        compared >= 14,
        "compared {compared} experiments with their results"
    );
}

#[test]
fn check_runs_nothing_and_a_bad_setting_gets_runs_message() {
    let out = common::scratch("cli-check");
    let out_text = out.display().to_string();
    let (ok, _, stderr) = tempo(&["check", "experiments/pendulum.toml", "--quick"]);
    assert!(ok, "{stderr}");
    assert!(!out.join("pendulum").exists());
    let bad = ["--set", "rows[0].timesteps=[-0.1]"];
    let check = cli_error(&["check", "experiments/pendulum.toml", bad[0], bad[1]]);
    let run = cli_error(&[
        "run",
        "experiments/pendulum.toml",
        bad[0],
        bad[1],
        "--out",
        &out_text,
    ]);
    assert_eq!(check, run);
    assert!(check.contains("rows[0].timesteps[0]"), "{check}");
}

/// `tempo system` on a state box as wide as a float allows: it reports, it does not panic
/// (its sampled Jacobian check used to, drawing from a range whose width overflows).
#[test]
fn tempo_system_on_a_state_box_wider_than_a_float_does_not_panic() {
    let dir = common::scratch("huge-box");
    let file = dir.join("huge.toml");
    std::fs::write(
        &file,
        r#"
title = "a huge box"
[system]
kind = "ode"
states = ["x"]
inputs = ["u"]
f = ["-x + u"]
[state]
lower = [-1e308]
upper = [1e308]
cell_size = [1e307]
[input]
lower = [-1.0]
upper = [1.0]
[integration]
max_substep = 0.01
[spec]
initial = { lower = [0.0], upper = [0.0] }
targets = [{ lower = [1.0], upper = [2e306] }]
[cost]
kind = "time"
[[rows]]
timesteps = [0.1]
input_step = [0.5]
"#,
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["system", file.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
}
