//! The product of an abstraction with a formula's automaton, solved by the min-max sweep,
//! against value iteration of the same game written from its definition (the adversary
//! picks successors; the controller knows the set of automaton states the cells it read
//! allow), on small random abstractions and random labels.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::{BTreeSet, HashMap, HashSet};
use tempo::abstraction::{Abstraction, ActionId};
use tempo::grid::CellId;
use tempo::ltl::{CellLetters, Dfa, Formula, Letter};
use tempo::synthesis::product::Product;

fn random_abstraction(rng: &mut Xoshiro256PlusPlus, cells: usize, actions: usize) -> Abstraction {
    let mut counts = Vec::new();
    let mut successors = Vec::new();
    for _ in 0..cells * actions {
        // Some pairs unavailable, most with one to three successors.
        let n = if rng.random_range(0..6) == 0 {
            0
        } else {
            rng.random_range(1..=3)
        };
        let mut s: Vec<u32> = (0..n).map(|_| rng.random_range(0..cells as u32)).collect();
        s.sort_unstable();
        s.dedup();
        counts.push(s.len() as u32);
        successors.extend(s.into_iter().map(CellId));
    }
    Abstraction::from_counts(cells, actions, vec![0; actions], counts, successors)
}

/// What a run may know: the automaton states it may be in.
type Known = BTreeSet<usize>;

fn read(dfa: &Dfa, known: &Known, letters: CellLetters) -> Known {
    let mut out = Known::new();
    for &s in known {
        letters.each(|l| {
            out.insert(dfa.step(s, l));
        });
    }
    out
}

/// The game from its definition: states (cell, what the run knows) reachable from `starts`,
/// and the least fixed point of the worst-case Bellman operator on them, by iteration. A
/// state is won when every state it knows accepts, lost when one of them can no longer.
fn value_iteration(
    abs: &Abstraction,
    dfa: &Dfa,
    letters: &[CellLetters],
    cost: &dyn Fn(CellId, ActionId) -> f64,
    starts: &[CellId],
) -> HashMap<(u32, Known), f64> {
    let dead = dfa.dead();
    let won = |k: &Known| k.iter().all(|&s| dfa.accepting[s]);
    let lost = |k: &Known| k.iter().any(|&s| dead[s]);
    let mut states: Vec<(u32, Known)> = starts
        .iter()
        .map(|c| {
            (
                c.0,
                read(dfa, &Known::from([dfa.initial]), letters[c.index()]),
            )
        })
        .collect();
    let mut seen: HashSet<(u32, Known)> = states.iter().cloned().collect();
    let mut k = 0;
    while k < states.len() {
        let (c, known) = states[k].clone();
        if !won(&known) && !lost(&known) {
            for a in 0..abs.num_actions() as u32 {
                for q in abs.successors(CellId(c), ActionId(a)).iter() {
                    let next = (q.0, read(dfa, &known, letters[q.index()]));
                    if seen.insert(next.clone()) {
                        states.push(next);
                    }
                }
            }
        }
        k += 1;
    }
    let mut v: HashMap<(u32, Known), f64> = states
        .iter()
        .map(|s| (s.clone(), if won(&s.1) { 0.0 } else { f64::INFINITY }))
        .collect();
    loop {
        let mut changed = false;
        for (c, known) in &states {
            if won(known) || lost(known) {
                continue;
            }
            let mut best = f64::INFINITY;
            for a in 0..abs.num_actions() as u32 {
                let succ = abs.successors(CellId(*c), ActionId(a));
                if succ.is_empty() {
                    continue;
                }
                let worst = succ
                    .iter()
                    .map(|q| v[&(q.0, read(dfa, known, letters[q.index()]))])
                    .fold(0.0, f64::max);
                best = best.min(cost(CellId(*c), ActionId(a)) + worst);
            }
            let old = v.get_mut(&(*c, known.clone())).unwrap();
            if best < *old {
                *old = best;
                changed = true;
            }
        }
        if !changed {
            return v;
        }
    }
}

fn known_of(mask: u64) -> Known {
    (0..64).filter(|s| mask & (1 << s) != 0).collect()
}

