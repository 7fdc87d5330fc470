//! The pipeline from an experiment file to `rows.csv`, through the library and the CLI, and
//! its independence of the number of threads.

mod common;
use common::{scratch, split_csv};
use std::path::PathBuf;
use std::process::Command;
use tempo::abstraction::{AbstractionBuilder, ActionSet, GrowthBound, InputSpacing};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::output::rows::CSV_COLUMNS;
use tempo::plan::Experiment;
use tempo::run::{RunOptions, run_experiment};
use tempo::spec::{AbstractSpec, ReachAvoid};
use tempo::synthesis::{SynthesisOptions, check_bellman, worst_case_value};

const SMALL: &str = r#"
title = "small pendulum"
[system]
kind = "ode"
states = ["theta", "omega"]
inputs = ["u"]
parameters = { g = 9.81, l = 1.0 }
f = ["omega", "-(g / l) * sin(theta) + u"]
[state]
lower = [-3.141592653589793, -10.0]
upper = [6.283185307179586, 10.0]
cell_size = [0.2, 0.2]
[input]
lower = [-6.0]
upper = [6.0]
[integration]
max_substep = 0.02
[spec]
between_samples = "ignore"
initial = { lower = [-0.08726646259971647, -0.5], upper = [0.08726646259971647, 0.5] }
targets = [{ lower = [2.8361600344907854, -1.0], upper = [3.447025272688801, 1.0] }]
[cost]
kind = "effort"
epsilon = 1e-9
[[rows]]
timesteps = [0.2]
input_step = [0.6]
paper = "infeasible"
[[rows]]
label = "two, with a comma"
timesteps = [0.1, 0.2]
input_step = [1.5]
paper = 12.5
"#;

/// A run of every row into `out`, without progress bars.
fn run_options(out: PathBuf, rows: Option<Vec<usize>>, resume: bool) -> RunOptions {
    RunOptions {
        quick: false,
        out_dir: out,
        show_progress: false,
        rows,
        resume,
        shard: None,
        share_builds: true,
        controller_format: Default::default(),
    }
}

