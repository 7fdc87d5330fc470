//! Rows that differ only in what the specification says between samples share one build
//! pass: the pass gives the `ignore` and the `avoid` abstraction, each the same bit for bit
//! as its own build, and a run with shared passes writes what a row-by-row run writes in
//! every column but timings.

mod common;
use common::{TIMINGS, scratch, split_csv};
use std::path::{Path, PathBuf};
use tempo::abstraction::{Abstraction, ActionSet, BoundScope, GrowthBound, InputSpacing};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::plan::sharing::shared_builds;
use tempo::plan::{Experiment, Problem};
use tempo::run::{RunOptions, run_experiment};
use tempo::safe_set::SafeSet;
use tempo::system::ControlSystem;

/// The one-pass pair against the two builds, for one builder.
fn assert_pass_matches<S: ControlSystem<N, M>, const N: usize, const M: usize>(
    system: &S,
    builder: GrowthBound,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    safe: &SafeSet<N>,
    what: &str,
) {
    let both = builder
        .build_both(system, grid, actions, safe, &|_| {})
        .unwrap();
    let ignore: Abstraction = builder
        .build_within(system, grid, actions, None, &|_| {})
        .unwrap();
    let avoid = builder
        .build_within(system, grid, actions, Some(safe), &|_| {})
        .unwrap();
    assert!(
        both.ignore == ignore,
        "{what}: the ignore abstraction differs"
    );
    assert!(both.avoid == avoid, "{what}: the avoid abstraction differs");
    // Both specifications must be exercised: the tube drops pairs the end box keeps.
    let (kept, dropped) = (avoid.num_transitions(), ignore.num_transitions());
    assert!(kept > 0 && kept < dropped, "{what}: {kept} of {dropped}");
}

#[test]
fn one_pass_gives_both_abstractions_bit_for_bit() {
    let vehicle = common::vehicle();
    // path_planning_local.toml's local bounds, derived by refined enclosures over every
    // tube box, took minutes here along the plain path; the pendulum below has local bounds.
    for file in ["experiments/path_planning.toml"] {
        let exp = Experiment::load(Path::new(file)).unwrap();
        let quick = Problem::<3, 2>::new(&exp, true).unwrap();
        let pairs = shared_builds(&quick.rows);
        assert!(pairs.len() >= 4, "{file}: {} pairs", pairs.len());
        for pair in pairs {
            let plan = &quick.rows[pair.avoid];
            let (grid, actions) = (plan.grid(), plan.actions());
            let safe = plan.spec.safe_set(&grid);
            let fast = GrowthBound {
                bound: plan.growth_bound,
                ..GrowthBound::new(plan.max_substep)
            };
            // The traced replay, the plain integration (a tube per cell) and explicit
            // lists are three paths through the pass.
            for (builder, path) in [
                (fast, "replay"),
                (
                    GrowthBound {
                        replay_invariant: false,
                        ..fast
                    },
                    "plain",
                ),
                (
                    GrowthBound {
                        explicit_lists: true,
                        ..fast
                    },
                    "lists",
                ),
            ] {
                let what = format!("{file}, {}, {path}", plan.label);
                assert_pass_matches(&vehicle, builder, &grid, &actions, &safe, &what);
            }
        }
    }
    // A system without invariant dimensions, with local bounds, and a wall of its own.
    let grid = Grid::new(common::pendulum_box(), [0.2, 0.2]).unwrap();
    let inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let actions = ActionSet::grid(&inputs, &[InputSpacing::Step(3.0)], vec![0.1, 0.3]).unwrap();
    let wall = Hyperbox::new([0.5, -2.0], [0.7, 4.0]).unwrap();
    let safe = SafeSet::new(*grid.domain(), vec![wall]);
    for bound in [BoundScope::Global, BoundScope::Local] {
        let builder = GrowthBound {
            bound,
            ..GrowthBound::new(0.05)
        };
        let what = format!("pendulum, {}", bound.name());
        assert_pass_matches(&common::pendulum(), builder, &grid, &actions, &safe, &what);
    }
}

fn options(out: &Path, share_builds: bool, rows: Option<Vec<usize>>, resume: bool) -> RunOptions {
    RunOptions {
        quick: true,
        out_dir: out.to_path_buf(),
        show_progress: false,
        rows,
        resume,
        shard: None,
        share_builds,
        controller_format: Default::default(),
    }
}

fn table(dir: &Path, name: &str) -> Vec<Vec<String>> {
    let path: PathBuf = dir.join(name).join("rows.csv");
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(split_csv)
        .collect()
}

