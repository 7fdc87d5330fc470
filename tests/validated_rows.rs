//! `[integration] method = "validated"` in experiment files: what it refuses, before any
//! work and naming the key, and what a validated row reports.

mod common;

use std::path::Path;
use tempo::plan::{Experiment, validate};

/// The drift case: z moves by 1e-21 per second, so from z = 0 (X's top face) a trajectory
/// ends 1e-22 outside X after 0.1 s. Rounded to nearest, the top cells' end boxes end at
/// exactly 0.0 and their pairs count as available.
const DRIFT: &str = r#"
title = "drift"
[system]
kind = "ode"
states = ["z", "y"]
inputs = ["u"]
f = ["1e-21", "-y + u"]
[state]
lower = [-3.0, -1.0]
upper = [0.0, 1.0]
cell_size = [0.25, 0.25]
[input]
lower = [-0.5]
upper = [0.5]
[integration]
max_substep = 0.05
method = "validated"
[spec]
between_samples = "ignore"
initial = { lower = [-2.9, 0.1], upper = [-2.9, 0.1] }
targets = [{ lower = [-3.0, -0.5], upper = [0.0, 0.5] }]
[cost]
kind = "time"
[simulation]
runs = 20
stress_runs = 20
[audit]
escape_pairs = 2000
escape_samples = 20
[[rows]]
timesteps = [0.1, 0.2]
input_step = [0.5]
"#;

fn refused(from: &str, to: &str) -> String {
    let m = common::edited_refusal(DRIFT, "drift.toml", from, to);
    assert!(m.contains("experiments/drift.toml"), "no file in: {m}");
    m
}

#[test]
fn a_validated_file_is_accepted() {
    let exp = Experiment::parse(Path::new("drift.toml"), DRIFT).unwrap();
    validate(&exp, false, false).unwrap();
}

#[test]
fn a_local_or_given_scope_is_refused() {
    let m = refused(
        "input_step = [0.5]\n",
        "input_step = [0.5]\ngrowth_bound = \"local\"\n",
    );
    common::assert_says(&m, &["rows[0].growth_bound", "local", "enclosure"]);
}

#[test]
fn a_disturbance_is_accepted() {
    let text = DRIFT.replace(
        "f = [\"1e-21\", \"-y + u\"]\n",
        "f = [\"1e-21\", \"-y + u\"]\ndisturbance = [0.0, 0.01]\n",
    );
    let exp = Experiment::parse(Path::new("drift.toml"), &text).unwrap();
    validate(&exp, false, false).unwrap();
}

#[test]
fn a_function_without_a_series_is_refused_by_name() {
    let m = refused("\"-y + u\"", "\"-y + sinc(u)\"");
    common::assert_says(&m, &["system.f", "sinc(u)", "sin(z) / z"]);
}

#[test]
fn a_sampled_row_cannot_ask_for_it() {
    let text = DRIFT
        .replace(
            "input_step = [0.5]\n",
            "input_step = [0.5]\nmethod = \"sampled\"\nintegration = { method = \"validated\" }\n",
        )
        .replace("[cost]", "[sampling]\nsamples = 10\nseed = 1\n[cost]");
    let m = common::refusal("drift.toml", &text);
    common::assert_says(&m, &["rows[0].integration.method", "sampled"]);
}

#[test]
fn the_drift_case_has_no_escape_validated_and_escapes_under_rk4() {
    let dir = common::scratch("validated-drift");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let rows_of = |text: &str, name: &str| {
        let rows = common::run_rows(&dir, name, text);
        let field = |k: &str| rows.field(0, k);
        (
            field("integration"),
            field("unproved_pairs"),
            field("escaping_pairs").parse::<u64>().unwrap(),
            field("growth_bound"),
        )
    };
    let (integration, unproved, escaping, scope) = rows_of(DRIFT, "drift");
    assert_eq!(integration, "validated");
    assert_eq!(unproved, "0");
    assert_eq!(scope, "enclosure");
    assert_eq!(escaping, 0, "a validated successor missed a trajectory");
    // The same file under RK4: the top cells' pairs are available, and their trajectories
    // leave X.
    let rk4 = DRIFT.replace("method = \"validated\"", "method = \"rk4\"");
    let (integration, unproved, escaping, _) = rows_of(&rk4, "drift_rk4");
    assert_eq!(integration, "rk4");
    assert_eq!(unproved, "");
    assert!(
        escaping > 0,
        "RK4 rounding was expected to let pairs escape"
    );
}

