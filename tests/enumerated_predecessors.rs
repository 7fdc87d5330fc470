//! Completions counted by slices (for blocks that repeat along invariant dimensions) are
//! those of the inverted lists, cell by cell, on the vehicle and on the aircraft; the
//! values and controllers they give are the same bit for bit.

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use std::path::Path;
use tempo::abstraction::{Abstraction, BlockShape, BlockStore, GrowthBound};
use tempo::geometry::Hyperbox;
use tempo::grid::{CellId, CellRange, Grid};
use tempo::plan::dispatch::SystemTask;
use tempo::plan::{Experiment, Problem, RowMethod};
use tempo::spec::{AbstractSpec, BetweenSamples};
use tempo::synthesis::completions::Completions;
use tempo::synthesis::{SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Ode};

/// Settles every cell in a shuffled order, asserting that both counters complete the same
/// pairs after each cell; returns how many pairs completed.
fn settle_shuffled(
    lists: &mut Completions,
    sliced: &mut Completions,
    num_cells: usize,
    rng: &mut StdRng,
    what: &str,
) -> usize {
    let mut order: Vec<u32> = (0..num_cells as u32).collect();
    order.shuffle(rng);
    let mut completed = 0;
    for &c in &order {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        lists.settle(CellId(c), |s, u| a.push((s, u)));
        sliced.settle(CellId(c), |s, u| b.push((s, u)));
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b, "{what}: after cell {c}");
        completed += a.len();
    }
    completed
}

/// Settling every cell in a shuffled order, the slices complete the same pairs after each
/// cell as the inverted lists, and every usable pair completes once.
fn same_completions(abs: &Abstraction, what: &str) {
    let remaining: Vec<u32> = (0..abs.num_pairs())
        .map(|p| abs.successors_of(tempo::abstraction::PairId(p)).len() as u32)
        .collect();
    let usable = remaining.iter().filter(|&&r| r > 0).count();
    let count = |c, a| remaining[abs.pair(c, a).0 as usize];
    let mut lists = Completions::lists(abs, count);
    let mut sliced = Completions::new(abs, count);
    assert!(
        matches!(sliced, Completions::Enumerated(_)),
        "{what}: the blocks repeat"
    );
    let completed = settle_shuffled(
        &mut lists,
        &mut sliced,
        abs.num_cells(),
        &mut StdRng::seed_from_u64(7),
        what,
    );
    assert_eq!(completed, usable, "{what}");
    assert!(completed > 0, "{what}");
}

fn check_file(file: &str, betweens: &[BetweenSamples]) {
    let exp = Experiment::load(Path::new(file)).unwrap();
    struct Rows<'a>(&'a Experiment, &'a [BetweenSamples], &'a str);
    impl SystemTask for Rows<'_> {
        type Output = ();
        fn run<S, const N: usize, const M: usize>(self, system: &S)
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.0, true).unwrap();
            for plan in problem
                .rows
                .iter()
                .filter(|p| matches!(p.method, RowMethod::GrowthBound))
            {
                for &between in self.1 {
                    let grid = plan.grid();
                    let actions = plan.actions();
                    let safe =
                        (between == BetweenSamples::Avoid).then(|| plan.spec.safe_set(&grid));
                    let abs = GrowthBound::new(plan.max_substep)
                        .build_within(system, &grid, &actions, safe.as_ref(), &|_| {})
                        .unwrap();
                    let what = format!("{} row {} ({between:?})", self.2, plan.label);
                    same_completions(&abs, &what);
                    // The sweep over either gives the same values and controllers.
                    let spec = AbstractSpec::under(
                        &grid,
                        &plan.spec,
                        &system.uncertainty().measurement_error,
                    );
                    let cost = |_, a| actions.timestep(a);
                    let by_lists = worst_case_value(
                        &abs.clone().repeating_along(&[]),
                        &spec,
                        cost,
                        SynthesisOptions::default(),
                    );
                    let enumerated =
                        worst_case_value(&abs, &spec, cost, SynthesisOptions::default());
                    assert!(
                        by_lists
                            .value
                            .iter()
                            .zip(&enumerated.value)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{what}: values differ"
                    );
                    assert_eq!(by_lists.controller, enumerated.controller, "{what}");
                }
            }
        }
    }
    // The dimensions are named here, not dispatched: a test crate that dispatches
    // instantiates the pipeline for every pair of dimensions.
    let ode: Ode<3, 2> = tempo::plan::ode_system(&exp.config.system)
        .unwrap_or_else(|| panic!("{file}: not a system of 3 states and 2 inputs"));
    Rows(&exp, betweens, file).run(&ode)
}

