//! What one finished row of an experiment measured: the record the results files, the
//! report and the figures all read.

use crate::abstraction::AbstractionStats;
use crate::audit::{EscapeReport, SampledAudit};
use crate::objective::SpecKind;
use crate::simulate::MonteCarlo;
use crate::synthesis::uncovered::UncoveredCell;
use serde::Deserialize;

/// Everything one row of an experiment measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowResult {
    pub experiment: String,
    pub row: String,
    pub method: String,
    /// The specification between sampling instants: `avoid` or `ignore`.
    #[serde(default = "ignore_name")]
    pub between_samples: String,
    pub timesteps: Vec<f64>,
    pub inputs: usize,
    pub actions: usize,
    /// The grid's actual cell size per dimension.
    pub cell_size: Vec<f64>,
    pub stats: AbstractionStats,
    pub build_s: f64,
    pub synth_s: f64,
    /// Cells with a finite value (targets included).
    pub domain_cells: usize,
    pub initial_cells: usize,
    pub target_cells: usize,
    pub obstacle_cells: usize,
    /// `L(C1)`, `None` when infeasible.
    pub guarantee: Option<f64>,
    pub paper: Option<PaperValue>,
    pub quick: bool,
    /// Present on sampled rows.
    pub sampled: Option<SampledSummary>,
    /// Growth-bound rows: sampled trajectories against the predicted successors.
    pub escapes: Option<EscapeReport>,
    /// Closed-loop Monte Carlo from the initial set (feasible rows).
    pub mc: Option<MonteCarlo>,
    /// Closed-loop Monte Carlo over the controller's domain (rows with a domain).
    pub stress: Option<MonteCarlo>,
    pub sim_s: f64,
    /// The exported controller, relative to the experiment's results folder.
    pub controller_file: Option<String>,
    /// The row's group (its label unless the file names one): the same abstraction under
    /// the settings of a sweep.
    #[serde(default)]
    pub group: String,
    /// `(axis, value)` of the sweep the row comes from; empty for a row written out.
    #[serde(default)]
    pub setting: Vec<(String, String)>,
    /// The RK4 substep of the abstraction [s].
    #[serde(default)]
    pub max_substep: f64,
    /// Where the growth bound bounds the Jacobian: `global` or `local`.
    #[serde(default = "global_bound")]
    pub growth_bound: String,
    /// How the growth-bound build integrated: `rk4` or `validated` (a sampled row: `rk4`).
    #[serde(default = "rk4")]
    pub integration: String,
    /// A validated build's (cell, input) pairs whose trajectories it could not enclose:
    /// their actions are unavailable. `None` for an RK4 build.
    #[serde(default)]
    pub unproved_pairs: Option<u64>,
    /// The row whose build pass this row's abstraction came from, both rows' abstractions
    /// from one pass (`ignore` and `avoid` of the same settings): `build_s` is then that
    /// pass's time, the same in both rows. `None`: built on its own.
    #[serde(default)]
    pub build_shared_with: Option<String>,
    /// Seconds of the checks after the synthesis: the soundness check of a growth-bound
    /// row; the growth-bound build and solve, the audit and the certificate of a sampled
    /// row.
    #[serde(default)]
    pub check_s: f64,
    /// Initial cells with a finite value (of `initial_cells`).
    #[serde(default)]
    pub initial_in_domain: usize,
    /// The initial cells without a value, each with its box and why.
    #[serde(default)]
    pub uncovered_initial: Vec<UncoveredCell>,
    /// What the controller was asked to do (`reach_avoid` in results written before kinds).
    #[serde(default)]
    pub spec: SpecKind,
    /// Safety: the cells the safe set gives (obstacle cells left out).
    #[serde(default)]
    pub safe_cells: Option<usize>,
    /// Safety and reach-and-stay: the cells of the controlled-invariant set the controller
    /// holds (safety: its whole domain; reach-and-stay: the target's invariant part).
    #[serde(default)]
    pub held_cells: Option<usize>,
    /// Temporal logic: the states of the formula's minimal automaton, and the sets of them
    /// the controller's memory takes.
    #[serde(default)]
    pub automaton_states: Option<usize>,
    #[serde(default)]
    pub knowledge_sets: Option<usize>,
}

fn global_bound() -> String {
    "global".to_string()
}

fn rk4() -> String {
    "rk4".to_string()
}

/// The groups of some rows, each once, in the order of their first row.
pub fn groups_in_order<'a>(rows: impl IntoIterator<Item = &'a RowResult>) -> Vec<&'a str> {
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.group.as_str()) {
            names.push(&r.group);
        }
    }
    names
}

/// What a row reports of the runs from I, to compare like with like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FromInitial {
    /// A one-point I: the one trajectory from it leaves the predictions or not, with the
    /// failure share of the runs from the point.
    Exact { leaves: bool, failures: f64 },
    /// A bound on leaving the predictions, with the lower 95% limit of the failure share of
    /// the runs from I.
    Bound { bound: f64, failures_lower: f64 },
}

