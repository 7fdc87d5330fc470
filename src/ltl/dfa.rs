//! A co-safe formula as a minimal deterministic automaton over letters, by formula
//! progression.
//!
//! After a run has read some letters, what it still owes is a boolean combination of
//! *obligations on the next instant*: `X f` (the instant must exist, and satisfy `f`) and
//! `WX f` (if it exists, it satisfies `f`), each `f` a subformula. Reading a letter turns each
//! obligation into a new combination; the word is accepted when what it owes holds with no
//! instant left (every `WX` does, no `X` does). Negation reaches atoms only, so the
//! combinations are monotone in the obligations, and a monotone boolean function has one
//! normal form: the antichain of its minimal sets (disjunctive normal form with absorption).
//! States are these normal forms; states that differ in form but not in the words they
//! accept are then merged by partition refinement, which leaves the minimal automaton.

use super::formula::{Formula, Letter};
use std::collections::{BTreeSet, HashMap};

/// An obligation on the next instant: a subformula by index, strong (`X`) or weak (`WX`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
struct Obligation {
    formula: usize,
    strong: bool,
}

/// A monotone combination of obligations: the antichain of its minimal sets. `[]` is false,
/// `[[]]` is true.
type Owed = BTreeSet<BTreeSet<Obligation>>;

fn truth(b: bool) -> Owed {
    if b {
        BTreeSet::from([BTreeSet::new()])
    } else {
        BTreeSet::new()
    }
}

/// Removes every set that holds another (absorption).
fn minimal(sets: Owed) -> Owed {
    let all: Vec<&BTreeSet<Obligation>> = sets.iter().collect();
    sets.iter()
        .filter(|s| !all.iter().any(|t| t != s && t.is_subset(s)))
        .cloned()
        .collect()
}

fn or(a: Owed, b: Owed) -> Owed {
    minimal(a.into_iter().chain(b).collect())
}

fn and(a: &Owed, b: &Owed) -> Owed {
    let mut out = Owed::new();
    for x in a {
        for y in b {
            out.insert(x.union(y).copied().collect());
        }
    }
    minimal(out)
}

/// The subformulas obligations refer to, each once.
#[derive(Default)]
struct Closure {
    formulas: Vec<Formula>,
    index: HashMap<Formula, usize>,
}

impl Closure {
    fn obligation(&mut self, f: &Formula, strong: bool) -> Owed {
        let formula = match self.index.get(f) {
            Some(&k) => k,
            None => {
                self.formulas.push(f.clone());
                self.index.insert(f.clone(), self.formulas.len() - 1);
                self.formulas.len() - 1
            }
        };
        BTreeSet::from([BTreeSet::from([Obligation { formula, strong }])])
    }

    /// What `f`, due at the instant that reads `letter`, leaves owed on the next one.
    fn progress(&mut self, f: &Formula, letter: Letter) -> Owed {
        match f {
            Formula::True => truth(true),
            Formula::False => truth(false),
            Formula::Atom(k) => truth(letter & (1 << k) != 0),
            Formula::NotAtom(k) => truth(letter & (1 << k) == 0),
            Formula::And(a, b) => {
                let a = self.progress(a, letter);
                let b = self.progress(b, letter);
                and(&a, &b)
            }
            Formula::Or(a, b) => {
                let a = self.progress(a, letter);
                let b = self.progress(b, letter);
                or(a, b)
            }
            Formula::Next(a) => self.obligation(a, true),
            Formula::Eventually(a) => {
                let now = self.progress(a, letter);
                or(now, self.obligation(f, true))
            }
            Formula::Until(a, b) => {
                let done = self.progress(b, letter);
                let hold = self.progress(a, letter);
                let later = self.obligation(f, true);
                or(done, and(&hold, &later))
            }
            Formula::AlwaysNot(k) => {
                let now = truth(letter & (1 << k) == 0);
                and(&now, &self.obligation(f, false))
            }
        }
    }

    /// What `owed` leaves after one more letter.
    fn step(&mut self, owed: &Owed, letter: Letter) -> Owed {
        let mut out = truth(false);
        for set in owed {
            let mut term = truth(true);
            for o in set {
                let f = self.formulas[o.formula].clone();
                term = and(&term, &self.progress(&f, letter));
            }
            out = or(out, term);
        }
        out
    }
}

/// Whether `owed` holds with no instant left: some set of weak obligations only.
fn done(owed: &Owed) -> bool {
    owed.iter().any(|s| s.iter().all(|o| !o.strong))
}

/// A deterministic automaton over the letters of `atoms` atoms.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dfa {
    pub atoms: usize,
    pub initial: usize,
    pub accepting: Vec<bool>,
    /// `next[q * letters + letter]`.
    next: Vec<usize>,
}

/// Most atoms a formula may name: the automaton has `2^atoms` letters.
pub const MAX_ATOMS: usize = 8;