/// Both runs' rows.csv, equal row for row and column for column but the timings
/// ([`TIMINGS`]) and `build_shared_with`; the controller files equal byte for byte. Returns the shared run's `build_shared_with`.
fn assert_same_rows(apart: &Path, shared: &Path, name: &str) -> Vec<String> {
    let (a, b) = (table(apart, name), table(shared, name));
    assert_eq!(a.len(), b.len(), "{name}: rows");
    assert_eq!(a[0], b[0], "{name}: columns");
    for (x, y) in a.iter().zip(&b).skip(1) {
        for (k, column) in a[0].iter().enumerate() {
            if !TIMINGS.contains(&column.as_str()) && column != "build_shared_with" {
                assert_eq!(x[k], y[k], "{name}: row {}, column {column}", x[1]);
            }
        }
    }
    let controllers = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        let folder = dir.join(name).join("controllers");
        let Ok(entries) = std::fs::read_dir(&folder) else {
            return Vec::new();
        };
        let mut files: Vec<(String, Vec<u8>)> = entries
            .map(|e| {
                let path = e.unwrap().path();
                let bytes = std::fs::read(&path).unwrap();
                (path.file_name().unwrap().to_string_lossy().into(), bytes)
            })
            .collect();
        files.sort();
        files
    };
    assert!(
        controllers(apart) == controllers(shared),
        "{name}: controller files"
    );
    let column = b[0].iter().position(|c| c == "build_shared_with").unwrap();
    b.iter().skip(1).map(|r| r[column].clone()).collect()
}

/// Every experiment `reproduce` runs, at its quick settings: run with shared passes, and
/// where that paired rows, row by row too; the two write the same rows in every column but
/// timings (sweeps with the between axis outermost or innermost, `avoid`, local bounds, the
/// systems written as equations). Every row that names a twin is named back by it.
#[test]
fn shared_and_row_by_row_runs_write_the_same_rows_in_every_experiment() {
    let dir = scratch("shared-builds");
    let mut files: Vec<PathBuf> = std::fs::read_dir("experiments")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut with_twins = Vec::new();
    for file in &files {
        let exp = Experiment::load(file).unwrap();
        if !exp.config.paper {
            continue;
        }
        let name = exp.name.clone();
        let (apart, shared) = (dir.join("apart"), dir.join("shared"));
        let output = run_experiment(&exp, &options(&shared, true, None, false)).unwrap();
        let twins: Vec<(&str, &str)> = output
            .rows
            .iter()
            .filter_map(|r| Some((r.row.as_str(), r.build_shared_with.as_deref()?)))
            .collect();
        for &(row, twin) in &twins {
            assert!(
                twins.contains(&(twin, row)),
                "{name}: {row} names {twin}, which does not name it back"
            );
        }
        if twins.is_empty() {
            continue;
        }
        run_experiment(&exp, &options(&apart, false, None, false)).unwrap();
        let with = assert_same_rows(&apart, &shared, &name);
        assert_eq!(with.iter().filter(|w| !w.is_empty()).count(), twins.len());
        // Row by row, no row names one.
        assert!(
            assert_same_rows(&shared, &apart, &name)
                .iter()
                .all(String::is_empty)
        );
        with_twins.push((name, twins.len()));
    }
    // The files with `avoid` rows, the sensitivity sweep among them.
    assert!(
        with_twins.len() >= 5
            && with_twins
                .iter()
                .any(|(n, k)| n == "path_planning_sensitivity" && *k >= 100),
        "{with_twins:?}"
    );
}

#[test]
fn a_resumed_run_builds_alone_the_twin_of_a_finished_row() {
    let dir = scratch("shared-resume");
    let exp = Experiment::load(Path::new("experiments/path_planning.toml")).unwrap();
    let quick = Problem::<3, 2>::new(&exp, true).unwrap();
    let pair = shared_builds(&quick.rows)[0];
    let (apart, shared) = (dir.join("apart"), dir.join("shared"));
    run_experiment(&exp, &options(&apart, false, None, false)).unwrap();
    // The first run does the pair's `ignore` row only; the resumed one the rest.
    let first = options(&shared, true, Some(vec![pair.ignore + 1]), false);
    run_experiment(&exp, &first).unwrap();
    let output = run_experiment(&exp, &options(&shared, true, None, true)).unwrap();
    assert_eq!(output.rows[pair.avoid].build_shared_with, None);
    assert_eq!(output.rows[pair.ignore].build_shared_with, None);
    assert_same_rows(&apart, &shared, "path_planning");
}

