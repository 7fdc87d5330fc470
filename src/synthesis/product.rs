//! Co-safe temporal logic on an abstraction: the product of the abstraction with the
//! formula's automaton, solved worst-case optimally until acceptance.
//!
//! A cell reads each region as holding (the cell, grown by the measurement error, lies
//! inside it), failing (disjoint from it) or either (across its boundary). Where it reads
//! either, the true letter is not something the controller can observe, so its memory is
//! what it *knows*: the set of automaton states the run may be in, given the cells it has
//! read. A product state is a cell and such a set, after reading that cell; an action leads,
//! for each successor cell `q'`, to `q'` and the set of every state a letter `q'` may read
//! leads to from the set. The adversary picks the successor cell; the set follows from it.
//! A set of accepting states only is a target (whatever the true letters, the formula
//! holds), and a set holding a state that can no longer accept is an obstacle (the true
//! run may have failed for good). The min-max sweep then gives the worst-case cost of
//! satisfying the formula, and a controller whose memory is the set.

use super::{
    Solution, SynthesisOptions, worst_case_value_restricted, worst_case_value_with_progress,
};
use crate::abstraction::{Abstraction, ActionId, Progress};
use crate::grid::CellId;
use crate::ltl::{CellLetters, Dfa};
use crate::spec::AbstractSpec;
use std::collections::HashMap;

/// A set of automaton states, bit `s` for state `s`.
pub type Knowledge = u64;

/// Most automaton states a product tracks sets of.
pub const MAX_DFA_STATES: usize = 64;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProductError {
    #[error(
        "the formula's automaton has {0} states; the product tracks sets of at most \
         {MAX_DFA_STATES}"
    )]
    TooManyStates(usize),
}

/// The product of an abstraction and an automaton, and its specification.
pub struct Product {
    pub abstraction: Abstraction,
    pub spec: AbstractSpec,
    /// The sets that occur, by index: product state `cell * sets.len() + index`.
    pub sets: Vec<Knowledge>,
    /// The set after reading a cell's letters, from each set.
    after: HashMap<(usize, CellLetters), usize>,
}

/// The index of the set before any cell is read: the automaton's initial state alone, the
/// first set the closure lists.
const START_SET: usize = 0;

/// The distinct letter sets among the cells': the kinds of cell a set is read under.
fn letter_kinds(letters: &[CellLetters]) -> Vec<CellLetters> {
    let mut kinds = letters.to_vec();
    kinds.sort_unstable_by_key(|l| (l.must, l.may));
    kinds.dedup();
    kinds
}

/// Whether `set` holds accepting states only: whatever the true letters were, the formula
/// holds (a target of the product).
fn accepted(dfa: &Dfa, set: Knowledge) -> bool {
    set != 0 && (0..dfa.states()).all(|s| set & (1 << s) == 0 || dfa.accepting[s])
}

/// The value and controller of a run that starts in each cell: at the cell and the set its
/// first reading gives, on a `solution` over product states with `n_sets` sets.
fn from_start(
    after: &HashMap<(usize, CellLetters), usize>,
    n_sets: usize,
    letters: &[CellLetters],
    solution: &Solution,
) -> Solution {
    let (value, controller) = letters
        .iter()
        .enumerate()
        .map(|(c, l)| {
            let p = c * n_sets + after[&(START_SET, *l)];
            (solution.value[p], solution.controller[p])
        })
        .unzip();
    Solution { value, controller }
}

/// Every state a letter of `letters` leads to from a state of `set`.
fn read(dfa: &Dfa, set: Knowledge, letters: CellLetters) -> Knowledge {
    let mut out = 0;
    for s in (0..dfa.states()).filter(|s| set & (1 << s) != 0) {
        letters.each(|l| out |= 1 << dfa.step(s, l));
    }
    out
}

