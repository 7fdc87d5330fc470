//! The benchmark harness: its problems load, the measured code paths run,
//! and the table says met or not met from the numbers, not from anything else.

use tempo::bench::{
    Measurement, SCALING_CELLS, build_row, render_markdown, run_target, scaled_vehicle, solve_time,
    vehicle_closed_loop, vehicle_problem, vehicle_system,
};
use tempo::simulate::Starts;

#[test]
fn the_reference_problem_is_the_one_issue_7_names() {
    let problem = vehicle_problem(false).unwrap();
    let grid = problem.rows[0].grid();
    assert_eq!(grid.counts(), &[51, 51, 35]);
    assert_eq!(grid.num_cells(), 91_035);
    let actions = problem.rows[0].actions();
    assert_eq!(actions.len(), 49);
    assert!(actions.inputs()[0].iter().all(|u| (u + 0.9).abs() < 1e-12));
    assert_eq!(problem.rows[0].timesteps, vec![0.3]);
    assert_eq!(problem.spec.obstacles.len(), 15);
    let temporal = problem.rows[1].actions();
    assert_eq!(temporal.len(), 48);
    // The scaling grids have about the cells they are named for.
    for cells in SCALING_CELLS {
        let n = scaled_vehicle(cells).unwrap().rows[0].grid().num_cells() as f64;
        assert!((n / cells - 1.0).abs() < 0.1, "{n} for {cells}");
    }
}

#[test]
fn the_measured_paths_run_and_the_reference_controller_reaches_the_target() {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    let (setup, abs) = build_row(&vehicle, &problem, 0).unwrap();
    assert!(abs.num_transitions() > 0);
    let solution = solve_time(&setup, &abs);
    assert!(
        solution.guarantee(&setup.spec).is_some(),
        "the classic problem is feasible"
    );
    let closed_loop = vehicle_closed_loop(&vehicle, &problem, &setup, &abs, &solution, 0.03);
    let mc = closed_loop.monte_carlo(Starts::Domain, 50, 1);
    let steps: u64 = mc.steps_per_timestep.iter().sum();
    assert_eq!(mc.runs, 50);
    assert!(steps > 0, "runs from the domain take steps");
    assert_eq!(
        mc.failures(),
        0,
        "a sound controller on its own abstraction"
    );
}

#[test]
fn met_follows_the_numbers_and_unknown_targets_are_refused() {
    let m = |measured, limit, met| Measurement {
        target: "t".into(),
        measured,
        limit,
        unit: "s".into(),
        met,
        note: String::new(),
    };
    let table = render_markdown(&[m(0.3, 0.25, false), m(0.2, 0.25, true)]);
    assert!(table.contains("| t | 0.3 | 0.25 | s | **no** |"), "{table}");
    assert!(table.contains("| t | 0.2 | 0.25 | s | yes |"), "{table}");
    let err = run_target("fastest").unwrap_err().to_string();
    assert!(err.contains("unknown benchmark target `fastest`"), "{err}");
}
