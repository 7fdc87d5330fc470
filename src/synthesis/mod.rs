//! Worst-case optimal synthesis for reach-avoid with positive costs: the value
//! `v(q) = min_a [ c(q, a) + max_{q+ in F(q, a)} v(q+) ]`, `v = 0` on target cells, computed
//! exactly by a min-max Dijkstra sweep, and the controller that attains it.
//!
//! Usable pairs: an action is usable in a cell that is neither a target nor an obstacle when
//! it is available there and none of its successors is an obstacle cell.

pub mod completions;
pub mod enumerated;
pub mod obstacle_free;
pub mod predecessors;
pub mod product;
pub mod safety;
pub mod uncovered;

use crate::abstraction::{Abstraction, ActionId, Progress};
use crate::grid::CellId;
use crate::spec::AbstractSpec;
use completions::Completions;
use obstacle_free::ObstacleFree;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(Clone, Copy, Debug, Default)]
pub struct SynthesisOptions {
    /// Stop as soon as every initial cell is settled. The guarantee is unchanged; the value
    /// function and controller are then only valid on the cells settled so far, which is why
    /// it is off by default (a value-function plot needs the whole sweep).
    pub early_exit: bool,
}

/// The value function and controller on the abstraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// `v(q)`, infinite outside the controller's domain.
    pub value: Vec<f64>,
    /// The action attaining the minimum; `None` on target cells and outside the domain.
    /// Ties are broken towards the smallest action id.
    pub controller: Vec<Option<ActionId>>,
}

impl Solution {
    pub fn value(&self, c: CellId) -> f64 {
        self.value[c.index()]
    }

    pub fn action(&self, c: CellId) -> Option<ActionId> {
        self.controller[c.index()]
    }

    /// Cells with a finite value (the controller's domain, targets included).
    pub fn domain_size(&self) -> usize {
        self.value.iter().filter(|v| v.is_finite()).count()
    }

    /// Whether some cell has an action: the controller has a domain beyond the targets.
    pub fn has_controller(&self) -> bool {
        self.controller.iter().any(Option::is_some)
    }

    /// `L(C1) = max over initial cells of v`, or `None` when some initial cell has no
    /// finite value (the problem is infeasible on this abstraction).
    pub fn guarantee(&self, spec: &AbstractSpec) -> Option<f64> {
        if spec.initial.is_empty() {
            return None;
        }
        let worst = spec
            .initial
            .iter()
            .map(|&c| self.value(c))
            .fold(0.0, f64::max);
        worst.is_finite().then_some(worst)
    }
}

/// Whether action `a` may be used in cell `q` by the synthesis.
pub fn is_usable(abs: &Abstraction, spec: &AbstractSpec, cell: CellId, action: ActionId) -> bool {
    if spec.is_target(cell) || spec.is_obstacle(cell) {
        return false;
    }
    let succ = abs.successors(cell, action);
    !succ.is_empty() && !succ.iter().any(|s| spec.is_obstacle(s))
}

