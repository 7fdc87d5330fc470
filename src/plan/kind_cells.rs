//! What `tempo check` counts for the kinds beyond reach-avoid, before a run: the cells a
//! safety row's safe set holds, and the cells each label of a temporal-logic row holds and
//! lies across. A set that holds no cell makes every row infeasible, and is warned about.

use super::row_plan::RowPlan;
use crate::grid::Grid;
use crate::objective::SpecKind;

/// The cells a label holds (the cell, grown by the measurement error, inside the region)
/// and those across its boundary (the adversary picks whether they read it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelCells {
    pub name: String,
    pub inside: usize,
    pub across: usize,
}

/// The cell counts of a row's safe set or labels.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KindCells {
    /// Safety: the safe cells (obstacle cells left out).
    pub safe: Option<usize>,
    /// Temporal logic: each label's cells, and the states of the automaton.
    pub labels: Vec<LabelCells>,
    pub automaton_states: Option<usize>,
}

impl KindCells {
    pub(super) fn of<const N: usize, const M: usize>(plan: &RowPlan<N, M>, grid: &Grid<N>) -> Self {
        // The abstract specification only where a safe set needs its obstacle cells: a
        // reach-avoid row's check does not label the grid twice.
        let safe = (plan.kind == SpecKind::Safety)
            .then(|| plan.safe_cells(grid, &plan.abstract_spec(grid)))
            .flatten()
            .map(|s| s.iter().filter(|&&s| s).count());
        let (labels, automaton_states) = match (&plan.ltl, plan.cell_letters(grid)) {
            (Some(ltl), Some(letters)) => {
                let labels = ltl
                    .regions
                    .iter()
                    .enumerate()
                    .map(|(k, r)| LabelCells {
                        name: r.name.clone(),
                        inside: letters.iter().filter(|l| l.must & (1 << k) != 0).count(),
                        across: letters.iter().filter(|l| l.may & (1 << k) != 0).count(),
                    })
                    .collect();
                (labels, Some(ltl.dfa.states()))
            }
            _ => (Vec::new(), None),
        };
        Self {
            safe,
            labels,
            automaton_states,
        }
    }

    /// What is likely wrong: a safe set or a label that holds no whole cell.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.safe == Some(0) {
            out.push(
                "the safe set holds no whole cell (obstacle cells left out): the invariant set \
                 is empty"
                    .to_string(),
            );
        }
        for l in self.labels.iter().filter(|l| l.inside == 0) {
            out.push(format!(
                "label `{}` holds no whole cell ({} lie across its boundary): no run is proved \
                 to be in it, so a formula that must visit it cannot be satisfied",
                l.name, l.across
            ));
        }
        out
    }

    /// One line for `tempo check` on a temporal-logic row: the automaton and each label's
    /// cells.
    pub fn summary(&self) -> Option<String> {
        let states = self.automaton_states?;
        let labels: Vec<String> = self
            .labels
            .iter()
            .map(|l| format!("`{}` {} inside, {} across", l.name, l.inside, l.across))
            .collect();
        Some(format!(
            "automaton of {states} states; labels: {}",
            labels.join("; ")
        ))
    }
}