/// The certificate against the closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PacCheck {
    pub initial: Option<FromInitial>,
    /// The mean bound over the domain and the lower limit of the runs over the domain.
    pub domain: Option<(f64, f64)>,
}

impl PacCheck {
    /// Starts whose reported outcome or bound lies below the observed failures (empty:
    /// it held).
    pub fn violated(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let initial_below = match self.initial {
            // An exact "stays" says no run from the point fails.
            Some(FromInitial::Exact { leaves, failures }) => !leaves && failures > 0.0,
            Some(FromInitial::Bound {
                bound,
                failures_lower,
            }) => bound < failures_lower,
            None => false,
        };
        if initial_below {
            out.push("initial");
        }
        if self.domain.is_some_and(|(bound, lo)| bound < lo) {
            out.push("domain");
        }
        out
    }

    /// An exact "leaves" whose runs from the point all succeed: the validation's integrator
    /// and the closed loop's finer one part ways (not a failure of the certificate).
    pub fn differs(&self) -> bool {
        matches!(
            self.initial,
            Some(FromInitial::Exact {
                leaves: true,
                failures
            }) if failures == 0.0
        )
    }

    /// `holds`, or the starts where the outcome or bound lies below the observed failures.
    pub fn text(&self) -> String {
        let v = self.violated();
        if !v.is_empty() {
            format!("below failures: {}", v.join(", "))
        } else if self.differs() {
            "holds; the runs from the point do not leave".into()
        } else {
            "holds".into()
        }
    }
}

impl RowResult {
    /// The certificate against the closed loop, when the row has both.
    pub fn pac_check(&self) -> Option<PacCheck> {
        let audit = &self.sampled.as_ref()?.audit;
        fn runs(m: Option<&MonteCarlo>) -> Option<&MonteCarlo> {
            m.filter(|m| m.runs > 0)
        }
        let failure_lo = |m: &MonteCarlo| 1.0 - m.success_interval.1;
        let initial = match (&audit.from_point, runs(self.mc.as_ref())) {
            (Some(point), Some(m)) => Some(FromInitial::Exact {
                leaves: point.leaves(),
                failures: 1.0 - m.success(),
            }),
            (None, Some(m)) => audit.pac.as_ref().map(|c| FromInitial::Bound {
                bound: c.violation_upper,
                failures_lower: failure_lo(m),
            }),
            (_, None) => None,
        };
        let domain = audit
            .pac_domain
            .as_ref()
            .zip(runs(self.stress.as_ref()))
            .map(|(c, m)| (c.violation_upper, failure_lo(m)));
        let check = PacCheck { initial, domain };
        (check.initial.is_some() || check.domain.is_some()).then_some(check)
    }

    /// What the row carries of the runs from I: `exact` (a one-point I, its trajectory
    /// followed), `bound` (states uniform in I's cells), `bound, first step in I` (where I
    /// does not fill its cells), or `None` without a certificate.
    pub fn pac_from_initial(&self) -> Option<&'static str> {
        let audit = &self.sampled.as_ref()?.audit;
        if audit.from_point.is_some() {
            return Some("exact");
        }
        audit.pac.as_ref().map(|c| {
            if c.first_step_pairs > 0 {
                "bound, first step in I"
            } else {
                "bound"
            }
        })
    }

    /// The sweep setting as one cell of a table: `name = value; name = value`.
    pub fn setting_text(&self) -> String {
        self.setting
            .iter()
            .map(|(n, v)| format!("{n} = {v}"))
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// What a sampled row adds: its settings, the audit, and the growth-bound abstraction with
/// the same actions that the audit compared it with.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampledSummary {
    pub samples: u32,
    pub seed: u64,
    pub policy: String,
    pub corners: bool,
    pub validation_samples_per_pair: u32,
    /// Under `avoid`: (sample, timestep) pairs of the build whose sample met an obstacle
    /// before the timestep (each made its action unavailable).
    #[serde(default)]
    pub crossed_samples: u64,
    pub audit: SampledAudit,
    pub gb_build_s: f64,
    pub gb_transitions: u64,
    /// The growth-bound abstraction's own guarantee with the same actions.
    pub gb_guarantee: Option<f64>,
    pub audit_s: f64,
}

fn ignore_name() -> String {
    "ignore".into()
}

/// The CSV columns, in order. Later stages add columns; these are never renamed.
/// A published table entry: a number, or the word "infeasible".
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(untagged)]
pub enum PaperValue {
    Value(f64),
    Word(String),
}

impl PaperValue {
    pub fn render(&self) -> String {
        match self {
            PaperValue::Value(v) => format!("{v}"),
            PaperValue::Word(w) => w.clone(),
        }
    }
}