/// Only rows that differ in `between_samples` alone are paired: another substep, another
/// input grid or a sampled method keeps a row on its own, and each row is in one pair.
#[test]
fn only_rows_that_differ_only_between_samples_are_paired() {
    let text = r#"
title = "pairs"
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
obstacles = [{ lower = [1.0, -10.0], upper = [1.2, -5.0] }]
[cost]
kind = "time"
[sampling]
policy = "conservative"
seed = 1

[[rows]]
label = "a"
timesteps = [0.1]
input_step = [3.0]

[[rows]]
label = "a avoid, other substep"
timesteps = [0.1]
input_step = [3.0]
max_substep = 0.02
between_samples = "avoid"

[[rows]]
label = "a avoid"
timesteps = [0.1]
input_step = [3.0]
between_samples = "avoid"

[[rows]]
label = "a again"
timesteps = [0.1]
input_step = [3.0]

[[rows]]
label = "b avoid, other inputs"
timesteps = [0.1]
input_step = [6.0]
between_samples = "avoid"

[[rows]]
label = "sampled"
method = "sampled"
timesteps = [0.1]
input_step = [3.0]
samples = 4

[[rows]]
label = "sampled avoid"
method = "sampled"
timesteps = [0.1]
input_step = [3.0]
samples = 4
between_samples = "avoid"
"#;
    let exp = Experiment::parse(Path::new("experiments/pairs.toml"), text).unwrap();
    let problem = Problem::<2, 1>::new(&exp, false).unwrap();
    let pairs = shared_builds(&problem.rows);
    assert_eq!(pairs.len(), 1, "{pairs:?}");
    assert_eq!((pairs[0].ignore, pairs[0].avoid), (0, 2));
    assert_eq!(pairs[0].twin_of(2), Some(0));
    assert_eq!(pairs[0].twin_of(3), None);
    // A shard takes the pair as one unit, the other rows one each.
    let units = tempo::plan::estimate::work_units(&[exp], false).unwrap();
    let rows: Vec<Vec<usize>> = units.iter().map(|u| u.rows.clone()).collect();
    assert_eq!(
        rows,
        [vec![0, 2], vec![1], vec![3], vec![4], vec![5], vec![6]]
    );
}

/// The traced `avoid` build answers its tube queries by the per-dimension screen; the plain
/// build (a tube per cell) asks the safe set. They agree bit for bit with the maze's walls
/// (the screen exact) and with walls cut down by inequalities (the screen only says clear).
#[test]
fn the_screened_avoid_build_equals_the_plain_one_with_and_without_inequalities() {
    let vehicle = common::vehicle();
    use std::collections::BTreeMap;
    use std::sync::Arc;
    use tempo::equations::inequality::Conditions;
    let exp = Experiment::load(Path::new("experiments/path_planning.toml")).unwrap();
    let quick = Problem::<3, 2>::new(&exp, true).unwrap();
    let plan = quick
        .rows
        .iter()
        .find(|r| r.label == "0.2, 0.5, 0.8 (avoid)")
        .unwrap();
    let (grid, actions) = (plan.grid(), plan.actions());
    let states = ["x".to_string(), "y".to_string(), "theta".to_string()];
    let disc = Arc::new(
        Conditions::parse(
            "where",
            &["(x - 4.7)^2 + (y - 5)^2 <= 4".to_string()],
            &states,
            &BTreeMap::new(),
        )
        .unwrap(),
    );
    let plain_walls = plan.spec.safe_set(&grid);
    let obstacles = plain_walls.obstacles().to_vec();
    let cut = SafeSet::new(plan.domain, obstacles.clone())
        .with_conditions(vec![Some(disc); obstacles.len()]);
    let fast = GrowthBound::new(plan.max_substep);
    let plain = GrowthBound {
        replay_invariant: false,
        ..fast
    };
    let mut kept = Vec::new();
    for (safe, what) in [(&plain_walls, "walls"), (&cut, "walls within a disc")] {
        let screened = fast
            .build_within(&vehicle, &grid, &actions, Some(safe), &|_| {})
            .unwrap();
        let asked = plain
            .build_within(&vehicle, &grid, &actions, Some(safe), &|_| {})
            .unwrap();
        assert!(screened == asked, "{what}: the builds differ");
        kept.push(screened.num_transitions());
    }
    // The disc keeps only the walls' middle parts: more pairs stay available.
    assert!(kept[0] < kept[1], "{kept:?}");
}
