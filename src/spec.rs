//! Specifications, concrete and abstract: the sets `[I, F, O]` of reach-avoid, and the safe
//! set that safety keeps the state in.

use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
pub use crate::set_conditions::{Condition, may_hold_over, proved_over};

/// The `where` conditions of a specification's sets, indexed like its boxes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SetConditions {
    pub initial: Condition,
    pub targets: Vec<Condition>,
    pub obstacles: Vec<Condition>,
    pub safe: Vec<Condition>,
}

fn holds<const N: usize>(c: &Condition, x: &[f64; N]) -> bool {
    c.as_ref().is_none_or(|c| c.hold_at(x))
}

fn condition(list: &[Condition], k: usize) -> &Condition {
    list.get(k).unwrap_or(&None)
}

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

/// A concrete specification's sets. Reach-avoid: from every state of `initial`, reach a
/// `target` box without visiting an `obstacle` box (at sampling instants, or at every time:
/// see [`BetweenSamples`]). Safety keeps the state in the `safe` boxes (all of X when there
/// are none) and out of the obstacles; reach-and-stay reaches a target and stays in it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachAvoid<const N: usize> {
    pub initial: Hyperbox<N>,
    pub targets: Vec<Hyperbox<N>>,
    pub obstacles: Vec<Hyperbox<N>>,
    /// The safe set of a safety specification; empty: the state box.
    pub safe: Vec<Hyperbox<N>>,
    /// Inequalities that cut the boxes down (`where`); none by default.
    pub conditions: SetConditions,
}

impl<const N: usize> ReachAvoid<N> {
    /// Where trajectories must stay under [`BetweenSamples::Avoid`].
    /// On `grid`'s state box, wrapping where it does. The part of the state box outside the
    /// safe boxes joins the obstacles, as boxes (their `where` conditions are not read here:
    /// the plan refuses them under `avoid`).
    pub fn safe_set(&self, grid: &Grid<N>) -> crate::safe_set::SafeSet<N> {
        let mut conditions: Vec<Condition> = (0..self.obstacles.len())
            .map(|k| condition(&self.conditions.obstacles, k).clone())
            .collect();
        let mut obstacles = self.obstacles.clone();
        if !self.safe.is_empty() {
            let outside = crate::geometry::complement_boxes(grid.domain(), &self.safe);
            conditions.extend(outside.iter().map(|_| None));
            obstacles.extend(outside);
        }
        crate::safe_set::SafeSet::new(*grid.domain(), obstacles)
            .with_conditions(conditions)
            .with_periods(*grid.periods())
    }

    /// Whether `x` is in the safe set: in a safe box satisfying its inequalities (anywhere,
    /// when there are none) and in no obstacle.
    pub fn in_safe(&self, x: &[f64; N]) -> bool {
        let inside =
            self.safe.is_empty()
                || self.safe.iter().enumerate().any(|(k, b)| {
                    b.contains_point(x) && holds(condition(&self.conditions.safe, k), x)
                });
        inside && !self.in_obstacle(x)
    }

    /// Whether `x` is in the target: in a target box and satisfying its inequalities,
    /// evaluated exactly at the point.
    pub fn in_target(&self, x: &[f64; N]) -> bool {
        self.targets
            .iter()
            .enumerate()
            .any(|(k, t)| t.contains_point(x) && holds(condition(&self.conditions.targets, k), x))
    }

    pub fn in_obstacle(&self, x: &[f64; N]) -> bool {
        self.obstacles
            .iter()
            .enumerate()
            .any(|(k, o)| o.contains_point(x) && holds(condition(&self.conditions.obstacles, k), x))
    }

    /// Whether `x` is in the initial set.
    pub fn in_initial(&self, x: &[f64; N]) -> bool {
        self.initial.contains_point(x) && holds(&self.conditions.initial, x)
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
        Self::under(grid, spec, &[0.0; N])
    }

