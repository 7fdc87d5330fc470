//! A tighter growth bound over a box: each Jacobian entry's sup taken as the maximum of its
//! enclosures over a subdivision of the box, refined where the enclosure is loose.
//!
//! Interval evaluation over a box overestimates a range by an amount that shrinks with the
//! box's width (the dependency problem: `x / x` over `[1, 2]` encloses `[0.5, 2]`). The
//! maximum of sound enclosures over boxes that cover the box is a sound bound, so splitting
//! where the largest enclosure lies, and stopping when it comes within [`TOLERANCE`] of a
//! value the entry takes (at a box's centre, which no bound may be below), gives a bound
//! close to the true sup at a capped cost: at most [`BUDGET`] enclosures per entry, fewer for a long tape
//! ([`OPERATIONS`]).

use super::tape::IntervalTape;
use crate::interval::{Interval, IntervalError};
use std::collections::BinaryHeap;

/// Enclosures of the Jacobian one entry's refinement may compute, at most ...
pub const BUDGET: usize = 400;

/// ... and at most this many interval operations in all (a long tape gets fewer
/// enclosures, never fewer than [`MIN_BUDGET`]).
pub const OPERATIONS: usize = 1_000_000;

/// Enclosures an entry's refinement may compute however long its tape.
pub const MIN_BUDGET: usize = 16;

/// Relative gap between the bound and a value the entry takes at which refinement stops.
pub const TOLERANCE: f64 = 0.01;

/// What the growth bound takes of an entry's enclosure: its upper end on the diagonal
/// (`sup df_i/dx_i`), its magnitude off it (`sup |df_i/dx_j|`).
fn bound_of(r: &Interval, diagonal: bool) -> f64 {
    if diagonal { r.hi } else { r.mag() }
}

/// A half of a split box with its entry's bound.
type Half = (f64, Vec<Interval>);

/// A box of the subdivision with its entry's bound, ordered by that bound.
struct Piece {
    bound: f64,
    states: Vec<Interval>,
}

impl PartialEq for Piece {
    fn eq(&self, other: &Self) -> bool {
        self.bound.total_cmp(&other.bound).is_eq()
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Piece {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.bound.total_cmp(&other.bound)
    }
}

/// The growth bound over `x` at inputs `u` from one enclosure of each entry over the whole
/// box. `n` is the number of states; the tape's outputs are the Jacobian's entries row by
/// row. An entry whose enclosure fails is an error.
pub fn enclosure_bound(
    jacobian: &IntervalTape,
    n: usize,
    x: &[Interval],
    u: &[Interval],
) -> Result<Vec<Vec<f64>>, IntervalError> {
    let mut l = vec![vec![0.0; n]; n];
    for (k, r) in jacobian.enclose(x, u).into_iter().enumerate() {
        let (i, j) = (k / n, k % n);
        l[i][j] = bound_of(&r?, i == j);
    }
    Ok(l)
}

/// [`enclosure_bound`] with each entry refined by subdivision.
pub fn refined_growth_bound(
    jacobian: &IntervalTape,
    n: usize,
    x: &[Interval],
    u: &[Interval],
) -> Result<Vec<Vec<f64>>, IntervalError> {
    let mut l = enclosure_bound(jacobian, n, x, u)?;
    // One evaluation at the centre tells which entries are tight already (most are, over
    // the small boxes of local bounds): only the others are refined.
    let centre = jacobian.enclose(&centre_of(x), u);
    for (k, c) in centre.iter().enumerate() {
        let (i, j) = (k / n, k % n);
        let taken = c
            .as_ref()
            .map_or(f64::NEG_INFINITY, |c| bound_of(c, i == j));
        if !tight(l[i][j], taken) {
            l[i][j] = l[i][j].min(refine_entry(jacobian, k, i == j, x, u, l[i][j], taken));
        }
    }
    Ok(l)
}

/// The point box at the centre of `x`.
fn centre_of(x: &[Interval]) -> Vec<Interval> {
    x.iter()
        .map(|s| Interval::point(0.5 * s.lo + 0.5 * s.hi))
        .collect()
}

/// Whether a bound is within [`TOLERANCE`] of a value the entry takes.
fn tight(bound: f64, taken: f64) -> bool {
    bound <= taken + TOLERANCE * taken.abs()
}

/// The bound of entry `k` as the maximum over a subdivision of `x`, starting from its
/// bound `over_x` over the whole box and the value `taken` at its centre.
fn refine_entry(
    jacobian: &IntervalTape,
    k: usize,
    diagonal: bool,
    x: &[Interval],
    u: &[Interval],
    over_x: f64,
    mut taken: f64,
) -> f64 {
    let entry = |states: &[Interval]| -> Option<f64> {
        jacobian.enclose(states, u)[k]
            .as_ref()
            .ok()
            .map(|r| bound_of(r, diagonal))
    };
    let centre_value = |states: &[Interval]| entry(&centre_of(states)).unwrap_or(f64::NEG_INFINITY);
    let mut heap = BinaryHeap::from([Piece {
        bound: over_x,
        states: x.to_vec(),
    }]);
    let budget = (OPERATIONS / jacobian.len().max(1)).clamp(MIN_BUDGET, BUDGET);
    let mut spent = 1;
    while let Some(top) = heap.peek() {
        if tight(top.bound, taken) || spent + 2 * x.len() > budget {
            break;
        }
        let Piece { bound, states } = heap.pop().expect("peeked");
        // Split where it helps most: of the halvings along each dimension, the one whose
        // larger half has the smaller bound.
        let mut best: Option<(f64, [Half; 2])> = None;
        for d in 0..states.len() {
            let s = states[d];
            let mid = 0.5 * s.lo + 0.5 * s.hi;
            if !(s.lo < mid && mid < s.hi) {
                continue;
            }
            let mut halves = [states.clone(), states.clone()];
            halves[0][d] = Interval::new(s.lo, mid);
            halves[1][d] = Interval::new(mid, s.hi);
            spent += 2;
            // A half whose enclosure fails keeps its parent's bound (it is inside it).
            let [a, b] = halves.map(|h| (entry(&h).unwrap_or(bound).min(bound), h));
            let worst = a.0.max(b.0);
            if best.as_ref().is_none_or(|(w, _)| worst < *w) {
                best = Some((worst, [a, b]));
            }
        }
        let Some((_, halves)) = best else {
            // Too narrow to split: its bound stands.
            heap.push(Piece { bound, states });
            break;
        };
        for (b, h) in halves {
            taken = taken.max(centre_value(&h));
            heap.push(Piece {
                bound: b,
                states: h,
            });
        }
    }
    heap.peek().map_or(over_x, |p| p.bound.min(over_x))
}
