//! The validated growth-bound abstraction holds where rounding breaks the RK4 one, and holds
//! the true end states everywhere:
//! - the drift case: `z' = 1e-21` on `z <= 0`. A trajectory from the top face ends at
//!   `5e-22 > 0`, outside X, but rounded to nearest the top cells' end boxes end at exactly
//!   0.0 and their actions count as available. Validated, they are unavailable;
//! - the pendulum on a small grid: every sampled start's end state (RK4 at a step 500 times
//!   finer, far from every cell face) lies in a successor of an available pair, no pair is
//!   left unproved, and the abstraction's transitions are within a few percent of the RK4
//!   one's, so that it does not hold by being coarse.

mod common;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::abstraction::{
    AbstractionBuilder, ActionId, ActionSet, BoundScope, GrowthBound, ValidatedGrowthBound,
};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::system::{ControlSystem, Ode};

fn rk4(max_substep: f64) -> GrowthBound {
    GrowthBound {
        max_substep,
        replay_invariant: true,
        explicit_lists: false,
        bound: BoundScope::Global,
    }
}

fn drift() -> Ode<2, 1> {
    Ode::new(common::model_of(
        &["z", "y"],
        &["u"],
        &["1e-21", "y + 0 * u"],
    ))
}

#[test]
fn the_drift_past_the_top_face_makes_the_top_cells_unavailable() {
    let system = drift();
    let grid = Grid::new(
        Hyperbox::new([-3.0, -1.0], [0.0, 1.0]).unwrap(),
        [0.25, 0.25],
    )
    .unwrap();
    let actions = ActionSet::new(vec![[0.0]], vec![0.5]);
    let a = ActionId(0);
    let top = |c| grid.cell_box(c).upper[0] == 0.0;
    // Only pairs whose y-successors stay in X can be available at all.
    let rounded = rk4(0.1).build(&system, &grid, &actions, &|_| {}).unwrap();
    let escaping = grid
        .cells()
        .filter(|&c| top(c) && !rounded.successors(c, a).is_empty())
        .count();
    assert!(
        escaping > 0,
        "rounded to nearest, some top cell keeps its action"
    );
    let (validated, stats) = ValidatedGrowthBound { max_substep: 0.1 }
        .build_with_stats(&system, &grid, &actions, &|_| {})
        .unwrap();
    assert_eq!(stats.unproved_pairs, 0);
    for c in grid.cells().filter(|&c| top(c)) {
        assert!(
            validated.successors(c, a).is_empty(),
            "cell {c:?}: every trajectory from its top face leaves X"
        );
    }
    // Below the top row the pairs the rounded build keeps are kept.
    let kept = grid
        .cells()
        .filter(|&c| !top(c) && !rounded.successors(c, a).is_empty())
        .filter(|&c| !validated.successors(c, a).is_empty())
        .count();
    // The 11 rows below the top keep (nearly all) their actions: rounding outward may drop
    // a pair whose y-box ends on X's face.
    assert!(
        10 * kept >= 9 * 11 * escaping,
        "{kept} pairs below the top kept, of {}",
        11 * escaping
    );
}

/// RK4 from `x` over `tau` at `steps` steps: the reference end state.
fn fine_end<S: ControlSystem<2, 1>>(system: &S, x: [f64; 2], u: [f64; 1], tau: f64) -> [f64; 2] {
    let terms = system.input_terms(&u);
    let steps = 3000;
    let h = tau / f64::from(steps);
    system.rk4_steps(&x, &terms, h, steps)
}

/// Whether `end` is far enough from every cell face to be checked (an end within 1e-6
/// cells of a face is skipped: the reference's own error could put it either side), and if
/// so, asserts that it lies in a successor of the pair `what`.
fn end_is_a_successor(
    grid: &Grid<2>,
    succ: &tempo::abstraction::Successors<'_>,
    end: [f64; 2],
    what: &str,
) -> bool {
    let far_from_faces = (0..2).all(|i| {
        let q = (end[i] - grid.domain().lower[i]) / grid.cell_size()[i];
        (q - q.round()).abs() > 1e-6
    });
    if !far_from_faces {
        return false;
    }
    let cell_of = grid
        .cell_of(&end)
        .unwrap_or_else(|| panic!("{what}: {end:?} left X from an available pair"));
    assert!(succ.contains(cell_of), "{what}: {end:?} escapes");
    true
}