    /// The abstract specification for a controller that reads the state with an error up to
    /// `z` (zero: [`AbstractSpec::new`]). The true state is within `z` of the cell it
    /// reads, so each test is made on the cell grown by `z`: a target cell's grown box lies
    /// in the target (interval evaluation proves its inequalities over it), an obstacle
    /// cell's grown box may meet an obstacle (its inequalities are not refuted), an initial
    /// cell's grown box may meet `I`. Reaching a target cell then puts the true state in the
    /// target, and a cell free of obstacles holds no true state in one (SCOTS's aircraft
    /// target is built the same way).
    pub fn under<const N: usize>(grid: &Grid<N>, spec: &ReachAvoid<N>, z: &[f64; N]) -> Self {
        Self::labelled(SetCells {
            grid,
            spec,
            z,
            exact: false,
        })
    }

    /// [`AbstractSpec::under`] with every test exact, for a validated row: each cell's box
    /// is grown by `z` with its ends rounded outward, and a target cell is one whose grown
    /// box lies inside the target box in exact comparison (the grid's tolerance for cell
    /// edges that fall on a set's face, rounding aside, is not extended to targets). The
    /// obstacle and initial tests, which ask whether a grown box may meet a set, only gain
    /// cells by the outward rounding.
    pub fn exactly<const N: usize>(grid: &Grid<N>, spec: &ReachAvoid<N>, z: &[f64; N]) -> Self {
        Self::labelled(SetCells {
            grid,
            spec,
            z,
            exact: true,
        })
    }

    fn labelled<const N: usize>(sets: SetCells<'_, N>) -> Self {
        let (grid, spec) = (sets.grid, sets.spec);
        let n = grid.num_cells();
        let mut target = vec![false; n];
        let mut obstacle = vec![false; n];
        for k in 0..spec.targets.len() {
            sets.each_target_cell(k, &mut |c| target[c.index()] = true);
        }
        for k in 0..spec.obstacles.len() {
            sets.each_obstacle_cell(k, &mut |c| obstacle[c.index()] = true);
        }
        Self {
            initial: sets.initial_cells(),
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

/// The safe cells of a safety specification on a grid, under a measurement error `z`: the
/// cells whose box grown by `z` lies in a safe box (its inequalities proved over it), or
/// every cell when there are no safe boxes, less the obstacle cells of `spec`. With `exact`,
/// as [`AbstractSpec::exactly`] tests targets.
pub fn safe_cells<const N: usize>(
    grid: &Grid<N>,
    spec: &ReachAvoid<N>,
    z: &[f64; N],
    exact: bool,
    obstacle: &[bool],
) -> Vec<bool> {
    let sets = SetCells {
        grid,
        spec,
        z,
        exact,
    };
    let mut safe = vec![spec.safe.is_empty(); grid.num_cells()];
    for k in 0..spec.safe.len() {
        sets.each_cell_inside(
            &spec.safe[k],
            condition(&spec.conditions.safe, k),
            &mut |c| safe[c.index()] = true,
        );
    }
    for (s, &o) in safe.iter_mut().zip(obstacle) {
        *s &= !o;
    }
    safe
}

/// The cells of a grid a region (a union of boxes, each with its inequalities) holds and
/// meets, under a measurement error `z`.
pub struct RegionCells {
    /// The cell grown by `z` lies inside one of the boxes, its inequalities proved over it:
    /// the test a target cell passes.
    pub inside: Vec<bool>,
    /// The cell grown by `z` meets a box where its inequalities may hold: the test an
    /// obstacle cell passes.
    pub meets: Vec<bool>,
}

/// [`RegionCells`] of the region `boxes` (with `conditions`, indexed like them) on `grid`;
/// with `exact`, as [`AbstractSpec::exactly`] tests.
pub fn region_cells<const N: usize>(
    grid: &Grid<N>,
    boxes: &[Hyperbox<N>],
    conditions: &[Condition],
    z: &[f64; N],
    exact: bool,
) -> RegionCells {
    // The region read as a target and as an obstacle: the same two tests.
    let spec = ReachAvoid {
        initial: *grid.domain(),
        targets: boxes.to_vec(),
        obstacles: boxes.to_vec(),
        safe: Vec::new(),
        conditions: SetConditions {
            targets: conditions.to_vec(),
            obstacles: conditions.to_vec(),
            ..SetConditions::default()
        },
    };
    let sets = SetCells {
        grid,
        spec: &spec,
        z,
        exact,
    };
    let n = grid.num_cells();
    let (mut inside, mut meets) = (vec![false; n], vec![false; n]);
    for k in 0..boxes.len() {
        sets.each_target_cell(k, &mut |c| inside[c.index()] = true);
        sets.each_obstacle_cell(k, &mut |c| meets[c.index()] = true);
    }
    RegionCells { inside, meets }
}

/// How many cells each set of a specification gives on a grid, counted set by set as
/// [`AbstractSpec::under`] labels them: what `tempo check` warns about before a run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SetCellCounts {
    pub initial: usize,
    /// Cells inside each target box (proved to satisfy its inequalities).
    pub targets: Vec<usize>,
    /// Cells meeting each obstacle box (where its inequalities may hold).
    pub obstacles: Vec<usize>,
}

impl SetCellCounts {
    pub fn new<const N: usize>(
        grid: &Grid<N>,
        spec: &ReachAvoid<N>,
        z: &[f64; N],
        exact: bool,
    ) -> Self {
        let sets = SetCells {
            grid,
            spec,
            z,
            exact,
        };
        let targets = (0..spec.targets.len())
            .map(|k| {
                let mut n = 0;
                sets.each_target_cell(k, &mut |_| n += 1);
                n
            })
            .collect();
        let obstacles = (0..spec.obstacles.len())
            .map(|k| {
                let mut n = 0;
                sets.each_obstacle_cell(k, &mut |_| n += 1);
                n
            })
            .collect();
        Self {
            initial: sets.initial_cells().len(),
            targets,
            obstacles,
        }
    }
}

/// The cells of each set of a specification on a grid, under a measurement error `z`.
struct SetCells<'a, const N: usize> {
    grid: &'a Grid<N>,
    spec: &'a ReachAvoid<N>,
    z: &'a [f64; N],
    /// Grown boxes rounded outward and target containment compared exactly.
    exact: bool,
}

impl<const N: usize> SetCells<'_, N> {
    fn grow(&self, b: &Hyperbox<N>) -> Hyperbox<N> {
        // Outward: a zero error leaves the end exact; any other may have rounded inward.
        let out = |v: f64, z: f64, round: fn(f64) -> f64| {
            if z != 0.0 && self.exact { round(v) } else { v }
        };
        Hyperbox {
            lower: std::array::from_fn(|i| out(b.lower[i] - self.z[i], self.z[i], f64::next_down)),
            upper: std::array::from_fn(|i| out(b.upper[i] + self.z[i], self.z[i], f64::next_up)),
        }
    }

