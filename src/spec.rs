//! Reach-avoid specifications `[I, F, O]`, concrete and abstract.

use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};

/// What the specification constrains between two sampling instants.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BetweenSamples {
    /// Nothing: obstacles and the state box are checked at sampling instants only (the
    /// paper's text). A trajectory may cross a wall between two samples.
    Ignore,
    /// No trajectory may meet an obstacle or leave the state box at any time in
    /// `[0, tau]` of any step.
    #[default]
    Avoid,
}

impl BetweenSamples {
    pub fn name(self) -> &'static str {
        match self {
            BetweenSamples::Ignore => "ignore",
            BetweenSamples::Avoid => "avoid",
        }
    }
}

/// A concrete reach-avoid specification: from every state of `initial`, reach a `target` box
/// without visiting an `obstacle` box (at sampling instants, or at every time: see
/// [`BetweenSamples`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReachAvoid<const N: usize> {
    pub initial: Hyperbox<N>,
    pub targets: Vec<Hyperbox<N>>,
    pub obstacles: Vec<Hyperbox<N>>,
}

impl<const N: usize> ReachAvoid<N> {
    /// Where trajectories must stay under [`BetweenSamples::Avoid`].
    pub fn safe_set(&self, domain: Hyperbox<N>) -> crate::safe_set::SafeSet<N> {
        crate::safe_set::SafeSet::new(domain, self.obstacles.clone())
    }

    pub fn in_target(&self, x: &[f64; N]) -> bool {
        self.targets.iter().any(|t| t.contains_point(x))
    }

    pub fn in_obstacle(&self, x: &[f64; N]) -> bool {
        self.obstacles.iter().any(|o| o.contains_point(x))
    }
}

/// The abstract specification on a grid, built as in Reissig et al. so that the concrete
/// specification is implied: initial cells meet `I`, target cells lie inside `F`, obstacle
/// cells meet `O`.
#[derive(Clone, Debug, PartialEq)]
pub struct AbstractSpec {
    pub initial: Vec<CellId>,
    pub target: Vec<bool>,
    pub obstacle: Vec<bool>,
}

impl AbstractSpec {
    pub fn new<const N: usize>(grid: &Grid<N>, spec: &ReachAvoid<N>) -> Self {
        let n = grid.num_cells();
        let mut target = vec![false; n];
        let mut obstacle = vec![false; n];
        for t in &spec.targets {
            if let Some(range) = grid.cells_inside(t) {
                for c in grid.cells_in(&range) {
                    target[c.index()] = true;
                }
            }
        }
        for o in &spec.obstacles {
            if let Some(range) = grid.cells_meeting(o) {
                for c in grid.cells_in(&range) {
                    obstacle[c.index()] = true;
                }
            }
        }
        let initial = grid
            .cells_meeting(&spec.initial)
            .map(|r| grid.cells_in(&r).collect())
            .unwrap_or_default();
        Self {
            initial,
            target,
            obstacle,
        }
    }

    pub fn is_target(&self, c: CellId) -> bool {
        self.target[c.index()]
    }

    pub fn is_obstacle(&self, c: CellId) -> bool {
        self.obstacle[c.index()]
    }

    pub fn num_targets(&self) -> usize {
        self.target.iter().filter(|t| **t).count()
    }

    pub fn num_obstacles(&self) -> usize {
        self.obstacle.iter().filter(|t| **t).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn abstract_spec_over_and_under_approximates_as_required() {
        let grid = Grid::new(Hyperbox::new([0.0, 0.0], [4.0, 4.0]).unwrap(), [1.0, 1.0]).unwrap();
        let spec = ReachAvoid {
            initial: Hyperbox::new([0.5, 0.5], [0.5, 0.5]).unwrap(),
            targets: vec![Hyperbox::new([2.5, 2.0], [4.0, 4.0]).unwrap()],
            obstacles: vec![Hyperbox::new([1.0, 0.0], [1.5, 1.0]).unwrap()],
        };
        let a = AbstractSpec::new(&grid, &spec);
        assert_eq!(a.initial, vec![CellId(0)]);
        // Target: x in [3, 4], y in [2, 4] -> cells (3, 2), (3, 3).
        assert_eq!(a.num_targets(), 2);
        assert!(a.is_target(grid.cell_at(&[3, 2])) && a.is_target(grid.cell_at(&[3, 3])));
        // The closed obstacle touches cells x = 0 and 1 in rows y = 0 and 1.
        assert_eq!(a.num_obstacles(), 4);
        assert!(a.is_obstacle(grid.cell_at(&[0, 1])));
    }
}