#[test]
fn slices_complete_what_the_lists_complete_on_the_vehicle() {
    check_file(
        "experiments/path_planning.toml",
        &[BetweenSamples::Ignore, BetweenSamples::Avoid],
    );
}

#[test]
fn slices_complete_what_the_lists_complete_on_the_aircraft() {
    check_file("experiments/aircraft.toml", &[BetweenSamples::Ignore]);
}

/// Blocks that repeat along dimensions 0 and 2 of a 7 x 5 x 6 grid, except where a
/// pair's block is moved by a cell (odd) or clipped at the grid's edge; some pairs are
/// not usable. Read as repeating along `repeats` (along dimension 1 most blocks are then
/// odd), and the cells settled in a shuffled order, the slices complete the same pairs
/// after every cell as the inverted lists.
#[test]
fn slices_complete_what_the_lists_complete_with_odd_and_clipped_blocks() {
    // Two repeating dimensions, one, and three (the general odometer).
    for repeats in [
        [true, false, true],
        [false, false, true],
        [true, true, true],
    ] {
        odd_and_clipped_blocks(repeats);
    }
}

fn odd_and_clipped_blocks(repeats: [bool; 3]) {
    let grid = Grid::new(Hyperbox::new([0.0; 3], [7.0, 5.0, 6.0]).unwrap(), [1.0; 3]).unwrap();
    let shape = BlockShape::of(&grid).unwrap();
    let actions = 3usize;
    let mut rng = StdRng::seed_from_u64(11);
    // Per (class = index along dimension 1, action), a relative block.
    let windows: Vec<([i32; 3], [i32; 3])> = (0..5 * actions)
        .map(|_| {
            let lo = [
                rng.random_range(-2..=0),
                rng.random_range(0..3),
                rng.random_range(-1..=0),
            ];
            let hi = [
                lo[0] + rng.random_range(0..3),
                lo[1] + rng.random_range(0..3),
                lo[2] + rng.random_range(0..2),
            ];
            (lo, hi)
        })
        .collect();
    let mut bounds = Vec::new();
    let mut remaining = Vec::new();
    let mut moved = 0;
    for c in 0..grid.num_cells() as u32 {
        let index = shape.index_of(CellId(c));
        for a in 0..actions {
            let (mut lo, hi) = windows[index[1] as usize * actions + a];
            if rng.random_bool(0.15) {
                lo[0] -= 1; // an odd block
                moved += 1;
            }
            let mut range = CellRange {
                lo: [0u32; 3],
                hi: [0u32; 3],
            };
            for d in 0..3 {
                // Relative along 0 and 2; along 1 as per the class (absolute).
                let shift = if d == 1 { 0 } else { index[d] as i32 };
                let last = shape.counts()[d] as i32 - 1;
                range.lo[d] = (lo[d] + shift).clamp(0, last) as u32;
                range.hi[d] = (hi[d] + shift).clamp(0, last) as u32;
            }
            let mut slot = [0u16; 6];
            if rng.random_bool(0.1) {
                BlockStore::write_empty(&mut slot);
                remaining.push(0);
            } else {
                BlockStore::write(&mut slot, &range);
                // Some usable-looking pairs are not usable (an obstacle successor).
                let usable = !rng.random_bool(0.1);
                let len: u32 = (0..3).map(|d| range.hi[d] - range.lo[d] + 1).product();
                remaining.push(if usable { len } else { 0 });
            }
            bounds.extend_from_slice(&slot);
        }
    }
    assert!(moved > 0);
    let abs = Abstraction::from_blocks(
        grid.num_cells(),
        actions,
        vec![0; actions],
        BlockStore::new(shape, bounds),
    )
    .repeating_along(&repeats);
    let count = |c, a| remaining[abs.pair(c, a).0 as usize];
    let mut lists = Completions::lists(&abs, count);
    let mut sliced = Completions::new(&abs, count);
    let Completions::Enumerated(enumerated) = &sliced else {
        panic!("the blocks repeat");
    };
    assert!(
        enumerated.odd_pairs() > 0,
        "{repeats:?}: odd pairs are exercised"
    );
    let what = format!("{repeats:?}");
    let completed = settle_shuffled(&mut lists, &mut sliced, grid.num_cells(), &mut rng, &what);
    assert_eq!(completed, remaining.iter().filter(|&&r| r > 0).count());
}
