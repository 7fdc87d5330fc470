//! Co-safe temporal logic on an abstraction: the product of the abstraction with the
//! formula's automaton, solved worst-case optimally until acceptance.
//!
//! A product state `(q, s)` is a cell and the automaton's state after reading the letters of
//! the run's instants so far, this one included. A cell reads each region as holding (the
//! cell lies inside it), failing (disjoint from it) or either (across its boundary); where it
//! may read either, the adversary picks, so from `(q, s)` an action `a` leads to every
//! `(q', step(s, l))` with `q'` a successor and `l` a letter `q'` may read. The targets are
//! the accepting product states; states from which the automaton can no longer accept are
//! obstacles. The min-max sweep on this abstraction gives the worst-case cost of satisfying
//! the formula, and a controller with the automaton's state as its memory.

use super::{Solution, SynthesisOptions, worst_case_value};
use crate::abstraction::{Abstraction, ActionId};
use crate::grid::CellId;
use crate::ltl::{Dfa, Letter};
use crate::spec::AbstractSpec;

/// What a cell reads of the regions: the atoms that surely hold there, and those that may
/// hold or not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellLetters {
    pub must: Letter,
    pub may: Letter,
}

impl CellLetters {
    /// Every letter an instant in the cell may read: `must` with any subset of `may`.
    pub fn each(self, mut f: impl FnMut(Letter)) {
        let mut sub = self.may;
        loop {
            f(self.must | sub);
            if sub == 0 {
                break;
            }
            sub = (sub - 1) & self.may;
        }
    }
}

/// The product of an abstraction and an automaton, and its specification.
pub struct Product<'a> {
    pub abstraction: Abstraction,
    pub spec: AbstractSpec,
    dfa: &'a Dfa,
    letters: &'a [CellLetters],
}

/// The product state of cell `cell` with automaton state `s`.
pub fn product_state(cell: CellId, s: usize, dfa: &Dfa) -> CellId {
    CellId(cell.0 * dfa.states() as u32 + s as u32)
}

impl<'a> Product<'a> {
    /// The product of `abs` and `dfa` with the cells' `letters`, from the `initial` cells.
    pub fn new(
        abs: &Abstraction,
        dfa: &'a Dfa,
        letters: &'a [CellLetters],
        initial: &[CellId],
    ) -> Self {
        let (cells, actions, states) = (abs.num_cells(), abs.num_actions(), dfa.states());
        let dead = dfa.dead();
        let mut counts = Vec::with_capacity(cells * states * actions);
        let mut successors = Vec::new();
        let mut reached = vec![false; states];
        for cell in 0..cells {
            for s in 0..states {
                for a in 0..actions {
                    let before = successors.len();
                    // An accepting or failed state is not left: its pairs have no successor.
                    if !dfa.accepting[s] && !dead[s] {
                        for next in abs
                            .successors(CellId(cell as u32), ActionId(a as u32))
                            .iter()
                        {
                            reached.fill(false);
                            letters[next.index()].each(|l| reached[dfa.step(s, l)] = true);
                            for (t, _) in reached.iter().enumerate().filter(|(_, r)| **r) {
                                successors.push(product_state(next, t, dfa));
                            }
                        }
                    }
                    counts.push((successors.len() - before) as u32);
                }
            }
        }
        let timesteps = (0..actions)
            .map(|a| abs.timestep_of(ActionId(a as u32)))
            .collect();
        let abstraction =
            Abstraction::from_counts(cells * states, actions, timesteps, counts, successors);
        let state_of = |p: usize| p % states;
        let mut starts = Vec::new();
        for &c in initial {
            letters[c.index()]
                .each(|l| starts.push(product_state(c, dfa.step(dfa.initial, l), dfa)));
        }
        starts.sort_unstable();
        starts.dedup();
        let spec = AbstractSpec {
            initial: starts,
            target: (0..cells * states)
                .map(|p| dfa.accepting[state_of(p)])
                .collect(),
            obstacle: (0..cells * states).map(|p| dead[state_of(p)]).collect(),
        };
        Self {
            abstraction,
            spec,
            dfa,
            letters,
        }
    }

    /// The worst-case value and controller on the product, at cost `cost(cell, action)`.
    pub fn solve(&self, cost: impl Fn(CellId, ActionId) -> f64) -> Solution {
        let states = self.dfa.states() as u32;
        worst_case_value(
            &self.abstraction,
            &self.spec,
            |p, a| cost(CellId(p.0 / states), a),
            SynthesisOptions::default(),
        )
    }

    /// The automaton states a run may be in when it starts in `cell`.
    pub fn start_states(&self, cell: CellId) -> Vec<usize> {
        let mut out = Vec::new();
        self.letters[cell.index()].each(|l| out.push(self.dfa.step(self.dfa.initial, l)));
        out.sort_unstable();
        out.dedup();
        out
    }
}