#[test]
fn the_product_sweep_equals_value_iteration_of_the_game() {
    let names = ["a", "b", "wall"].map(String::from);
    let formulas = [
        "G(!wall) & F(a & F(b))",
        "F a & F b",
        "!a U b",
        "F(a & X b) | F(b & X(F a))",
        "G(!wall) & (a | X X b)",
    ];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x9e0d);
    let (mut finite, mut ambiguous) = (0, 0);
    for text in formulas {
        let dfa = Dfa::of(&Formula::parse(text, &names).unwrap(), 3);
        for _ in 0..40 {
            let (cells, actions) = (rng.random_range(2..8), rng.random_range(1..4));
            let abs = random_abstraction(&mut rng, cells, actions);
            let letters: Vec<CellLetters> = (0..cells)
                .map(|_| {
                    let must: Letter = rng.random_range(0..8);
                    // Now and then a region the cell lies across.
                    let may = if rng.random_range(0..4) == 0 {
                        rng.random_range(0..8) & !must
                    } else {
                        0
                    };
                    CellLetters { must, may }
                })
                .collect();
            let weights: Vec<f64> = (0..cells * actions)
                .map(|_| rng.random_range(1..5) as f64)
                .collect();
            let cost = |c: CellId, a: ActionId| weights[c.index() * actions + a.index()];
            let initial = vec![CellId(0), CellId(1)];
            let product = Product::new(&abs, &dfa, &letters, &initial).unwrap();
            let solution = product.solve(cost);
            let want = value_iteration(&abs, &dfa, &letters, &cost, &initial);
            let n = product.sets.len() as u32;
            // Every state of the game has the product's value.
            for ((c, known), v) in &want {
                let j = product
                    .sets
                    .iter()
                    .position(|m| known_of(*m) == *known)
                    .expect("the product has the game's set");
                let p = CellId(*c * n + j as u32);
                assert_eq!(solution.value(p), *v, "{text}: cell {c}, {known:?}");
                finite += usize::from(v.is_finite() && *v > 0.0);
                ambiguous += usize::from(v.is_finite() && known.len() > 1);
                // The controller attains the value: its action's worst case is the value.
                if let Some(a) = solution.action(p) {
                    let worst = abs
                        .successors(CellId(*c), a)
                        .iter()
                        .map(|q| want[&(q.0, read(&dfa, known, letters[q.index()]))])
                        .fold(0.0, f64::max);
                    assert_eq!(cost(CellId(*c), a) + worst, *v, "{text}");
                }
            }
            // The product starts where the game does.
            for &c in &initial {
                let j = product
                    .next_set(product.start_set(), letters[c.index()])
                    .unwrap();
                assert!(product.spec.initial.contains(&product.state(c, j)));
            }
        }
    }
    assert!(finite > 100, "finite positive values: {finite}");
    assert!(
        ambiguous > 0,
        "some won states know more than one automaton state"
    );
}

/// A corridor of cells 0 - 1 - 2 - 3 with `a` at 3 and `b` at 0: "visit a, then b" must go
/// out and back, 6 steps of cost 1 from cell 0; a wall at 2 under `G(!wall)` makes it
/// infeasible, and an ambiguous wall (the cell lies across it) too: the adversary reads it.
#[test]
fn visiting_in_order_goes_out_and_back_and_a_wall_on_the_way_forbids_it() {
    let names = ["a", "b", "wall"].map(String::from);
    let dfa = Dfa::of(
        &Formula::parse("G(!wall) & F(a & F(b))", &names).unwrap(),
        3,
    );
    // Actions: 0 = left, 1 = right (clamped at the ends).
    let mut counts = Vec::new();
    let mut successors = Vec::new();
    for c in 0..4u32 {
        for to in [c.saturating_sub(1), (c + 1).min(3)] {
            counts.push(1);
            successors.push(CellId(to));
        }
    }
    let abs = Abstraction::from_counts(4, 2, vec![0, 0], counts, successors);
    let letters = |wall: CellLetters| {
        vec![
            CellLetters { must: 2, may: 0 },
            CellLetters::default(),
            wall,
            CellLetters { must: 1, may: 0 },
        ]
    };
    let value_from_0 = |l: &[CellLetters]| {
        let p = Product::new(&abs, &dfa, l, &[CellId(0)]).unwrap();
        let v = p.solve(|_, _| 1.0);
        p.spec
            .initial
            .iter()
            .map(|s| v.value(*s))
            .fold(0.0, f64::max)
    };
    assert_eq!(value_from_0(&letters(CellLetters::default())), 6.0);
    assert_eq!(
        value_from_0(&letters(CellLetters { must: 4, may: 0 })),
        f64::INFINITY
    );
    assert_eq!(
        value_from_0(&letters(CellLetters { must: 0, may: 4 })),
        f64::INFINITY
    );
}