    /// Whether the grown cell box `g` lies in the target box `t`: always, under the grid's
    /// edge tolerance, except in exact mode, where it is compared.
    fn inside_exactly(&self, g: &Hyperbox<N>, t: &Hyperbox<N>) -> bool {
        !self.exact || (0..N).all(|i| t.lower[i] <= g.lower[i] && g.upper[i] <= t.upper[i])
    }

    fn shrink(&self, b: &Hyperbox<N>) -> Option<Hyperbox<N>> {
        let lower: [f64; N] = std::array::from_fn(|i| b.lower[i] + self.z[i]);
        let upper: [f64; N] = std::array::from_fn(|i| b.upper[i] - self.z[i]);
        (0..N)
            .all(|i| lower[i] <= upper[i])
            .then_some(Hyperbox { lower, upper })
    }

    /// Calls `f` on every cell of target `k`: the cell grown by `z` lies in the box and
    /// interval evaluation proves its inequalities over it.
    fn each_target_cell(&self, k: usize, f: &mut dyn FnMut(CellId)) {
        let cond = condition(&self.spec.conditions.targets, k);
        self.each_cell_inside(&self.spec.targets[k], cond, f);
    }

    /// Calls `f` on every cell whose box grown by `z` lies in `t`, with `cond` proved over it.
    fn each_cell_inside(&self, t: &Hyperbox<N>, cond: &Condition, f: &mut dyn FnMut(CellId)) {
        let grid = self.grid;
        if let Some(range) = self.shrink(t).and_then(|inner| grid.cells_inside(&inner)) {
            for c in grid.cells_in(&range) {
                let grown = self.grow(&grid.cell_box(c));
                if self.inside_exactly(&grown, t)
                    && cond.as_ref().is_none_or(|q| proved_over(q, &grown))
                {
                    f(c);
                }
            }
        }
    }