impl Dfa {
    /// The minimal automaton of the words (nonempty, finite) that satisfy `f`, over `atoms`
    /// atoms (at most [`MAX_ATOMS`]).
    pub fn of(f: &Formula, atoms: usize) -> Self {
        assert!(atoms <= MAX_ATOMS, "at most {MAX_ATOMS} atoms");
        let letters = 1usize << atoms;
        let mut closure = Closure::default();
        let start = closure.obligation(f, true);
        let mut states = vec![start.clone()];
        let mut id: HashMap<Owed, usize> = HashMap::from([(start, 0)]);
        let mut next = Vec::new();
        let mut k = 0;
        while k < states.len() {
            let owed = states[k].clone();
            for letter in 0..letters {
                let to = closure.step(&owed, letter as Letter);
                let n = states.len();
                let target = *id.entry(to.clone()).or_insert_with(|| {
                    states.push(to);
                    n
                });
                next.push(target);
            }
            k += 1;
        }
        let raw = Dfa {
            atoms,
            initial: 0,
            accepting: states.iter().map(done).collect(),
            next,
        };
        raw.minimized()
    }

    pub fn states(&self) -> usize {
        self.accepting.len()
    }

    /// The automaton of a transition table: `next[q][letter]` for each state `q` and each
    /// of the `2^atoms` letters. Refused with the reason where the table is not one.
    pub fn from_table(
        atoms: usize,
        initial: usize,
        accepting: Vec<bool>,
        next: &[Vec<usize>],
    ) -> Result<Self, String> {
        if atoms > MAX_ATOMS {
            return Err(format!("{atoms} atoms: at most {MAX_ATOMS}"));
        }
        let (states, letters) = (accepting.len(), 1usize << atoms);
        if states == 0 || initial >= states {
            return Err(format!(
                "the initial state {initial} is not one of {states} states"
            ));
        }
        if next.len() != states {
            return Err(format!(
                "{} rows of transitions for {states} states",
                next.len()
            ));
        }
        for (q, row) in next.iter().enumerate() {
            if row.len() != letters {
                return Err(format!(
                    "state {q} has {} transitions, expected one per letter ({letters})",
                    row.len()
                ));
            }
            if let Some(&t) = row.iter().find(|&&t| t >= states) {
                return Err(format!(
                    "state {q} leads to {t}, not one of {states} states"
                ));
            }
        }
        Ok(Dfa {
            atoms,
            initial,
            accepting,
            next: next.concat(),
        })
    }

    /// The transition table: `table()[q][letter]`.
    pub fn table(&self) -> Vec<Vec<usize>> {
        self.next
            .chunks(self.letters())
            .map(<[usize]>::to_vec)
            .collect()
    }

    pub fn letters(&self) -> usize {
        1 << self.atoms
    }

    pub fn step(&self, q: usize, letter: Letter) -> usize {
        self.next[q * self.letters() + letter as usize]
    }

    /// Whether the automaton accepts `word`.
    pub fn accepts(&self, word: &[Letter]) -> bool {
        let q = word.iter().fold(self.initial, |q, &l| self.step(q, l));
        self.accepting[q]
    }

    /// States from which no word reaches acceptance: a run there has failed for good.
    pub fn dead(&self) -> Vec<bool> {
        let n = self.states();
        let mut live = self.accepting.clone();
        let mut changed = true;
        while changed {
            changed = false;
            for q in 0..n {
                if !live[q] && (0..self.letters()).any(|l| live[self.step(q, l as Letter)]) {
                    live[q] = true;
                    changed = true;
                }
            }
        }
        live.iter().map(|l| !l).collect()
    }

    /// Moore's partition refinement: states split by acceptance, then by the blocks their
    /// letters lead to, until no block splits; each block becomes one state, in the order
    /// of the first state reached from the initial one.
    fn minimized(&self) -> Self {
        let (n, letters) = (self.states(), self.letters());
        let mut block: Vec<usize> = self.accepting.iter().map(|&a| usize::from(a)).collect();
        loop {
            let mut signature: HashMap<(usize, Vec<usize>), usize> = HashMap::new();
            let refined: Vec<usize> = (0..n)
                .map(|q| {
                    let to = (0..letters)
                        .map(|l| block[self.next[q * letters + l]])
                        .collect();
                    let fresh = signature.len();
                    *signature.entry((block[q], to)).or_insert(fresh)
                })
                .collect();
            let count = |b: &[usize]| b.iter().collect::<BTreeSet<_>>().len();
            let done = count(&refined) == count(&block);
            block = refined;
            if done {
                break;
            }
        }
        // Renumber blocks in breadth-first order from the initial state.
        let mut order: HashMap<usize, usize> = HashMap::new();
        let mut queue = vec![self.initial];
        order.insert(block[self.initial], 0);
        let mut representative = vec![self.initial];
        let mut k = 0;
        while k < queue.len() {
            let q = queue[k];
            for l in 0..letters {
                let t = self.next[q * letters + l];
                if let std::collections::hash_map::Entry::Vacant(e) = order.entry(block[t]) {
                    e.insert(representative.len());
                    representative.push(t);
                    queue.push(t);
                }
            }
            k += 1;
        }
        let next = representative
            .iter()
            .flat_map(|&q| (0..letters).map(move |l| (q, l)))
            .map(|(q, l)| order[&block[self.next[q * letters + l]]])
            .collect();
        Dfa {
            atoms: self.atoms,
            initial: 0,
            accepting: representative.iter().map(|&q| self.accepting[q]).collect(),
            next,
        }
    }
}
