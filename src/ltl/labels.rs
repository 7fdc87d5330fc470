//! The named regions a formula speaks of, and what a cell and a point read of them.
//!
//! A point reads a region exactly: in one of its boxes, with that box's `where` holding. A
//! cell (grown by the measurement error, since the true state is within it of the cell the
//! controller reads) reads a region as holding when the grown cell lies inside one of its
//! boxes with the inequalities proved over it, as failing when it meets none of the boxes
//! where the inequalities may hold, and as either otherwise: the tests a target and an
//! obstacle get ([`crate::spec::region_cells`]).

use super::{CellLetters, Dfa, Formula, Letter};
use crate::geometry::Hyperbox;
use crate::grid::Grid;
use crate::spec::{Condition, region_cells};

/// A named region: a union of boxes, each cut down by its own inequalities.
#[derive(Clone, Debug, PartialEq)]
pub struct Region<const N: usize> {
    pub name: String,
    pub boxes: Vec<Hyperbox<N>>,
    pub conditions: Vec<Condition>,
}

impl<const N: usize> Region<N> {
    /// Whether the point `x` lies in the region.
    pub fn contains(&self, x: &[f64; N]) -> bool {
        self.boxes
            .iter()
            .zip(&self.conditions)
            .any(|(b, c)| b.contains_point(x) && c.as_ref().is_none_or(|c| c.hold_at(x)))
    }
}

/// A co-safe specification: the formula as written, its minimal automaton, and the regions
/// its atoms name (atom `k` is `regions[k]`).
#[derive(Clone, Debug, PartialEq)]
pub struct LtlSpec<const N: usize> {
    pub formula: String,
    pub dfa: Dfa,
    pub regions: Vec<Region<N>>,
    /// The atoms under `G !`: regions no trajectory may enter.
    pub avoided: Letter,
}

impl<const N: usize> LtlSpec<N> {
    /// The specification of `formula` (parsed over the regions' names) on `regions`.
    pub fn new(formula: &str, parsed: &Formula, regions: Vec<Region<N>>) -> Self {
        Self {
            formula: formula.to_string(),
            dfa: Dfa::of(parsed, regions.len()),
            avoided: parsed.avoided(),
            regions,
        }
    }

    /// The specification of an automaton given as a table (described by `description`),
    /// with the regions of `avoided` never to be entered.
    pub fn of_automaton(
        description: &str,
        dfa: Dfa,
        regions: Vec<Region<N>>,
        avoided: Letter,
    ) -> Self {
        Self {
            formula: description.to_string(),
            dfa,
            regions,
            avoided,
        }
    }

    /// The letter the point `x` reads: the regions it lies in.
    pub fn letter_at(&self, x: &[f64; N]) -> Letter {
        self.regions
            .iter()
            .enumerate()
            .filter(|(_, r)| r.contains(x))
            .fold(0, |l, (k, _)| l | 1 << k)
    }

    /// What each cell of `grid` reads under a measurement error `z`, with every test exact
    /// for a validated row.
    pub fn cell_letters(&self, grid: &Grid<N>, z: &[f64; N], exact: bool) -> Vec<CellLetters> {
        let mut letters = vec![CellLetters::default(); grid.num_cells()];
        for (k, region) in self.regions.iter().enumerate() {
            let cells = region_cells(grid, &region.boxes, &region.conditions, z, exact);
            for ((l, &inside), &meets) in letters.iter_mut().zip(&cells.inside).zip(&cells.meets) {
                if inside {
                    l.must |= 1 << k;
                } else if meets {
                    l.may |= 1 << k;
                }
            }
        }
        letters
    }

    /// The regions under `G !`, as boxes and their inequalities: obstacles at every instant.
    pub fn avoided_regions(&self) -> impl Iterator<Item = &Region<N>> {
        self.regions
            .iter()
            .enumerate()
            .filter(|(k, _)| self.avoided & (1 << k) != 0)
            .map(|(_, r)| r)
    }
}
