//! The min-max Dijkstra against a brute-force Bellman value iteration on random small
//! abstractions, the Bellman equation at its solution, and the decrease of the value along
//! the controller.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::abstraction::{Abstraction, ActionId};
use tempo::grid::CellId;
use tempo::spec::AbstractSpec;
use tempo::synthesis::{SynthesisOptions, check_bellman, value_iteration, worst_case_value};

struct Case {
    abs: Abstraction,
    spec: AbstractSpec,
    cost: Vec<f64>,
}

fn random_case(seed: u64) -> Case {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let cells = rng.random_range(5..40usize);
    let actions = rng.random_range(1..5usize);
    let mut counts = Vec::new();
    let mut successors = Vec::new();
    for cell in 0..cells {
        for _ in 0..actions {
            if rng.random_range(0.0..1.0) < 0.2 {
                counts.push(0);
                continue;
            }
            let k = rng.random_range(1..5usize);
            let mut s: Vec<u32> = (0..k).map(|_| rng.random_range(0..cells as u32)).collect();
            if rng.random_range(0.0..1.0) < 0.15 {
                s.push(cell as u32); // a stuttering pair
            }
            s.sort();
            s.dedup();
            counts.push(s.len() as u32);
            successors.extend(s.into_iter().map(CellId));
        }
    }
    let abs = Abstraction::from_counts(cells, actions, vec![0; actions], counts, successors);
    let mut target = vec![false; cells];
    let mut obstacle = vec![false; cells];
    for _ in 0..rng.random_range(1..4) {
        target[rng.random_range(0..cells)] = true;
    }
    for _ in 0..rng.random_range(0..3) {
        let c = rng.random_range(0..cells);
        if !target[c] {
            obstacle[c] = true;
        }
    }
    let initial = (0..cells as u32)
        .filter(|_| rng.random_range(0.0..1.0) < 0.3)
        .map(CellId)
        .collect();
    // Costs on a coarse lattice so that ties between actions really happen.
    let cost = (0..cells * actions)
        .map(|_| f64::from(rng.random_range(1..5u32)) * 0.25)
        .collect();
    Case {
        abs,
        spec: AbstractSpec {
            initial,
            target,
            obstacle,
        },
        cost,
    }
}

#[test]
fn dijkstra_equals_value_iteration_on_random_abstractions() {
    let mut feasible_somewhere = 0;
    for seed in 0..300 {
        let case = random_case(seed);
        let n_actions = case.abs.num_actions();
        let cost = |c: CellId, a: ActionId| case.cost[c.index() * n_actions + a.index()];
        let fast = worst_case_value(&case.abs, &case.spec, cost, SynthesisOptions::default());
        let slow = value_iteration(&case.abs, &case.spec, cost);
        assert_eq!(fast.value, slow.value, "seed {seed}");
        assert_eq!(
            fast.controller, slow.controller,
            "seed {seed}: tie-break differs"
        );
        let check = check_bellman(&case.abs, &case.spec, cost, &fast);
        assert_eq!(check.max_residual, 0.0, "seed {seed}");
        assert_eq!(check.decrease_violations, 0, "seed {seed}");
        // Early exit changes nothing about the guarantee.
        let early = worst_case_value(
            &case.abs,
            &case.spec,
            cost,
            SynthesisOptions { early_exit: true },
        );
        assert_eq!(early.guarantee(&case.spec), fast.guarantee(&case.spec));
        feasible_somewhere += usize::from(fast.domain_size() > case.spec.num_targets());
    }
    assert!(
        feasible_somewhere > 100,
        "the random cases must exercise the sweep"
    );
}

#[test]
fn stuttering_actions_are_never_used_and_the_worst_successor_counts() {
    // Cells 0..4, target 3. Cell 0: action 0 -> {0, 3} (stutters), action 1 -> {1, 2}.
    // Cell 1: action 0 -> {3}. Cell 2: action 0 -> {1}, action 1 -> {3}. Costs 1.
    let abs = Abstraction::from_counts(
        4,
        2,
        vec![0, 0],
        [2, 2, 1, 0, 1, 1, 0, 0],
        [0, 3, 1, 2, 3, 1, 3].map(CellId).to_vec(),
    );
    let spec = AbstractSpec {
        initial: vec![CellId(0)],
        target: vec![false, false, false, true],
        obstacle: vec![false; 4],
    };
    let cost_of = |_: CellId, _: ActionId| 1.0;
    let s = worst_case_value(&abs, &spec, cost_of, SynthesisOptions::default());
    assert_eq!(s.value, vec![2.0, 1.0, 1.0, 0.0]);
    assert_eq!(
        s.action(CellId(0)),
        Some(ActionId(1)),
        "the self-loop action is unusable"
    );
    assert_eq!(
        s.action(CellId(2)),
        Some(ActionId(1)),
        "equal offers pick the smaller id"
    );
    assert_eq!(s.guarantee(&spec), Some(2.0));
    // An obstacle among the successors makes an action unusable.
    let blocked = AbstractSpec {
        obstacle: vec![false, false, true, false],
        ..spec.clone()
    };
    let s = worst_case_value(&abs, &blocked, cost_of, SynthesisOptions::default());
    assert_eq!(
        s.guarantee(&blocked),
        None,
        "cell 0 has no usable action left"
    );
}