/// A heap entry ordered so that the smallest value (then the smallest cell id) pops first.
#[derive(PartialEq)]
struct Entry {
    value: f64,
    cell: CellId,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .value
            .total_cmp(&self.value)
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Settled cells between two progress reports (a report per cell would cost more than the
/// sweep's own work on it).
const PROGRESS_EVERY: u64 = 4096;

/// The worst-case value function and its controller, by the min-max Dijkstra sweep
/// (DESIGN.md section 1.7). `cost(q, a)` must be positive on usable pairs.
///
/// When a cell `q+` settles, every usable pair `(q, a)` with `q+` among its successors counts
/// one more settled successor; when the last successor settles, `(q, a)` offers
/// `c(q, a) + v(q+)` to `q`, and `v(q+)` is the max over its successors because cells
/// settle in nondecreasing value. A pair with a self-loop cannot complete before its
/// own cell settles, so stuttering actions are never used, as the worst case demands.
pub fn worst_case_value(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    options: SynthesisOptions,
) -> Solution {
    worst_case_value_with_progress(abs, spec, cost, options, &|_| {})
}

/// [`worst_case_value`], reporting settled cells to `progress` as the sweep goes.
pub fn worst_case_value_with_progress(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    options: SynthesisOptions,
    progress: Progress<'_>,
) -> Solution {
    sweep(abs, spec, cost, |_, _| true, options, progress)
}

/// [`worst_case_value`] with only the actions `allowed(q, a)` in each cell: the abstraction
/// of a subset of its actions (a timestep set among candidates, say) without building it.
pub fn worst_case_value_restricted(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    allowed: impl Fn(CellId, ActionId) -> bool + Sync,
    options: SynthesisOptions,
) -> Solution {
    sweep(abs, spec, cost, allowed, options, &|_| {})
}

/// The worst-case cost of a fixed controller on an abstraction (policy evaluation): the
/// same sweep with only `controller[q]` allowed in each cell. A finite value at `q` is a
/// proof, on this abstraction, that the controller reaches the target from `q` within it.
pub fn evaluate_controller(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    controller: &[Option<ActionId>],
) -> Vec<f64> {
    sweep(
        abs,
        spec,
        cost,
        |c, a| controller[c.index()] == Some(a),
        SynthesisOptions::default(),
        &|_| {},
    )
    .value
}

fn sweep(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    allowed: impl Fn(CellId, ActionId) -> bool + Sync,
    options: SynthesisOptions,
    progress: Progress<'_>,
) -> Solution {
    // Per pair, its successor count if it is usable, else 0 (it never completes).
    let free = ObstacleFree::new(abs, &spec.obstacle);
    let usable_successors = |cell: CellId, action: ActionId| -> u32 {
        if spec.is_target(cell) || spec.is_obstacle(cell) || !allowed(cell, action) {
            return 0;
        }
        let succ = abs.successors(cell, action);
        if free.is_free(&succ) {
            succ.len() as u32
        } else {
            0
        }
    };
    let completions = Completions::new(abs, usable_successors);
    sweep_with(abs, spec, cost, completions, options, progress)
}

fn sweep_with(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    mut completions: Completions,
    options: SynthesisOptions,
    progress: Progress<'_>,
) -> Solution {
    let n = abs.num_cells();

    let mut value = vec![f64::INFINITY; n];
    let mut controller: Vec<Option<ActionId>> = vec![None; n];
    let mut settled = vec![false; n];
    let mut heap = BinaryHeap::new();
    for c in 0..n as u32 {
        if spec.is_target(CellId(c)) {
            value[c as usize] = 0.0;
            heap.push(Entry {
                value: 0.0,
                cell: CellId(c),
            });
        }
    }
    let mut initial_left = spec.initial.len();
    let mut is_initial = vec![false; n];
    for c in &spec.initial {
        is_initial[c.index()] = true;
    }
    let mut settled_count = 0u64;
    while let Some(Entry { value: v, cell }) = heap.pop() {
        if settled[cell.index()] || v > value[cell.index()] {
            continue; // a stale entry
        }
        settled[cell.index()] = true;
        settled_count += 1;
        if settled_count.is_multiple_of(PROGRESS_EVERY) {
            progress(PROGRESS_EVERY);
        }
        if is_initial[cell.index()] {
            initial_left -= 1;
            if options.early_exit && initial_left == 0 {
                break;
            }
        }
        completions.settle(cell, |from, action| {
            if settled[from.index()] {
                return;
            }
            // Cells settle in nondecreasing value (every offer is a positive cost above a
            // settled value), so the worst successor of a pair is the one that completes
            // it: `v` is exactly the max over its successors, with no array to keep it.
            let offer = cost(from, action) + v;
            let current = value[from.index()];
            if offer < current {
                value[from.index()] = offer;
                controller[from.index()] = Some(action);
                heap.push(Entry {
                    value: offer,
                    cell: from,
                });
            } else if offer == current && controller[from.index()].is_some_and(|a| action < a) {
                controller[from.index()] = Some(action);
            }
        });
    }
    Solution { value, controller }
}

/// The reference solver: Bellman value iteration from `v = infinity` (0 on targets) until
/// nothing changes. Slow (cells x pairs in the worst case), exact on the same arithmetic;
/// used to check [`worst_case_value`] on small abstractions.
pub fn value_iteration(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
) -> Solution {
    let n = abs.num_cells();
    let mut value: Vec<f64> = (0..n as u32)
        .map(|c| {
            if spec.is_target(CellId(c)) {
                0.0
            } else {
                f64::INFINITY
            }
        })
        .collect();
    loop {
        let (next, controller) = bellman_update(abs, spec, &cost, &value);
        if next == value {
            return Solution { value, controller };
        }
        value = next;
    }
}

/// One application of the Bellman operator: the new value of every cell and the argmin
/// action (smallest action id among ties).
pub fn bellman_update(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: &impl Fn(CellId, ActionId) -> f64,
    value: &[f64],
) -> (Vec<f64>, Vec<Option<ActionId>>) {
    let n = abs.num_cells();
    let mut next = vec![f64::INFINITY; n];
    let mut controller = vec![None; n];
    for c in 0..n as u32 {
        let cell = CellId(c);
        if spec.is_target(cell) {
            next[c as usize] = 0.0;
            continue;
        }
        for a in 0..abs.num_actions() as u32 {
            let action = ActionId(a);
            if !is_usable(abs, spec, cell, action) {
                continue;
            }
            let worst = abs
                .successors(cell, action)
                .iter()
                .map(|s| value[s.index()])
                .fold(0.0, f64::max);
            let offer = cost(cell, action) + worst;
            if offer < next[c as usize] {
                next[c as usize] = offer;
                controller[c as usize] = Some(action);
            }
        }
    }
    (next, controller)
}

/// How far a solution is from satisfying the Bellman equation and its controller from
/// decreasing the value.
#[derive(Clone, Debug, PartialEq)]
pub struct BellmanCheck {
    /// `max_q |v(q) - [B v](q)|` over cells (infinite when finiteness disagrees).
    pub max_residual: f64,
    /// Cells where some successor under the controller's action has value above
    /// `v(q) - c(q, C(q))`, or where the controller's action is not usable.
    pub decrease_violations: usize,
}

pub fn check_bellman(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    solution: &Solution,
) -> BellmanCheck {
    let (next, _) = bellman_update(abs, spec, &cost, &solution.value);
    let mut max_residual = 0.0f64;
    for (a, b) in next.iter().zip(&solution.value) {
        let r = if a.is_infinite() && b.is_infinite() {
            0.0
        } else {
            (a - b).abs()
        };
        max_residual = max_residual.max(r);
    }
    let mut decrease_violations = 0;
    for c in 0..abs.num_cells() as u32 {
        let cell = CellId(c);
        let Some(action) = solution.action(cell) else {
            continue;
        };
        let bound = solution.value(cell) - cost(cell, action);
        // Relative slack for the subtraction's rounding only.
        let slack = 1e-12 * solution.value(cell).abs();
        if !is_usable(abs, spec, cell, action)
            || abs
                .successors(cell, action)
                .iter()
                .any(|s| solution.value(s) > bound + slack)
        {
            decrease_violations += 1;
        }
    }
    BellmanCheck {
        max_residual,
        decrease_violations,
    }
}