#[test]
fn every_sampled_end_state_of_the_pendulum_is_a_successor() {
    let system = common::pendulum();
    let grid = Grid::new(Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(), [0.1, 0.1]).unwrap();
    let actions = ActionSet::new(vec![[-1.0], [0.0], [1.0]], vec![0.15, 0.3]);
    let (validated, stats) = ValidatedGrowthBound { max_substep: 0.05 }
        .build_with_stats(&system, &grid, &actions, &|_| {})
        .unwrap();
    assert_eq!(stats.unproved_pairs, 0);
    let rounded = rk4(0.05).build(&system, &grid, &actions, &|_| {}).unwrap();
    let (v, r) = (validated.num_transitions(), rounded.num_transitions());
    // Within a few percent of the RK4 build's: fewer where the Jacobian bounded over the
    // trajectories' region is below the bound over X, more where boxes round outward.
    assert!(
        (v as f64) < 1.05 * r as f64 && (v as f64) > 0.9 * r as f64,
        "{v} validated, {r} rounded"
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(36);
    let (mut checked, mut available) = (0, 0);
    for cell in grid.cells() {
        let b = grid.cell_box(cell);
        for (input, u) in actions.inputs().iter().enumerate() {
            for (t, &tau) in actions.timesteps().iter().enumerate() {
                let a = actions.action(input, t);
                let succ = validated.successors(cell, a);
                if succ.is_empty() {
                    continue;
                }
                available += 1;
                for _ in 0..4 {
                    let x = std::array::from_fn(|i| rng.random_range(b.lower[i]..=b.upper[i]));
                    let end = fine_end(&system, x, *u, tau);
                    let what = format!("{cell:?} {u:?} {tau}");
                    checked += u64::from(end_is_a_successor(&grid, &succ, end, &what));
                }
            }
        }
    }
    assert!(
        available > 1000 && checked > 4000,
        "{available} pairs, {checked} ends"
    );
}

/// Under a disturbance `|d_2| <= 0.05`, every end state of a disturbed trajectory lies in a
/// successor: disturbances held constant at a corner of their box or drawn inside it, and
/// switched at mid-step, so that the signal is not one value. The boxes grow with the
/// disturbance's integral term: more transitions than without it, and within a few percent
/// of the RK4 build under the same disturbance.
#[test]
fn every_disturbed_end_state_of_the_pendulum_is_a_successor() {
    use tempo::system::{Disturbed, Uncertainty};
    let w = [0.0, 0.05];
    let system = common::pendulum().with_uncertainty(Uncertainty {
        disturbance: w,
        measurement_error: [0.0; 2],
    });
    let grid = Grid::new(Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(), [0.1, 0.1]).unwrap();
    let actions = ActionSet::new(vec![[-1.0], [0.0], [1.0]], vec![0.15, 0.3]);
    let (validated, stats) = ValidatedGrowthBound { max_substep: 0.05 }
        .build_with_stats(&system, &grid, &actions, &|_| {})
        .unwrap();
    assert_eq!(stats.unproved_pairs, 0);
    let undisturbed = ValidatedGrowthBound { max_substep: 0.05 }
        .build(&common::pendulum(), &grid, &actions, &|_| {})
        .unwrap();
    let rounded = rk4(0.05).build(&system, &grid, &actions, &|_| {}).unwrap();
    let (v, r) = (validated.num_transitions(), rounded.num_transitions());
    assert!(
        v > undisturbed.num_transitions(),
        "{v} disturbed, {} undisturbed",
        undisturbed.num_transitions()
    );
    assert!(
        (v as f64) < 1.05 * r as f64 && (v as f64) > 0.9 * r as f64,
        "{v} validated, {r} rounded"
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(37);
    let (mut checked, mut available) = (0, 0);
    for cell in grid.cells() {
        let b = grid.cell_box(cell);
        for (input, u) in actions.inputs().iter().enumerate() {
            for (t, &tau) in actions.timesteps().iter().enumerate() {
                let succ = validated.successors(cell, actions.action(input, t));
                if succ.is_empty() {
                    continue;
                }
                available += 1;
                for k in 0..4 {
                    let x = std::array::from_fn(|i| rng.random_range(b.lower[i]..=b.upper[i]));
                    let mut d = || -> [f64; 2] {
                        std::array::from_fn(|i| match k {
                            0 => w[i],
                            1 => -w[i],
                            _ => rng.random_range(-w[i]..=w[i]),
                        })
                    };
                    let (first, second) = (d(), d());
                    let half = |x: [f64; 2], value| {
                        let disturbed = Disturbed {
                            system: &system,
                            value,
                        };
                        fine_end(&disturbed, x, *u, 0.5 * tau)
                    };
                    let end = half(half(x, first), second);
                    let what = format!("{cell:?} {u:?} {tau}");
                    checked += u64::from(end_is_a_successor(&grid, &succ, end, &what));
                }
            }
        }
    }
    assert!(
        available > 1000 && checked > 4000,
        "{available} pairs, {checked} ends"
    );
}

/// The Jacobian region: a start box at the aircraft's corner (lowest speed, highest flight
/// path angle) grown by the measurement error reaches beyond X, where `d(gamma')/d(gamma) =
/// g sin(gamma) / v` exceeds the bound derived over X. The validated builder bounds the
/// Jacobian over the a-priori enclosures of the box's trajectories instead: that bound
/// covers the Jacobian at every state of 400 sampled trajectories (fine RK4, 0.25 s), at
/// every input the file checks its matrix at, while the bound over X is exceeded there.
#[test]
fn the_jacobian_bound_covers_the_trajectories_from_a_corner_of_x_grown_by_z() {
    use tempo::interval::Interval;
    use tempo::validated::hull_trajectory;
    let file = "experiments/aircraft.toml";
    let ode: Ode<3, 2> = common::system_of(file, &[]);
    let model = ode.model();
    let exp = tempo::plan::Experiment::load(std::path::Path::new(file)).unwrap();
    let (lo, hi) = (&exp.config.state.lower, &exp.config.state.upper);
    let x: Vec<Interval> = (0..3).map(|i| Interval::new(lo[i], hi[i])).collect();
    let eta = &exp.config.state.cell_size;
    let z = ode.uncertainty().measurement_error;
    let disturbance: Vec<Interval> = ode
        .uncertainty()
        .disturbance
        .iter()
        .map(|&w| Interval::new(-w, w))
        .collect();
    let corner = [lo[0], hi[1], 0.5 * (lo[2] + hi[2])];
    let r0: Vec<f64> = (0..3).map(|i| 0.5 * eta[i] + z[i]).collect();
    let start: Vec<Interval> = (0..3)
        .map(|i| Interval::new(corner[i] - r0[i], corner[i] + r0[i]))
        .collect();
    let tape = model.taylor_tape();
    let lengths = [Interval::point(0.05); 5];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut beyond_x = 0;
    for u in [
        [0.0, 0.0],
        [32000.0, 0.0],
        [32000.0, 0.0785],
        [32000.0, 0.1374],
    ] {
        // As the builder does: every trajectory under the file's disturbance.
        let boxes = hull_trajectory(
            &tape,
            &start,
            &u.map(Interval::point),
            Some(&disturbance),
            &lengths,
        )
        .expect("enclosed");
        let mut region = boxes[0].clone();
        for b in &boxes[1..] {
            for (r, o) in region.iter_mut().zip(b) {
                *r = r.hull(*o);
            }
        }
        let bound = ode.growth_bound(
            &u,
            &Hyperbox {
                lower: std::array::from_fn(|i| region[i].lo),
                upper: std::array::from_fn(|i| region[i].hi),
            },
        );
        let over_x = model.growth_bound(&x, &u.map(Interval::point)).unwrap();
        let terms = ode.input_terms(&u);
        for _ in 0..100 {
            let mut s: [f64; 3] =
                std::array::from_fn(|i| rng.random_range(start[i].lo..=start[i].hi));
            for _ in 0..250 {
                s = ode.rk4_steps(&s, &terms, 0.001, 1);
                let j = model.jacobian_at(&s, &u);
                for a in 0..3 {
                    for b in 0..3 {
                        let v = if a == b { j[a][b] } else { j[a][b].abs() };
                        assert!(
                            v <= bound[(a, b)],
                            "u = {u:?}, state {s:?}: J[{a}][{b}] = {v:e} above {:e}",
                            bound[(a, b)]
                        );
                        beyond_x += usize::from(v > over_x[a][b]);
                    }
                }
            }
        }
    }
    assert!(
        beyond_x > 0,
        "the bound over X holds there: the test shows nothing"
    );
}

/// Under `avoid` the validated tube holds every trajectory between samples: on the small
/// vehicle maze, from random starts of every available pair, RK4 paths 400 substeps per
/// timestep never meet the wall or leave X. The tube drops pairs whose end boxes are safe
/// (the ignore build keeps them), and it is not coarse: it keeps most of the pairs the RK4
/// build under `avoid` keeps.
#[test]
fn every_sampled_path_of_an_available_pair_stays_safe_under_avoid() {
    let system = common::vehicle();
    let (grid, actions, spec) = common::small_vehicle_maze();
    let safe = spec.safe_set(&grid);
    let builder = ValidatedGrowthBound { max_substep: 0.1 };
    let (avoid, stats) = builder
        .build_within(&system, &grid, &actions, Some(&safe), &|_| {})
        .unwrap();
    assert_eq!(stats.unproved_pairs, 0);
    let (ignore, _) = builder
        .build_with_stats(&system, &grid, &actions, &|_| {})
        .unwrap();
    let rounded = rk4(0.1)
        .build_avoiding(&system, &grid, &actions, &safe, &|_| {})
        .unwrap();
    let available = |a: &tempo::abstraction::Abstraction| {
        grid.cells()
            .flat_map(|c| (0..actions.len()).map(move |k| (c, ActionId(k as u32))))
            .filter(|&(c, k)| !a.successors(c, k).is_empty())
            .count()
    };
    let (n_avoid, n_ignore, n_rounded) =
        (available(&avoid), available(&ignore), available(&rounded));
    let mut dropped = 0;
    for c in grid.cells() {
        for k in 0..actions.len() {
            let a = ActionId(k as u32);
            let (kept, ends) = (
                !avoid.successors(c, a).is_empty(),
                !ignore.successors(c, a).is_empty(),
            );
            assert!(
                !kept || ends,
                "{c:?} {a:?}: available under avoid, not under ignore"
            );
            dropped += u64::from(ends && !kept);
        }
    }
    assert!(dropped > 100, "{dropped} pairs dropped by the tube");
    assert!(
        10 * n_avoid >= 8 * n_rounded,
        "{n_avoid} pairs validated under avoid, {n_rounded} under RK4 ({n_ignore} under ignore)"
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(37);
    let mut paths = 0;
    for cell in grid.cells() {
        let b = grid.cell_box(cell);
        for (input, u) in actions.inputs().iter().enumerate() {
            let terms = system.input_terms(u);
            for (t, &tau) in actions.timesteps().iter().enumerate() {
                if avoid.successors(cell, actions.action(input, t)).is_empty() {
                    continue;
                }
                for _ in 0..2 {
                    let mut x: [f64; 3] =
                        std::array::from_fn(|i| rng.random_range(b.lower[i]..=b.upper[i]));
                    let steps = 400;
                    let h = tau / f64::from(steps);
                    for step in 0..=steps {
                        assert!(
                            safe.contains_point(&x),
                            "{cell:?} {u:?} {tau}: {x:?} unsafe at substep {step}"
                        );
                        x = system.rk4_steps(&x, &terms, h, 1);
                    }
                    paths += 1;
                }
            }
        }
    }
    assert!(paths > 20_000, "{paths} paths");
}
