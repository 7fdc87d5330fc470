//! Sweeps expand to the product of their axes, `--set` overrides pass the checks the file's
//! own values pass, and `--resume` after an override reruns the rows it changed, only those.

mod common;
use common::{TIMINGS, scratch, split_csv};
use std::path::{Path, PathBuf};
use tempo::plan::Problem;
use tempo::plan::{Experiment, Override, validate};
use tempo::run::{RunOptions, run_experiment};

const BASE: &str = r#"
title = "test"
[system]
kind = "ode"
states = ["theta", "omega"]
inputs = ["u"]
parameters = { g = 9.81, l = 1.0 }
f = ["omega", "-(g / l) * sin(theta) + u"]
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
between_samples = "ignore"
initial = { lower = [-0.1, -0.5], upper = [0.1, 0.5] }
targets = [{ lower = [2.8, -1.0], upper = [3.4, 1.0] }]
[cost]
kind = "effort"
epsilon = 1e-9
"#;

fn file() -> &'static Path {
    Path::new("experiments/sweep.toml")
}

fn parse(rows: &str) -> Result<Experiment, String> {
    let exp = Experiment::parse(file(), &format!("{BASE}{rows}")).map_err(|e| e.to_string())?;
    validate(&exp, false, false).map_err(|e| e.to_string())?;
    Ok(exp)
}

fn labels(exp: &Experiment) -> Vec<String> {
    (0..exp.config.rows.len())
        .map(|i| exp.row_label(i))
        .collect()
}

#[test]
fn a_sweep_expands_to_the_product_first_axis_outermost_in_place() {
    let exp = parse(
        r#"
[[rows]]
label = "first"
timesteps = [0.1]
input_step = [6.0]

[[rows]]
label = "tau {tau}, step {step}"
input_count = [3]
sweep = [
  { key = "timesteps", name = "tau", values = [[0.1], [0.2], [0.1, 0.2]], labels = ["0.1", "0.2", "both"] },
  { key = "integration.max_substep", name = "step", values = [0.01, 0.02] },
]

[[rows]]
label = "last"
timesteps = [0.2]
input_step = [6.0]
"#,
    )
    .unwrap();
    assert_eq!(
        labels(&exp),
        [
            "first",
            "tau 0.1, step 0.01",
            "tau 0.1, step 0.02",
            "tau 0.2, step 0.01",
            "tau 0.2, step 0.02",
            "tau both, step 0.01",
            "tau both, step 0.02",
            "last",
        ]
    );
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    let plan = &problem.rows[5];
    assert_eq!(plan.timesteps, [0.1, 0.2]);
    assert_eq!(plan.max_substep, 0.01);
    assert_eq!(
        plan.setting,
        [
            ("tau".to_string(), "both".to_string()),
            ("step".to_string(), "0.01".to_string())
        ]
    );
    // Rows of a sweep form one group unless the file names one: their label.
    assert_eq!(plan.group, "tau both, step 0.01");
    assert!(problem.rows[0].setting.is_empty());
    assert_eq!(problem.rows[7].max_substep, 0.01);
}

#[test]
fn a_sweep_without_a_label_names_its_rows_by_timesteps_and_axis_values() {
    let exp = parse(
        r#"
[[rows]]
timesteps = [0.1]
group = "g"
sweep = [
  { key = "inputs", values = [[[-6.0, 6.0]], [[-3.0, 0.0, 3.0]]] },
  { key = "state.cell_size", name = "cells", values = [[0.2, 0.2], [0.4, 0.4]] },
]
"#,
    )
    .unwrap();
    assert_eq!(
        labels(&exp),
        [
            "0.1, inputs = [[-6, 6]], cells = [0.2, 0.2]",
            "0.1, inputs = [[-6, 6]], cells = [0.4, 0.4]",
            "0.1, inputs = [[-3, 0, 3]], cells = [0.2, 0.2]",
            "0.1, inputs = [[-3, 0, 3]], cells = [0.4, 0.4]",
        ]
    );
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert!(problem.rows.iter().all(|r| r.group == "g"));
    assert_eq!(problem.rows[1].cell_size, [0.4, 0.4]);
    assert_eq!(problem.rows[1].grid().num_cells(), 24 * 50);
    assert_eq!(problem.rows[2].input_values, [vec![-3.0, 0.0, 3.0]]);
    assert_eq!(problem.rows[0].actions().len(), 2);
}