    /// Calls `f` on every cell of obstacle `k`: the cell grown by `z` meets the box where
    /// interval evaluation cannot refute its inequalities.
    fn each_obstacle_cell(&self, k: usize, f: &mut dyn FnMut(CellId)) {
        let (grid, o) = (self.grid, &self.spec.obstacles[k]);
        let cond = condition(&self.spec.conditions.obstacles, k);
        if let Some(range) = grid.cells_meeting(&self.grow(o)) {
            for c in grid.cells_in(&range) {
                let hit = cond.as_ref().is_none_or(|q| self.may_meet(c, o, q));
                if hit {
                    f(c);
                }
            }
        }
    }

    /// The initial cells: the cell grown by `z` may meet I.
    fn initial_cells(&self) -> Vec<CellId> {
        let (grid, spec) = (self.grid, self.spec);
        grid.cells_meeting(&self.grow(&spec.initial))
            .map(|r| {
                grid.cells_in(&r)
                    .filter(|&c| {
                        spec.conditions
                            .initial
                            .as_ref()
                            .is_none_or(|q| self.may_meet(c, &spec.initial, q))
                    })
                    .collect::<Vec<_>>()
            })
            .map(|mut cells| {
                // A block across a periodic seam lists its cells out of order.
                cells.sort_unstable();
                cells
            })
            .unwrap_or_default()
    }

    /// Whether cell `c` grown by `z` meets `set` where interval evaluation cannot refute
    /// `q`: piece by piece where the grown cell crosses a periodic seam.
    fn may_meet(
        &self,
        c: CellId,
        set: &Hyperbox<N>,
        q: &crate::equations::inequality::Conditions,
    ) -> bool {
        self.grid
            .periods()
            .any_piece(&self.grow(&self.grid.cell_box(c)), |piece| {
                piece
                    .intersection(set)
                    .is_some_and(|part| may_hold_over(q, &part))
            })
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
            safe: Vec::new(),
            conditions: SetConditions::default(),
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

    /// A target face 1e-12 below a cell edge (within the grid's edge tolerance): the
    /// tolerant test counts the cell as a target, the exact one does not, and a measurement
    /// error that the grown box's rounding would hide is not hidden.
    #[test]
    fn the_exact_target_test_does_not_extend_the_edge_tolerance() {
        let grid = Grid::new(Hyperbox::new([0.0], [1.0]).unwrap(), [0.25]).unwrap();
        let spec = |upper: f64| ReachAvoid {
            initial: Hyperbox::new([0.1], [0.1]).unwrap(),
            targets: vec![Hyperbox::new([0.0], [upper]).unwrap()],
            obstacles: vec![],
            safe: Vec::new(),
            conditions: SetConditions::default(),
        };
        let below = spec(0.5 - 1e-12);
        assert_eq!(AbstractSpec::under(&grid, &below, &[0.0]).num_targets(), 2);
        assert_eq!(
            AbstractSpec::exactly(&grid, &below, &[0.0]).num_targets(),
            1
        );
        // On the face exactly, both count both cells.
        let on = spec(0.5);
        assert_eq!(AbstractSpec::exactly(&grid, &on, &[0.0]).num_targets(), 2);
        // 0.25 + 0.1 rounds to nearest below the exact sum: a target ending at the rounded
        // sum holds the first cell grown by z only when rounded to nearest.
        let z = 0.1;
        let rounded = 0.25 + z;
        assert!(rounded - 0.25 < z, "the sum rounds down");
        let edge = ReachAvoid {
            targets: vec![Hyperbox::new([-1.0], [rounded]).unwrap()],
            ..spec(0.5)
        };
        let (tolerant, exact) = (
            AbstractSpec::under(&grid, &edge, &[z]).num_targets(),
            AbstractSpec::exactly(&grid, &edge, &[z]).num_targets(),
        );
        assert_eq!((tolerant, exact), (1, 0));
    }
}