/// The drift file under `avoid` with a wall across the middle: the validated row encloses
/// the tube, and its audit finds no sample that escapes its successors or meets the wall
/// before its timestep; the wall removes pairs the `ignore` row keeps.
#[test]
fn a_validated_row_under_avoid_has_no_unsafe_sample() {
    let dir = common::scratch("validated-avoid");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let walled = DRIFT
        .replace("between_samples = \"ignore\"\n", "")
        .replace(
            "targets = [",
            "obstacles = [{ lower = [-2.0, 0.6], upper = [-1.0, 0.65] }]\ntargets = [",
        )
        .replace(
            "input_step = [0.5]\n",
            "input_step = [0.5]\n\n[[rows]]\ntimesteps = [0.1, 0.2]\ninput_step = [0.5]\nlabel = \"ignore\"\nbetween_samples = \"ignore\"\n",
        );
    let rows = common::run_rows(&dir, "walled", &walled);
    let field = |r: usize, k: &str| rows.field(r, k);
    for r in 0..2 {
        assert_eq!(field(r, "integration"), "validated");
        assert_eq!(field(r, "unproved_pairs"), "0");
        assert_eq!(field(r, "escaping_pairs"), "0", "row {r}");
    }
    assert_eq!(field(0, "between_samples"), "avoid");
    assert_eq!(field(0, "escape_unsafe_samples"), "0");
    let transitions = |r: usize| field(r, "transitions").parse::<u64>().unwrap();
    assert!(
        transitions(0) < transitions(1),
        "{} under avoid, {} under ignore",
        transitions(0),
        transitions(1)
    );
}

/// `tempo check`'s estimate of a validated build is per class of cells: the pendulum, whose
/// every cell is a class, costs hundreds of times its RK4 build, the vehicle, whose
/// classes are 2,601 cells along x and y, a few times (measured: 400x and 7x).
#[test]
fn the_validated_estimate_is_per_class_of_cells() {
    use tempo::plan::Override;
    use tempo::plan::estimate::estimate_seconds;
    fn ratio<const N: usize, const M: usize>(file: &str) -> f64 {
        let build = |method: &str| {
            let set = [Override::parse(&format!("integration.method=\"{method}\"")).unwrap()];
            let exp = Experiment::load_with(Path::new(file), &set).unwrap();
            let system: tempo::system::Ode<N, M> =
                tempo::plan::ode_system(&exp.config.system).unwrap();
            let problem = tempo::plan::Problem::<N, M>::new(&exp, false).unwrap();
            let row = problem
                .rows
                .iter()
                .find(|r| r.between_samples == tempo::spec::BetweenSamples::Ignore)
                .unwrap();
            estimate_seconds(&system, row, &problem.simulation, &exp.config.audit).build
        };
        build("validated") / build("rk4")
    }
    let pendulum = ratio::<2, 1>("experiments/pendulum.toml");
    let vehicle = ratio::<3, 2>("experiments/bench_vehicle.toml");
    assert!(
        pendulum > 50.0,
        "pendulum: validated {pendulum:.1}x its RK4 estimate"
    );
    assert!(
        vehicle > 2.0 && vehicle < 20.0,
        "vehicle: validated {vehicle:.1}x its RK4 estimate"
    );
}

/// `tempo check` warns when a validated row loses target cells to rounding: on y in
/// [-0.1, 10.1] with 51 cells the edge meant to be 0.3 is 0.29999999999999993, so the cell
/// above it sticks out of a target whose face is 0.3: of the 12 x 2 cells in [0.3, 0.7] the
/// validated row keeps the upper 12. An RK4 row, which allows the grid's edge tolerance,
/// gets no such warning.
#[test]
fn tempo_check_warns_of_target_cells_lost_to_rounding() {
    let dir = common::scratch("validated-edges");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let edges = DRIFT
        .replace("lower = [-3.0, -1.0]", "lower = [-3.0, -0.1]")
        .replace("upper = [0.0, 1.0]", "upper = [0.0, 10.1]")
        .replace("cell_size = [0.25, 0.25]", "cell_size = [0.25, 0.2]")
        .replace(
            "targets = [{ lower = [-3.0, -0.5], upper = [0.0, 0.5] }]",
            "targets = [{ lower = [-3.0, 0.3], upper = [0.0, 0.8] }]",
        );
    let check = |text: &str, name: &str| {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let (ok, stdout, stderr) = common::tempo(&["check", file.to_str().unwrap()]);
        assert!(ok, "{stderr}");
        format!("{stdout}{stderr}")
    };
    let validated = check(&edges, "edges");
    assert!(
        validated.contains("holds 12 cells in this validated row, 24 in an RK4 one"),
        "{validated}"
    );
    let rk4 = check(
        &edges.replace("method = \"validated\"", "method = \"rk4\""),
        "edges_rk4",
    );
    assert!(!rk4.contains("in this validated row"), "{rk4}");
}
