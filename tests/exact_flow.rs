//! The vehicle's closed-form flow (its experiment files give it) is the system: it agrees with RK4 at a very fine step to
//! 1e-9 over the experiments' timesteps and inputs, the schedule's exact passes agree with
//! it, and sampled abstractions built with it do not depend on the thread count.

mod common;
use tempo::abstraction::{AbstractionBuilder, OutOfDomain, Sampled};
use tempo::integrate::{Schedule, rk4_step};
use tempo::safe_set::SafeSet;
use tempo::system::{ControlSystem, Ode, OdeTerms, State, Uncertainty};

/// RK4 from `x` over `t` in steps of at most `h`.
fn fine_rk4(vehicle: &Ode<3, 2>, terms: &OdeTerms<2>, x: &State<3>, t: f64) -> State<3> {
    let steps = (t / 1e-4).ceil() as u32;
    let h = t / f64::from(steps);
    (0..steps).fold(*x, |x, _| rk4_step(vehicle, terms, &x, h))
}

#[test]
fn the_vehicle_flow_agrees_with_fine_rk4_to_1e_9() {
    let vehicle = common::vehicle();
    // Every input of the experiments' grids lies in [-1, 1]^2: the grid of step 0.25 covers
    // straight driving (u2 = 0), reversing, the bounds, and turn rates down to 0.
    let values: Vec<f64> = (-4..=4).map(|k| f64::from(k) * 0.25).collect();
    let timesteps = [0.2, 0.3, 0.5, 0.7, 0.8, 1.1, 1.5, 1.9];
    let mut worst = 0.0f64;
    for &u1 in &values {
        for &u2 in &values {
            let terms = vehicle.input_terms(&[u1, u2]);
            for (k, &tau) in timesteps.iter().enumerate() {
                let x0 = [0.4 + 0.1 * k as f64, 0.4, -3.0 + 0.8 * k as f64];
                let exact = vehicle.exact_flow(&x0, &terms, tau).unwrap();
                let rk4 = fine_rk4(&vehicle, &terms, &x0, tau);
                for i in 0..3 {
                    worst = worst.max((exact[i] - rk4[i]).abs());
                }
            }
        }
    }
    assert!(worst < 1e-9, "largest difference {worst:e}");
    // Tiny turn rates: the sinc form does not lose digits where sines nearly cancel.
    let terms = vehicle.input_terms(&[1.0, 1e-9]);
    let exact = vehicle.exact_flow(&[0.0, 0.0, 0.3], &terms, 1.9).unwrap();
    let rk4 = fine_rk4(&vehicle, &terms, &[0.0, 0.0, 0.3], 1.9);
    assert!(
        (0..3).all(|i| (exact[i] - rk4[i]).abs() < 1e-12),
        "{exact:?} {rk4:?}"
    );
}

#[test]
fn the_exact_passes_of_a_schedule_are_the_flow_at_each_time() {
    let vehicle = common::vehicle();
    let schedule = Schedule::new(&[1.1, 0.3, 1.9], 0.1).unwrap();
    let terms = vehicle.input_terms(&[0.7, -0.4]);
    let x0 = [1.0, 2.0, 0.5];
    let mut ends = vec![[0.0; 3]; 3];
    let pass = schedule.exact_pass(&vehicle, &terms, false);
    assert!(pass.is_some(), "the vehicle has a closed form");
    schedule.flow_true(&vehicle, &terms, pass.as_ref(), &x0, &mut ends);
    for (k, &tau) in [1.1, 0.3, 1.9].iter().enumerate() {
        assert_eq!(ends[k], vehicle.exact_flow(&x0, &terms, tau).unwrap());
        let one = schedule.exact_pass_to(&vehicle, &terms, k);
        assert_eq!(
            schedule.flow_to_true(&vehicle, &terms, one.as_ref(), &x0, k),
            ends[k]
        );
    }
    let (mut states, mut snapshots) = (Vec::new(), vec![[0.0; 3]; 3]);
    let dense = schedule.exact_pass(&vehicle, &terms, true);
    schedule.flow_dense_true(
        &vehicle,
        &terms,
        dense.as_ref(),
        &x0,
        &mut states,
        &mut snapshots,
    );
    assert_eq!(snapshots, ends, "bit for bit");
    assert_eq!(states.len() as u64, schedule.steps() + 1);
    // Every dense state is the flow at its substep's time (0.1 s apart here).
    for (j, x) in states.iter().enumerate() {
        let t = j as f64 * 0.1;
        let exact = vehicle.exact_flow(&x0, &terms, t).unwrap();
        assert!(
            (0..3).all(|i| (x[i] - exact[i]).abs() < 1e-12),
            "substep {j}"
        );
    }
    // The closed loop integrates the same flow: the end of a held step is the flow's.
    let many = vehicle.exact_pass(&terms, &[0.3, 1.1]).unwrap();
    let mut out = [[0.0; 3]; 2];
    vehicle.exact_states(&many, &x0, &mut out);
    assert_eq!(out[1], vehicle.exact_flow(&x0, &terms, 1.1).unwrap());
}

#[test]
fn a_system_without_a_closed_form_keeps_rk4() {
    let p = common::pendulum();
    let schedule = Schedule::new(&[0.1, 0.3], 0.01).unwrap();
    let terms = p.input_terms(&[2.0]);
    assert!(p.exact_flow(&[0.5, 0.0], &terms, 0.1).is_none());
    let pass = schedule.exact_pass(&p, &terms, false);
    assert!(pass.is_none());
    let (mut a, mut b) = (vec![[0.0; 2]; 2], vec![[0.0; 2]; 2]);
    schedule.flow(&p, &terms, &[0.5, 0.0], &mut a);
    schedule.flow_true(&p, &terms, pass.as_ref(), &[0.5, 0.0], &mut b);
    assert_eq!(a, b);
    assert!(schedule.exact_pass_to(&p, &terms, 1).is_none());
    assert_eq!(
        schedule.flow_to_true(&p, &terms, None, &[0.5, 0.0], 1),
        a[1]
    );
}

#[test]
fn sampled_rows_with_the_exact_flow_do_not_depend_on_the_thread_count() {
    let vehicle = common::vehicle();
    let (grid, actions, spec) = common::small_vehicle_maze();
    let safe: SafeSet<3> = spec.safe_set(&grid);
    let builder = Sampled {
        samples: 5,
        seed: 3,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    };
    let build = |threads: usize, safe: Option<&SafeSet<3>>| {
        common::with_threads(threads, || {
            builder
                .build_within(&vehicle, &grid, &actions, safe, &|_| {})
                .unwrap()
        })
    };
    for safe in [None, Some(&safe)] {
        let (one, one_stats) = build(1, safe);
        let (two, two_stats) = build(2, safe);
        assert_eq!(one, two);
        assert_eq!(one_stats, two_stats);
        assert!(one.num_transitions() > 0);
    }
    // The build integrates the exact flow: a sample's successor is the cell of its exact
    // end state.
    let abs = builder.build(&vehicle, &grid, &actions, &|_| {}).unwrap();
    let cell = grid.cell_of(&[5.0, 5.0, 0.1]).unwrap();
    let x0 = builder.start_points(&grid, &Uncertainty::none(), cell, 4)[0];
    let terms = vehicle.input_terms(&actions.inputs()[4]);
    let end = vehicle.exact_flow(&x0, &terms, 1.1).unwrap();
    let action = actions.action(4, 1);
    if let Some(c) = grid.cell_of(&end) {
        assert!(abs.successors(cell, action).contains(c));
    }
}
