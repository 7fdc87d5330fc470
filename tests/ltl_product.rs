//! The product of an abstraction with a formula's automaton, solved by the min-max sweep,
//! against value iteration of the same game written from its definition (the adversary
//! picks successors and, where a cell is ambiguous, the letter it reads), on small random
//! abstractions and random labels.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::abstraction::{Abstraction, ActionId};
use tempo::grid::CellId;
use tempo::ltl::{Dfa, Formula, Letter};
use tempo::synthesis::product::{CellLetters, Product, product_state};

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

/// The least fixed point of the worst-case Bellman operator on the game, by iteration.
fn value_iteration(
    abs: &Abstraction,
    dfa: &Dfa,
    letters: &[CellLetters],
    cost: &dyn Fn(CellId, ActionId) -> f64,
) -> Vec<f64> {
    let (cells, states) = (abs.num_cells(), dfa.states());
    let dead = dfa.dead();
    let mut v = vec![f64::INFINITY; cells * states];
    for c in 0..cells {
        for s in 0..states {
            if dfa.accepting[s] {
                v[c * states + s] = 0.0;
            }
        }
    }
    loop {
        let mut next = v.clone();
        for c in 0..cells {
            for s in (0..states).filter(|&s| !dfa.accepting[s] && !dead[s]) {
                let mut best = f64::INFINITY;
                for a in 0..abs.num_actions() as u32 {
                    let succ = abs.successors(CellId(c as u32), ActionId(a));
                    if succ.is_empty() {
                        continue;
                    }
                    let mut worst = 0.0f64;
                    for q in succ.iter() {
                        letters[q.index()].each(|l| {
                            worst = worst.max(v[q.index() * states + dfa.step(s, l)]);
                        });
                    }
                    best = best.min(cost(CellId(c as u32), ActionId(a)) + worst);
                }
                next[c * states + s] = best;
            }
        }
        if next == v {
            return v;
        }
        v = next;
    }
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
    let mut finite = 0;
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
            let initial = vec![CellId(0)];
            let product = Product::new(&abs, &dfa, &letters, &initial);
            let solution = product.solve(cost);
            let want = value_iteration(&abs, &dfa, &letters, &cost);
            assert_eq!(solution.value, want, "{text}");
            finite += want.iter().filter(|v| v.is_finite() && **v > 0.0).count();
            // The controller attains the value: its action's worst case is the value.
            for c in 0..cells {
                for s in 0..dfa.states() {
                    let p = product_state(CellId(c as u32), s, &dfa);
                    if let Some(a) = solution.action(p) {
                        let mut worst = 0.0f64;
                        for q in abs.successors(CellId(c as u32), a).iter() {
                            letters[q.index()].each(|l| {
                                worst = worst.max(want[q.index() * dfa.states() + dfa.step(s, l)])
                            });
                        }
                        assert_eq!(cost(CellId(c as u32), a) + worst, want[p.index()], "{text}");
                    }
                }
            }
            // The start states are those of cell 0's letters.
            let starts = product.start_states(CellId(0));
            assert!(
                starts
                    .iter()
                    .all(|&s| product
                        .spec
                        .initial
                        .contains(&product_state(CellId(0), s, &dfa)))
            );
        }
    }
    assert!(
        finite > 100,
        "the games have finite positive values ({finite})"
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
        let p = Product::new(&abs, &dfa, l, &[CellId(0)]);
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
