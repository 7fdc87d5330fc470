//! The automaton of a co-safe formula against the formula's own meaning: on random formulas
//! (depth up to 4, 3 atoms) it accepts exactly the words up to length 6 that a direct
//! evaluation of the formula accepts, and no two of its states accept the same words.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::ltl::{Dfa, Formula, Letter};

const ATOMS: usize = 3;

fn random_formula(rng: &mut Xoshiro256PlusPlus, depth: u32) -> Formula {
    let leaf = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..10) {
        0 => Formula::True,
        1 => Formula::False,
        2..=5 => Formula::Atom(rng.random_range(0..ATOMS)),
        _ => Formula::NotAtom(rng.random_range(0..ATOMS)),
    };
    if depth == 0 {
        return leaf(rng);
    }
    let sub = |rng: &mut Xoshiro256PlusPlus| Box::new(random_formula(rng, depth - 1));
    match rng.random_range(0..8) {
        0 => leaf(rng),
        1 => Formula::And(sub(rng), sub(rng)),
        2 => Formula::Or(sub(rng), sub(rng)),
        3 => Formula::Next(sub(rng)),
        4 => Formula::Eventually(sub(rng)),
        5 => Formula::Until(sub(rng), sub(rng)),
        6 => Formula::AlwaysNot(rng.random_range(0..ATOMS)),
        _ => Formula::And(
            Box::new(Formula::AlwaysNot(rng.random_range(0..ATOMS))),
            sub(rng),
        ),
    }
}

/// Calls `f` with every nonempty word up to `max_len` letters and the automaton's state
/// after it.
fn each_word(dfa: &Dfa, max_len: usize, f: &mut dyn FnMut(&[Letter], usize)) {
    fn walk(
        dfa: &Dfa,
        word: &mut Vec<Letter>,
        q: usize,
        max_len: usize,
        f: &mut dyn FnMut(&[Letter], usize),
    ) {
        if !word.is_empty() {
            f(word, q);
        }
        if word.len() == max_len {
            return;
        }
        for l in 0..dfa.letters() as Letter {
            word.push(l);
            walk(dfa, word, dfa.step(q, l), max_len, f);
            word.pop();
        }
    }
    walk(dfa, &mut Vec::new(), dfa.initial, max_len, f);
}

/// Whether states `p` and `q` accept different words (a pair reachable from them differs
/// in acceptance): breadth first over pairs, independent of how the automaton was minimized.
fn distinguishable(dfa: &Dfa, p: usize, q: usize) -> bool {
    let n = dfa.states();
    let mut seen = vec![false; n * n];
    let mut stack = vec![(p, q)];
    seen[p * n + q] = true;
    while let Some((a, b)) = stack.pop() {
        if dfa.accepting[a] != dfa.accepting[b] {
            return true;
        }
        for l in 0..dfa.letters() as Letter {
            let (x, y) = (dfa.step(a, l), dfa.step(b, l));
            if !seen[x * n + y] {
                seen[x * n + y] = true;
                stack.push((x, y));
            }
        }
    }
    false
}

fn check(f: &Formula, atoms: usize, max_len: usize) -> usize {
    let dfa = Dfa::of(f, atoms);
    assert!(
        !dfa.accepting[dfa.initial],
        "{f:?}: the empty word is accepted"
    );
    let mut words = 0;
    each_word(&dfa, max_len, &mut |word, q| {
        assert_eq!(
            dfa.accepting[q],
            f.accepts(word),
            "{f:?} on {word:?}: the automaton and the formula disagree"
        );
        words += 1;
    });
    assert!(words > 0);
    for p in 0..dfa.states() {
        for q in p + 1..dfa.states() {
            assert!(
                distinguishable(&dfa, p, q),
                "{f:?}: states {p} and {q} accept the same words"
            );
        }
    }
    dfa.states()
}

#[test]
fn random_formulas_have_exact_minimal_automata() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x17_1f);
    let mut largest = 0;
    for _ in 0..60 {
        let f = random_formula(&mut rng, 4);
        largest = largest.max(check(&f, ATOMS, 6));
    }
    // The test exercises automata with more than a couple of states.
    assert!(largest >= 4, "largest automaton {largest}");
}

#[test]
fn the_integrator_sequence_has_its_five_states() {
    let names = ["a", "b", "c", "wall"].map(String::from);
    let f = Formula::parse("G(!wall) & F(a & F(b & F(c)))", &names).unwrap();
    // Waiting for a, for b, for c; done; failed (a wall was met).
    assert_eq!(check(&f, 4, 5), 5);
    let dfa = Dfa::of(&f, 4);
    let dead = dfa.dead();
    assert_eq!(dead.iter().filter(|&&d| d).count(), 1, "one failed state");
    let wall: Letter = 8;
    assert!(
        dead[dfa.step(dfa.initial, wall)],
        "a wall at the start fails for good"
    );
}