#[test]
fn an_axis_without_key_sets_a_table_of_row_keys() {
    let exp = parse(
        r#"
[[rows]]
label = "{box}"
timesteps = [0.1]
input_step = [6.0]
sweep = [
  { name = "box", labels = ["wide", "narrow"], values = [
      { "state.lower" = [-3.2, -10.0], "state.upper" = [6.3, 10.0] },
      { "state.lower" = [-3.2, -8.0], "state.upper" = [6.3, 8.0] },
  ] },
]
"#,
    )
    .unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert_eq!(problem.rows[0].domain.lower, [-3.2, -10.0]);
    assert_eq!(problem.rows[1].domain.lower, [-3.2, -8.0]);
    assert_eq!(problem.rows[1].domain.upper, [6.3, 8.0]);
    // The specification is lifted to the row's own box (here every dimension is given).
    assert_eq!(problem.rows[1].spec.initial.lower, [-0.1, -0.5]);
}

#[test]
fn explicit_input_lists_give_the_same_actions_as_the_step_grid() {
    let exp = parse(
        r#"
[[rows]]
label = "step"
timesteps = [0.1]
input_step = [1.5]

[[rows]]
label = "list"
timesteps = [0.1]
inputs = [[-6.0, -4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5, 6.0]]
"#,
    )
    .unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert_eq!(problem.rows[0].actions(), problem.rows[1].actions());
    for (bad, word) in [
        ("inputs = [[-6.0, 7.0]]", "not in the input interval"),
        ("inputs = [[1.0, 1.0]]", "listed twice"),
        ("inputs = [[]]", "empty"),
        ("inputs = [[1.0], [2.0]]", "expected 1 lists"),
        ("inputs = [[1.0]]\ninput_step = [1.5]", "exactly one of"),
    ] {
        let m = parse(&format!("[[rows]]\ntimesteps = [0.1]\n{bad}\n")).unwrap_err();
        assert!(
            m.contains("rows[0].inputs") && m.contains(word),
            "{bad}: {m}"
        );
    }
}

#[test]
fn bad_sweeps_are_refused_naming_the_file_the_axis_and_the_value() {
    let cases = [
        // A key the row sets itself.
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "input_step", values = [[1.5], [3.0]] }]"#,
            vec!["rows[0].sweep[0]", "sets `input_step` itself"],
        ),
        // Two axes setting one value.
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "state.cell_size", values = [[0.2, 0.2]] }, { key = "state", name = "s", values = [{ cell_size = [0.4, 0.4] }] }]"#,
            vec!["rows[0].sweep[1]", "also sets `state.cell_size`"],
        ),
        // An unknown key.
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "sample", values = [1, 2] }]"#,
            vec!["rows[0].sweep[0]", "`sample` = 1", "unknown field"],
        ),
        // A wrong type, at the second value.
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01, "fine"] }]"#,
            vec!["rows[0].sweep[0]", "`max_substep` = fine", "invalid type"],
        ),
        // A value that fails a check: named by the expanded row.
        (
            r#"label = "h {max_substep}"
timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01, -0.02] }]"#,
            vec!["rows[0] (h -0.02).max_substep", "must be positive"],
        ),
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01, 0.01] }]"#,
            vec!["listed twice"],
        ),
        (
            r#"label = "N {n}"
timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01] }]"#,
            vec!["rows[0].label", "`{n}` is not an axis"],
        ),
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "label", values = ["a", "b"] }]"#,
            vec!["cannot be swept"],
        ),
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = []"#,
            vec!["at least one axis"],
        ),
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01], label = "x" }]"#,
            vec!["rows[0].sweep[0]", "unknown field `label`"],
        ),
        (
            r#"timesteps = [0.1]
input_step = [6.0]
sweep = [{ key = "max_substep", values = [0.01, 0.02], labels = ["a"] }]"#,
            vec!["1 labels for 2 values"],
        ),
    ];
    for (row, words) in cases {
        let m = parse(&format!("[[rows]]\n{row}\n")).unwrap_err();
        assert!(m.contains("experiments/sweep.toml"), "no file in: {m}");
        for w in &words {
            assert!(m.contains(w), "`{w}` missing from: {m}");
        }
    }
}

