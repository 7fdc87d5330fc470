//! One row of an experiment, checked: what the row pipeline builds, synthesizes and
//! audits.

use super::given_bound::BoundCheck;
use super::schema::PaperValue;
use crate::abstraction::{ActionSet, BoundScope, Sampled};
use crate::audit::ValidationOptions;
use crate::geometry::Hyperbox;
use crate::grid::Grid;
use crate::integrate::IntegrationMethod;
use crate::ltl::{CellLetters, LtlSpec};
use crate::objective::{Preference, SpecKind};
use crate::spec::{AbstractSpec, BetweenSamples, ReachAvoid};
use std::sync::Arc;

/// One row: a grid, a specification, an action set and a method.
#[derive(Clone, Debug)]
pub struct RowPlan<const N: usize, const M: usize> {
    pub label: String,
    /// The rows of one group are one abstraction under different settings.
    pub group: String,
    /// `(axis, value)` of the sweep the row comes from; empty for a row written out.
    pub setting: Vec<(String, String)>,
    pub timesteps: Vec<f64>,
    /// The input values per input dimension; the inputs are their product.
    pub input_values: [Vec<f64>; M],
    pub paper: Option<PaperValue>,
    pub max_substep: f64,
    /// How the row's growth-bound build integrates (RK4 for a sampled row's own build).
    pub integration: IntegrationMethod,
    pub method: RowMethod,
    /// What the row's specification says between sampling instants.
    pub between_samples: BetweenSamples,
    /// Where the row's growth bounds bound the Jacobian (global or over each reach tube).
    pub growth_bound: BoundScope,
    /// The row's state box X and cell size (the file's unless the row overrides them).
    pub domain: Hyperbox<N>,
    pub cell_size: [f64; N],
    pub spec: ReachAvoid<N>,
    /// What the controller is asked to do with the specification's sets.
    pub kind: SpecKind,
    /// A temporal-logic row's formula, automaton and regions.
    pub ltl: Option<Arc<LtlSpec<N>>>,
    /// Which safe action a safety controller takes.
    pub prefer: Preference,
    /// The system's measurement error bound `z` (zero without one): the abstract
    /// specification tests each cell grown by it.
    pub measurement_error: [f64; N],
    /// The states that wrap around their range (`[state] periodic`).
    pub periodic: [bool; N],
    /// A growth-bound row that uses the file's matrix: the matrix checked at every input of
    /// the row against the derived bound and sampled Jacobians over X.
    pub given_check: Option<Arc<BoundCheck>>,
}

impl<const N: usize, const M: usize> RowPlan<N, M> {
    /// The abstract specification on `grid` under the system's measurement error, with
    /// every test exact for a validated row.
    pub fn abstract_spec(&self, grid: &Grid<N>) -> AbstractSpec {
        match self.integration {
            IntegrationMethod::Rk4 => {
                AbstractSpec::under(grid, &self.spec, &self.measurement_error)
            }
            IntegrationMethod::Validated => {
                AbstractSpec::exactly(grid, &self.spec, &self.measurement_error)
            }
        }
    }

    /// The cells a safety specification keeps to on `grid` (no obstacle cell among them),
    /// with every test exact for a validated row; `None` for a reach-avoid row.
    pub fn safe_cells(&self, grid: &Grid<N>, spec: &AbstractSpec) -> Option<Vec<bool>> {
        (self.kind == SpecKind::Safety).then(|| {
            crate::spec::safe_cells(
                grid,
                &self.spec,
                &self.measurement_error,
                self.integration == IntegrationMethod::Validated,
                &spec.obstacle,
            )
        })
    }

    /// What each cell of `grid` reads of a temporal-logic row's regions, with every test
    /// exact for a validated row; `None` for the other kinds.
    pub fn cell_letters(&self, grid: &Grid<N>) -> Option<Vec<CellLetters>> {
        self.ltl.as_ref().map(|ltl| {
            ltl.cell_letters(
                grid,
                &self.measurement_error,
                self.integration == IntegrationMethod::Validated,
            )
        })
    }

    pub fn grid(&self) -> Grid<N> {
        Grid::new(self.domain, self.cell_size)
            .expect("checked in Problem::new")
            .with_periods(self.periodic)
    }

    /// How rows.csv and `tempo check` name the row's bound: its scope, or for a row on the
    /// file's matrix what the matrix's check found.
    pub fn growth_bound_label(&self) -> &'static str {
        if self.integration == IntegrationMethod::Validated {
            // The Jacobian bound over the enclosure of each step's trajectories.
            return "enclosure";
        }
        self.given_check
            .as_ref()
            .map_or(self.growth_bound.name(), |c| c.verdict().row_label())
    }

    pub fn actions(&self) -> ActionSet<M> {
        ActionSet::product(&self.input_values, self.timesteps.clone())
            .expect("checked in Problem::new")
    }
}

/// How a row builds its abstraction.
#[derive(Clone, Debug)]
pub enum RowMethod {
    GrowthBound,
    Sampled {
        builder: Sampled,
        validation: ValidationOptions,
    },
}
