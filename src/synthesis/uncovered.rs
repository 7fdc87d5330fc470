//! Why a row is infeasible: the initial cells outside the controller's domain, each with
//! its box and the reason the synthesis could give it no value.

use super::{Solution, is_usable};
use crate::abstraction::{Abstraction, ActionId};
use crate::geometry::Hyperbox;
use crate::grid::Grid;
use crate::spec::AbstractSpec;
use serde::{Deserialize, Serialize};

/// Why an initial cell has no value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UncoveredReason {
    /// The cell is an obstacle cell: it meets an obstacle.
    Obstacle,
    /// No action may be used there: each leaves the state box (or, under `avoid`, the safe
    /// set between samples) or has an obstacle cell among its successors.
    NoAction,
    /// Some actions may be used, and each of them has among its successors a cell that has
    /// no value itself (the worst case may end there).
    UncontrolledSuccessor,
}

impl UncoveredReason {
    pub fn describe(self) -> &'static str {
        match self {
            UncoveredReason::Obstacle => "the cell is an obstacle cell",
            UncoveredReason::NoAction => "no action: every action leaves X or may meet an obstacle",
            UncoveredReason::UncontrolledSuccessor => {
                "every usable action may reach a cell without a value"
            }
        }
    }
}

/// An initial cell outside the controller's domain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncoveredCell {
    pub cell: u32,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub reason: UncoveredReason,
    /// Actions that leave the state box from the cell (no successors).
    pub leaving: u32,
    /// Actions with an obstacle cell among their successors.
    pub to_obstacle: u32,
    /// Actions that may be used (each reaching a cell without a value).
    pub usable: u32,
    /// The cell meets I only on a face (I has width there, their intersection none): a
    /// bound of I lies on a grid line, and a slightly smaller I would leave the cell out.
    pub touches_face_only: bool,
}

/// What the domain covers of the initial cells.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InitialCoverage {
    /// Initial cells with a finite value.
    pub in_domain: usize,
    /// Every initial cell without a value, in increasing cell id.
    pub uncovered: Vec<UncoveredCell>,
}

/// The initial cells of `spec` and whether the solution covers them; `initial` is the
/// concrete initial set, `z` the measurement error (initial cells are those whose box grown
/// by `z` meets I).
pub fn initial_coverage<const N: usize>(
    grid: &Grid<N>,
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    initial: &Hyperbox<N>,
    z: &[f64; N],
) -> InitialCoverage {
    let mut coverage = InitialCoverage::default();
    for &cell in &spec.initial {
        if solution.value(cell).is_finite() {
            coverage.in_domain += 1;
            continue;
        }
        let b = grid.cell_box(cell);
        let (mut leaving, mut to_obstacle, mut usable) = (0, 0, 0);
        for a in 0..abs.num_actions() {
            let action = ActionId(a as u32);
            let succ = abs.successors(cell, action);
            if succ.is_empty() {
                leaving += 1;
            } else if is_usable(abs, spec, cell, action) {
                usable += 1;
            } else {
                to_obstacle += 1;
            }
        }
        let reason = if spec.is_obstacle(cell) {
            UncoveredReason::Obstacle
        } else if usable == 0 {
            UncoveredReason::NoAction
        } else {
            UncoveredReason::UncontrolledSuccessor
        };
        let grown = Hyperbox {
            lower: std::array::from_fn(|i| b.lower[i] - z[i]),
            upper: std::array::from_fn(|i| b.upper[i] + z[i]),
        };
        let touches_face_only = grown.intersection(initial).is_some_and(|meet| {
            (0..N).any(|i| initial.upper[i] > initial.lower[i] && meet.upper[i] <= meet.lower[i])
        });
        coverage.uncovered.push(UncoveredCell {
            cell: cell.0,
            lower: b.lower.to_vec(),
            upper: b.upper.to_vec(),
            reason,
            leaving,
            to_obstacle,
            usable,
            touches_face_only,
        });
    }
    coverage
}

impl UncoveredCell {
    /// One line for the console and the report: the cell, its box and why.
    pub fn text(&self) -> String {
        let range = |i: usize| format!("[{}, {}]", short(self.lower[i]), short(self.upper[i]));
        let b: Vec<String> = (0..self.lower.len()).map(range).collect();
        let mut line = format!(
            "cell {} {}: {}",
            self.cell,
            b.join(" x "),
            self.reason.describe()
        );
        match self.reason {
            UncoveredReason::NoAction => {
                line += &format!(
                    " ({} leave X, {} may meet an obstacle)",
                    self.leaving, self.to_obstacle
                );
            }
            UncoveredReason::UncontrolledSuccessor => {
                line += &format!(" ({} usable)", self.usable);
            }
            UncoveredReason::Obstacle => {}
        }
        if self.touches_face_only {
            line += "; it meets I only on a face";
        }
        line
    }
}

/// The first `shown` cells of `cells` as lines ([`UncoveredCell::text`]), then how many
/// more there are: what the console and the report list of an infeasible row.
pub fn uncovered_lines(cells: &[UncoveredCell], shown: usize) -> Vec<String> {
    let mut lines: Vec<String> = cells.iter().take(shown).map(UncoveredCell::text).collect();
    if cells.len() > shown {
        lines.push(format!(
            "... and {} more (rows.jsonl lists every one)",
            cells.len() - shown
        ));
    }
    lines
}

/// A coordinate at 6 significant digits, as a reader compares it with the file's bounds.
fn short(v: f64) -> String {
    crate::display::significant(v, 6)
}