#[test]
fn two_rows_with_one_label_are_refused() {
    let m = parse(
        r#"
[[rows]]
label = "a"
timesteps = [0.1]
input_step = [6.0]
[[rows]]
label = "a"
timesteps = [0.2]
input_step = [6.0]
"#,
    )
    .unwrap_err();
    assert!(
        m.contains("rows[1].label") && m.contains("also the label of row 1"),
        "{m}"
    );
}

const ROWS: &str = r#"
[[rows]]
label = "one"
timesteps = [0.1, 0.2]
input_step = [1.5]

[[rows]]
label = "two"
timesteps = [0.2]
input_step = [3.0]
"#;

/// The error for the experiment with `overrides`, or for the file edited to say the same.
fn error_with(overrides: &[&str]) -> String {
    let overrides: Vec<Override> = overrides
        .iter()
        .map(|o| Override::parse(o).unwrap())
        .collect();
    match Experiment::parse_with(file(), &format!("{BASE}{ROWS}"), &overrides) {
        Err(e) => e.to_string(),
        Ok(exp) => validate(&exp, false, false).unwrap_err().to_string(),
    }
}

fn error_edited(from: &str, to: &str) -> String {
    let text = format!("{BASE}{ROWS}");
    assert!(text.contains(from), "{from}");
    match Experiment::parse(file(), &text.replacen(from, to, 1)) {
        Err(e) => e.to_string(),
        Ok(exp) => validate(&exp, false, false).unwrap_err().to_string(),
    }
}

#[test]
fn an_override_gives_the_error_the_file_would_naming_the_key() {
    let same = [
        // An unknown key.
        (
            vec!["integration.max_substeps=0.1"],
            (
                "max_substep = 0.01",
                "max_substep = 0.01\nmax_substeps = 0.1",
            ),
            "max_substeps",
        ),
        // A wrong type.
        (
            vec!["state.cell_size=\"fine\""],
            ("cell_size = [0.2, 0.2]", "cell_size = \"fine\""),
            "state.cell_size",
        ),
        // A value that fails a check.
        (
            vec!["state.cell_size=[0.0, 0.2]"],
            ("cell_size = [0.2, 0.2]", "cell_size = [0.0, 0.2]"),
            "state.cell_size[0]",
        ),
        (
            vec!["rows[1].max_substep=-1"],
            (
                "timesteps = [0.2]\n",
                "timesteps = [0.2]\nmax_substep = -1\n",
            ),
            "rows[1].max_substep",
        ),
        (
            vec!["spec.between_samples=sometimes"],
            (
                "between_samples = \"ignore\"",
                "between_samples = \"sometimes\"",
            ),
            "spec.between_samples",
        ),
    ];
    for (set, (from, to), key) in same {
        let with = error_with(&set);
        assert_eq!(with, error_edited(from, to), "{set:?}");
        assert!(
            with.contains(key) && with.contains("experiments/sweep.toml"),
            "{with}"
        );
    }
    let m = error_with(&["rows[5].samples=1"]);
    assert!(
        m.contains("--set rows[5].samples") && m.contains("has 2 entries"),
        "{m}"
    );
    let m = error_with(&["state.cell_size.x=1"]);
    assert!(
        m.contains("--set state.cell_size.x") && m.contains("not a table"),
        "{m}"
    );
    assert!(
        Override::parse("state.cell_size")
            .unwrap_err()
            .contains("KEY=VALUE")
    );
    assert!(
        Override::parse("a=[1,")
            .unwrap_err()
            .contains("not a TOML value")
    );
    assert_eq!(
        Override::parse("spec.between_samples=avoid").unwrap().value,
        toml::Value::String("avoid".into())
    );
}

#[test]
fn an_override_changes_the_setting_it_names_and_is_recorded() {
    let overrides = [
        Override::parse("state.cell_size=[0.4, 0.4]").unwrap(),
        Override::parse("rows[1].max_substep=0.005").unwrap(),
    ];
    let exp = Experiment::parse_with(file(), &format!("{BASE}{ROWS}"), &overrides).unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    assert_eq!(problem.rows[0].cell_size, [0.4, 0.4]);
    assert_eq!(problem.rows[0].max_substep, 0.01);
    assert_eq!(problem.rows[1].max_substep, 0.005);
    assert_eq!(
        exp.overrides,
        ["state.cell_size=[0.4, 0.4]", "rows[1].max_substep=0.005"]
    );
}