impl Product {
    /// The product of `abs` and `dfa` with the cells' `letters`, from the `initial` cells.
    pub fn new(
        abs: &Abstraction,
        dfa: &Dfa,
        letters: &[CellLetters],
        initial: &[CellId],
    ) -> Result<Self, ProductError> {
        if dfa.states() > MAX_DFA_STATES {
            return Err(ProductError::TooManyStates(dfa.states()));
        }
        let (cells, actions) = (abs.num_cells(), abs.num_actions());
        // The sets that occur: closed under reading each kind of cell.
        let kinds = letter_kinds(letters);
        let mut sets: Vec<Knowledge> = vec![1 << dfa.initial];
        let mut index: HashMap<Knowledge, usize> = HashMap::from([(1 << dfa.initial, 0)]);
        let mut after = HashMap::new();
        let mut k = 0;
        while k < sets.len() {
            for &kind in &kinds {
                let next = read(dfa, sets[k], kind);
                let n = sets.len();
                let j = *index.entry(next).or_insert_with(|| {
                    sets.push(next);
                    n
                });
                after.insert((k, kind), j);
            }
            k += 1;
        }
        let dead = dfa.dead();
        let dead_set: Knowledge = (0..dfa.states())
            .filter(|&s| dead[s])
            .fold(0, |m, s| m | 1 << s);
        let is_target = |set: Knowledge| accepted(dfa, set);
        let is_obstacle = |set: Knowledge| set & dead_set != 0;
        let n_sets = sets.len();
        let mut counts = Vec::with_capacity(cells * n_sets * actions);
        let mut successors = Vec::new();
        for cell in 0..cells {
            for (j, &set) in sets.iter().enumerate() {
                for a in 0..actions {
                    let before = successors.len();
                    // A finished run (accepted, or failed for good) is not continued.
                    if !is_target(set) && !is_obstacle(set) {
                        let succ = abs.successors(CellId(cell as u32), ActionId(a as u32));
                        for next in succ.iter() {
                            let to = after[&(j, letters[next.index()])];
                            successors.push(CellId((next.index() * n_sets + to) as u32));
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
            Abstraction::from_counts(cells * n_sets, actions, timesteps, counts, successors);
        let mut starts: Vec<CellId> = initial
            .iter()
            .map(|&c| CellId((c.index() * n_sets + after[&(START_SET, letters[c.index()])]) as u32))
            .collect();
        starts.sort_unstable();
        starts.dedup();
        let spec = AbstractSpec {
            initial: starts,
            target: (0..cells * n_sets)
                .map(|p| is_target(sets[p % n_sets]))
                .collect(),
            obstacle: (0..cells * n_sets)
                .map(|p| is_obstacle(sets[p % n_sets]))
                .collect(),
        };
        Ok(Self {
            abstraction,
            spec,
            sets,
            after,
        })
    }

    /// The product state of `cell` with the set of index `set`.
    pub fn state(&self, cell: CellId, set: usize) -> CellId {
        CellId((cell.index() * self.sets.len() + set) as u32)
    }

    /// The index of the set a run knows after reading a cell with `letters` from the set of
    /// index `set` (from [`Product::start_set`] for the first cell).
    pub fn next_set(&self, set: usize, letters: CellLetters) -> Option<usize> {
        self.after.get(&(set, letters)).copied()
    }

    /// The index of the set before any cell is read.
    pub fn start_set(&self) -> usize {
        START_SET
    }

    /// The worst-case value and controller on the product, at cost `cost(cell, action)`.
    pub fn solve(&self, cost: impl Fn(CellId, ActionId) -> f64) -> Solution {
        self.solve_with_progress(cost, &|_| {})
    }

    /// [`Product::solve`], reporting settled product states to `progress`.
    pub fn solve_with_progress(
        &self,
        cost: impl Fn(CellId, ActionId) -> f64,
        progress: Progress<'_>,
    ) -> Solution {
        let n = self.sets.len() as u32;
        worst_case_value_with_progress(
            &self.abstraction,
            &self.spec,
            |p, a| cost(CellId(p.0 / n), a),
            SynthesisOptions::default(),
            progress,
        )
    }

    /// [`Product::solve`] with only the actions `allowed` (a timestep search's set).
    pub fn solve_restricted(
        &self,
        cost: impl Fn(CellId, ActionId) -> f64,
        allowed: impl Fn(ActionId) -> bool + Sync,
    ) -> Solution {
        let n = self.sets.len() as u32;
        worst_case_value_restricted(
            &self.abstraction,
            &self.spec,
            |p, a| cost(CellId(p.0 / n), a),
            |_, a| allowed(a),
            SynthesisOptions::default(),
        )
    }

    /// [`MemoryController::from_start`] of a `solution` on this product, for cells that
    /// read `letters`.
    pub fn from_start(&self, solution: &Solution, letters: &[CellLetters]) -> Solution {
        from_start(&self.after, self.sets.len(), letters, solution)
    }

    /// The controller with memory that `solution` (of [`Product::solve`]) gives, for cells
    /// that read `letters`; the product's transitions are not kept.
    pub fn into_controller(
        self,
        solution: Solution,
        letters: Vec<CellLetters>,
    ) -> MemoryController {
        MemoryController {
            sets: self.sets,
            after: self.after,
            letters,
            product: solution,
        }
    }
}

/// A controller whose memory is the set of automaton states a run may be in: it reads the
/// cell, updates the set, and takes the product controller's action at the pair.
#[derive(Clone, Debug)]
pub struct MemoryController {
    /// The sets that occur, by index.
    pub sets: Vec<Knowledge>,
    after: HashMap<(usize, CellLetters), usize>,
    /// What each cell reads of the regions.
    pub letters: Vec<CellLetters>,
    /// The value and controller over product states `cell * sets.len() + set`.
    pub product: Solution,
}

impl MemoryController {
    /// A controller with memory from its parts as a file stores them: the automaton, the
    /// sets (the first the initial state alone), each cell's letters, and the value and
    /// controller over product states (every action a file lists; accepted sets, which have
    /// none, get the value 0 they have on the product). Refused where the sets are not
    /// closed under reading the cells.
    pub fn from_parts(
        dfa: &Dfa,
        sets: Vec<Knowledge>,
        letters: Vec<CellLetters>,
        mut product: Solution,
    ) -> Result<Self, String> {
        if sets.first() != Some(&(1 << dfa.initial)) {
            return Err("the first set is not the automaton's initial state alone".into());
        }
        if product.value.len() != letters.len() * sets.len() {
            return Err(format!(
                "{} product states for {} cells and {} sets",
                product.value.len(),
                letters.len(),
                sets.len()
            ));
        }
        let index: HashMap<Knowledge, usize> =
            sets.iter().enumerate().map(|(k, &s)| (s, k)).collect();
        let kinds = letter_kinds(&letters);
        let mut after = HashMap::new();
        for (k, &set) in sets.iter().enumerate() {
            if accepted(dfa, set) {
                for c in 0..letters.len() {
                    product.value[c * sets.len() + k] = 0.0;
                }
            }
            for &kind in &kinds {
                let next = read(dfa, set, kind);
                let j = index.get(&next).ok_or_else(|| {
                    format!("reading a cell from set {k} gives a set that is not listed")
                })?;
                after.insert((k, kind), *j);
            }
        }
        Ok(Self {
            sets,
            after,
            letters,
            product,
        })
    }

    /// The index of the set a run knows after reading `cell`, from the set of index `set`
    /// (`None`: before any cell).
    pub fn read(&self, set: Option<usize>, cell: CellId) -> usize {
        self.after[&(set.unwrap_or(START_SET), self.letters[cell.index()])]
    }

    fn state(&self, cell: CellId, set: usize) -> usize {
        cell.index() * self.sets.len() + set
    }

    /// The action at `cell` with the set of index `set`.
    pub fn action(&self, cell: CellId, set: usize) -> Option<ActionId> {
        self.product.controller[self.state(cell, set)]
    }

    /// The worst-case cost to acceptance from `cell` with the set of index `set`.
    pub fn value(&self, cell: CellId, set: usize) -> f64 {
        self.product.value[self.state(cell, set)]
    }

    /// Whether the automaton state `q` is in the set of index `set`.
    pub fn knows(&self, set: usize, q: usize) -> bool {
        self.sets[set] & (1 << q) != 0
    }

    /// The value and controller of a run that starts in each cell: at the cell and the set
    /// its first reading gives. This is what a row reports of the product (its domain, its
    /// guarantee from I, the value over the plane).
    pub fn from_start(&self) -> Solution {
        from_start(&self.after, self.sets.len(), &self.letters, &self.product)
    }
}