#[test]
fn an_experiment_writes_one_csv_line_per_row_with_the_documented_columns() {
    let dir = scratch("library");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let exp = Experiment::load(&file).unwrap();
    let options = run_options(dir.join("results"), None, false);
    let rows = run_experiment(&exp, &options).unwrap().rows;
    assert_eq!(rows.len(), 2);
    let csv = std::fs::read_to_string(dir.join("results/small/rows.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    let header = split_csv(lines[0]);
    for required in [
        "experiment",
        "row",
        "method",
        "timesteps",
        "inputs",
        "actions",
        "cells",
        "transitions",
        "self_loop_pairs",
        "build_s",
        "synth_s",
        "guarantee",
        "paper",
    ] {
        assert!(
            header.iter().any(|h| h == required),
            "missing column {required}"
        );
    }
    assert_eq!(header.len(), CSV_COLUMNS.len());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let second = split_csv(lines[2]);
    assert_eq!(
        second.len(),
        header.len(),
        "the quoted label stays one field"
    );
    assert_eq!(second[col("row")], "two, with a comma");
    assert_eq!(second[col("method")], "growth_bound");
    assert_eq!(second[col("timesteps")], "0.1;0.2");
    assert_eq!(second[col("inputs")], "9");
    assert_eq!(second[col("actions")], "18");
    assert_eq!(second[col("paper")], "12.5");
    for (line, row) in lines[1..].iter().zip(&rows) {
        let fields = split_csv(line);
        match row.guarantee {
            Some(g) => assert_eq!(fields[col("guarantee")].parse::<f64>().unwrap(), g),
            None => assert_eq!(fields[col("guarantee")], ""),
        }
        assert_eq!(
            fields[col("transitions")].parse::<u64>().unwrap(),
            row.stats.transitions
        );
    }
}

#[test]
fn the_cli_runs_a_file_and_refuses_a_bad_one() {
    let dir = scratch("cli");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("small pendulum") && stdout.contains("two, with a comma"));
    assert!(dir.join("out/small/rows.csv").exists());

    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        SMALL.replace("max_substep = 0.02", "max_substep = -0.02"),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["run", bad.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.toml") && stderr.contains("integration.max_substep"));
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn abstraction_and_controller_do_not_depend_on_the_thread_count() {
    let vehicle = common::vehicle();
    let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
    let grid = Grid::new(domain, [0.4, 0.4, 0.4]).unwrap();
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let actions = ActionSet::grid(
        &inputs,
        &[InputSpacing::Step(0.3), InputSpacing::Step(0.3)],
        vec![0.3, 0.7],
    )
    .unwrap();
    let spec = AbstractSpec::new(
        &grid,
        &ReachAvoid {
            initial: Hyperbox::new([0.5, 0.5, 0.0], [0.5, 0.5, 0.0]).unwrap(),
            targets: vec![Hyperbox::new([8.0, 8.0, -3.5], [9.5, 9.5, 3.5]).unwrap()],
            obstacles: vec![Hyperbox::new([4.0, 0.0, -3.5], [4.5, 7.0, 3.5]).unwrap()],
            safe: Vec::new(),
            conditions: Default::default(),
        },
    );
    let solve = |threads: usize| {
        common::with_threads(threads, || {
            let abs = GrowthBound::new(0.05)
                .build(&vehicle, &grid, &actions, &|_| {})
                .unwrap();
            let sol = worst_case_value(
                &abs,
                &spec,
                |_, a| actions.timestep(a),
                SynthesisOptions::default(),
            );
            (abs, sol)
        })
    };
    let (abs1, sol1) = solve(1);
    let (abs2, sol2) = solve(2);
    assert!(abs1 == abs2, "abstractions differ between 1 and 2 threads");
    assert_eq!(sol1, sol2);
    // The Bellman equation holds on a real abstraction too, not only on random graphs.
    let check = check_bellman(&abs1, &spec, |_, a| actions.timestep(a), &sol1);
    assert_eq!(check.max_residual, 0.0);
    assert_eq!(check.decrease_violations, 0);
    assert!(
        sol1.guarantee(&spec).is_some(),
        "the case must be feasible to mean something"
    );
}

#[test]
fn tables_and_provenance_are_written_beside_the_rows() {
    let dir = scratch("tables");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let exp = Experiment::load(&file).unwrap();
    let options = run_options(dir.join("results"), Some(vec![2]), false);
    let rows = run_experiment(&exp, &options).unwrap().rows;
    assert_eq!(rows.len(), 1, "--rows keeps only row 2");
    let out = dir.join("results/small");
    let md = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        md.contains("| two, with a comma | growth bound | 18 | 12.50 |"),
        "{md}"
    );
    let tex = std::fs::read_to_string(out.join("table.tex")).unwrap();
    assert!(tex.contains("\\toprule") && tex.contains("\\bottomrule") && tex.contains("12.50"));
    // rows.parquet holds the same rows, readable by polars.
    use polars_io::prelude::{ParquetReader, SerReader};
    let frame = ParquetReader::new(std::fs::File::open(out.join("rows.parquet")).unwrap())
        .finish()
        .unwrap();
    assert_eq!(frame.height(), 1);
    assert_eq!(frame.width(), CSV_COLUMNS.len());
    let transitions = frame.column("transitions").unwrap().i64().unwrap().get(0);
    assert_eq!(transitions, Some(rows[0].stats.transitions as i64));
    let label = frame
        .column("row")
        .unwrap()
        .str()
        .unwrap()
        .get(0)
        .map(str::to_string);
    assert_eq!(label.as_deref(), Some("two, with a comma"));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["rows_finished"], 1);
    assert_eq!(run["experiment_hash"], format!("{:016x}", exp.hash));
    assert!(run["machine"]["cpus"].as_u64().unwrap() >= 1);
}

#[test]
fn an_interrupted_run_keeps_every_finished_row() {
    let dir = scratch("interrupt");
    let file = dir.join("long.toml");
    // Eight rows of a few tenths of a second each.
    let mut text = SMALL.to_string();
    for k in 0..6 {
        text += &format!(
            "[[rows]]\nlabel = \"extra {k}\"\ntimesteps = [0.1, 0.3]\ninput_step = [0.5]\n"
        );
    }
    std::fs::write(&file, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let csv = dir.join("out/long/rows.csv");
    let started = std::time::Instant::now();
    while !csv.exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 2, "at least the first row survives");
    assert!(lines.len() < 10, "the run was interrupted before the end");
    let header = split_csv(lines[0]);
    for line in &lines[1..] {
        assert_eq!(
            split_csv(line).len(),
            header.len(),
            "a finished row is whole: {line}"
        );
    }
}

#[test]
fn resume_keeps_finished_rows_and_runs_the_rest_identically() {
    let dir = scratch("resume");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let exp = Experiment::load(&file).unwrap();
    let options = |out: &str, rows: Option<Vec<usize>>, resume: bool| {
        run_options(dir.join(out), rows, resume)
    };
    let fresh = run_experiment(&exp, &options("fresh", None, false))
        .unwrap()
        .rows;
    // A run that finished row 1 only, as if interrupted, then resumed.
    let first = run_experiment(&exp, &options("partial", Some(vec![1]), false))
        .unwrap()
        .rows;
    let resumed = run_experiment(&exp, &options("partial", None, true))
        .unwrap()
        .rows;
    assert_eq!(resumed.len(), 2);
    // Row 1 was reused, not recomputed: even its timings are the first run's.
    assert_eq!(resumed[0], first[0]);
    // Every figure but the timings matches a fresh run.
    for (a, b) in resumed.iter().zip(&fresh) {
        let strip = |r: &tempo::row_result::RowResult| {
            let mut r = r.clone();
            r.build_s = 0.0;
            r.synth_s = 0.0;
            r.sim_s = 0.0;
            r.check_s = 0.0;
            r
        };
        assert_eq!(strip(a), strip(b));
    }
    // A changed row is rerun: its fingerprint no longer matches.
    let edited = SMALL.replace("input_step = [0.6]", "input_step = [1.2]");
    std::fs::write(&file, edited).unwrap();
    let exp = Experiment::load(&file).unwrap();
    let rerun = run_experiment(&exp, &options("partial", None, true))
        .unwrap()
        .rows;
    assert_ne!(rerun[0].inputs, resumed[0].inputs);
    assert_eq!(rerun[1], resumed[1], "the unchanged row is kept");
    // A corrupt file is an error that names it, not a panic.
    std::fs::write(dir.join("partial/small/rows.jsonl"), "{not json\n").unwrap();
    let err = run_experiment(&exp, &options("partial", None, true)).unwrap_err();
    assert!(err.to_string().contains("rows.jsonl, line 1"), "{err}");
}

const SMALL_FIGURES: &str = r#"
[[figures]]
kind = "value_map"
row = "two, with a comma"
title = "value"
[[figures]]
kind = "timestep_usage"
row = "two, with a comma"
title = "usage"
[[figures]]
kind = "timestep_range"
title = "range"
[[figures]]
kind = "stutter"
title = "stutter"
"#;

#[test]
fn figures_are_drawn_once_the_rows_are_done_and_redrawn_byte_for_byte() {
    let dir = scratch("figures");
    let file = dir.join("small.toml");
    // A grid fine enough for the two-timestep row to have a controller from I.
    let small = SMALL
        .replace("cell_size = [0.2, 0.2]", "cell_size = [0.15, 0.15]")
        .replace("timesteps = [0.1, 0.2]", "timesteps = [0.15, 0.25]");
    std::fs::write(&file, format!("{small}{SMALL_FIGURES}")).unwrap();
    let exp = Experiment::load(&file).unwrap();
    let options = run_options(dir.join("results"), None, false);
    let output = run_experiment(&exp, &options).unwrap();
    assert!(
        output.rows[1].guarantee.is_some(),
        "the figures' row is feasible"
    );
    assert_eq!(output.figures.len(), 4);
    let out = dir.join("results/small");
    let mut drawn = Vec::new();
    for f in &output.figures {
        assert_eq!(f.skipped, None, "{}", f.file);
        let svg = std::fs::read_to_string(out.join(&f.file)).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("valid SVG");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        drawn.push(svg);
    }
    // The value map's arrows are the recorded run's steps.
    let run = &output.rows[1].mc.as_ref().unwrap();
    assert!(run.reached > 0);
    let arrows = drawn[0].matches("<polygon").count();
    assert!(arrows > 0, "the closed loop from I is drawn");
    // Figures come from files only: redrawing from rows.jsonl and the controller files
    // gives the same bytes.
    let again = tempo::output::redraw_figures(&exp, &options.out_dir, options.quick).unwrap();
    for (f, before) in again.figures.iter().zip(&drawn) {
        assert_eq!(&std::fs::read_to_string(out.join(&f.file)).unwrap(), before);
    }
    // A figure whose row has no controller is reported, and no stale file is left.
    std::fs::remove_dir_all(out.join("controllers")).unwrap();
    let again = tempo::output::redraw_figures(&exp, &options.out_dir, options.quick).unwrap();
    let skipped = again.figures[0].skipped.as_deref().unwrap();
    assert!(skipped.contains("no controller file"), "{skipped}");
    assert!(!out.join("value_map.svg").exists());
}