fn options(out: PathBuf, resume: bool) -> RunOptions {
    RunOptions {
        quick: false,
        out_dir: out,
        show_progress: false,
        rows: None,
        resume,
        shard: None,
        share_builds: true,
        controller_format: Default::default(),
    }
}

#[test]
fn resume_after_an_override_reruns_the_rows_it_changed_and_only_those() {
    let dir = scratch("resume");
    let text = format!(
        "{}{ROWS}[simulation]\nruns = 20\nstress_runs = 20\n[audit]\nescape_pairs = 50\n",
        BASE.replace("cell_size = [0.2, 0.2]", "cell_size = [0.4, 0.4]")
    );
    let first = Experiment::parse(file(), &text).unwrap();
    let before = run_experiment(&first, &options(dir.clone(), false))
        .unwrap()
        .rows;
    let set = [Override::parse("rows[1].max_substep=0.005").unwrap()];
    let changed = Experiment::parse_with(file(), &text, &set).unwrap();
    let after = run_experiment(&changed, &options(dir.clone(), true))
        .unwrap()
        .rows;
    // The untouched row is read back (its measured times are the first run's, to the
    // bit); the overridden one is computed anew with the new substep.
    assert_eq!(after[0].build_s, before[0].build_s);
    assert_eq!(after[0].synth_s, before[0].synth_s);
    assert_eq!(after[0].max_substep, 0.01);
    assert_ne!(after[1].build_s, before[1].build_s);
    assert_eq!(after[1].max_substep, 0.005);
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep/run.json")).unwrap())
            .unwrap();
    assert_eq!(run["overrides"][0], "rows[1].max_substep=0.005");
    // A file-level override changes every row.
    let set = [Override::parse("simulation.seed=7").unwrap()];
    let all = Experiment::parse_with(file(), &text, &set).unwrap();
    let again = run_experiment(&all, &options(dir, true)).unwrap().rows;
    assert_ne!(again[0].build_s, after[0].build_s);
    assert_ne!(again[1].build_s, after[1].build_s);
}

#[test]
fn the_sample_sweep_written_as_a_sweep_gives_the_rows_written_out() {
    let dir = scratch("sample-sweep");
    let run = |text: &str, out: &str| {
        // Both read as experiments/sample_sweep.toml: same name, same results folder name.
        let exp = Experiment::parse(Path::new("experiments/sample_sweep.toml"), text).unwrap();
        let mut o = options(dir.join(out), false);
        o.quick = true;
        run_experiment(&exp, &o).unwrap();
        std::fs::read_to_string(dir.join(out).join("sample_sweep/rows.csv")).unwrap()
    };
    let written = run(
        &std::fs::read_to_string("tests/data/sample_sweep_written_out.toml").unwrap(),
        "written",
    );
    let swept = run(
        &std::fs::read_to_string("experiments/sample_sweep.toml").unwrap(),
        "swept",
    );
    let table = |csv: &str| -> Vec<Vec<String>> { csv.lines().map(split_csv).collect() };
    let (written, swept) = (table(&written), table(&swept));
    assert_eq!(written.len(), 20, "19 rows and the header");
    assert_eq!(written[0], swept[0], "same columns");
    let header = &written[0];
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let setting = column("setting");
    for (a, b) in written.iter().zip(&swept).skip(1) {
        for (k, name) in header.iter().enumerate() {
            if TIMINGS.contains(&name.as_str()) || k == setting {
                continue;
            }
            assert_eq!(a[k], b[k], "row {}, column {name}", a[column("row")]);
        }
        // Only the sweep's rows say which setting of the sweep they are.
        assert_eq!(a[setting], "");
    }
    assert_eq!(swept[1][setting], "samples = 1; seed = 1");
    assert_eq!(swept[16][setting], "samples = 200; seed = 2");
    assert_eq!(swept[17][setting], "samples = 500");
    assert_eq!(swept[19][setting], "samples = 2000");
}
