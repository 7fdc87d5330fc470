//! A growth-bound matrix `L(u)` the file gives (`[system] growth_bound = { matrix = ... }`),
//! as SCOTS and Dionysos users bring one written by hand: its entries parsed over the inputs
//! and parameters, and the check every use of it passes, against the bound derived from the
//! equations and against sampled Jacobians. An entry below a sampled Jacobian entry cannot be
//! a bound (Reissig et al., Definition VIII.2: `L_ii >= sup df_i/dx_i`,
//! `L_ij >= sup |df_i/dx_j|`); one below the derived entry only is not proved.

use crate::abstraction::BoundScope;
use crate::equations::Model;
use crate::equations::eval::eval;
use crate::equations::expr::Expr;
use crate::equations::parse::{self, Scope};
use crate::interval::{Interval, intervals};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A given matrix's entries, row by row, parsed.
pub type GivenEntries = Vec<Vec<Expr>>;

/// The file's matrix and how it is used and checked.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GivenBound {
    /// `L(u)` entry by entry: expressions over the inputs and the system's parameters.
    pub matrix: Vec<Vec<String>>,
    /// Where the matrix comes from, for the report.
    #[serde(default)]
    pub source: Option<String>,
    /// Where growth-bound rows bound the Jacobian: `"given"` (this matrix, the default), or
    /// `"global"` / `"local"` (derived; the matrix is then only compared in the report).
    #[serde(default = "given_scope")]
    pub scope: BoundScope,
    /// Inputs at which the report sets the matrix beside the derived and sampled ones,
    /// besides the rows' own inputs, at which it is always checked.
    #[serde(default)]
    pub inputs: Vec<Vec<f64>>,
    /// Uniform samples of the state box per checked input.
    #[serde(default = "default_samples")]
    pub samples: u32,
    #[serde(default)]
    pub seed: u64,
}

fn given_scope() -> BoundScope {
    BoundScope::Given
}

fn default_samples() -> u32 {
    20_000
}

/// What the check found, worst first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Every entry is at least the derived one: the matrix bounds the Jacobian over X.
    Proved,
    /// Some entry is below the derived one but none below a sampled Jacobian entry.
    NotProved,
    /// Some entry is below a sampled Jacobian entry: not a bound, the row is unsound.
    Unsound,
}

impl Verdict {
    /// How `rows.csv` and the console name a row that uses the matrix.
    pub fn row_label(self) -> &'static str {
        match self {
            Verdict::Proved => "given (proved)",
            Verdict::NotProved => "given (not proved)",
            Verdict::Unsound => "given (unsound)",
        }
    }
}

/// One entry at one input.
#[derive(Clone, Debug, PartialEq)]
pub struct EntryCheck {
    pub row: usize,
    pub column: usize,
    pub given: f64,
    /// `None` where the derived bound fails at this input.
    pub derived: Option<f64>,
    pub sampled: f64,
}

impl EntryCheck {
    pub fn below_sampled(&self) -> bool {
        self.given < self.sampled
    }

    pub fn below_derived(&self) -> bool {
        self.derived.is_none_or(|d| self.given < d)
    }
}

/// The matrix checked at a list of inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundCheck {
    /// Per input, its entries row by row.
    pub at: Vec<(Vec<f64>, Vec<EntryCheck>)>,
}

impl BoundCheck {
    pub fn verdict(&self) -> Verdict {
        let entries = || self.at.iter().flat_map(|(_, e)| e);
        if entries().any(EntryCheck::below_sampled) {
            Verdict::Unsound
        } else if entries().any(EntryCheck::below_derived) {
            Verdict::NotProved
        } else {
            Verdict::Proved
        }
    }

    /// The first entry below a sampled Jacobian entry, with its input.
    pub fn first_below_sampled(&self) -> Option<(&[f64], &EntryCheck)> {
        self.at.iter().find_map(|(u, e)| {
            e.iter()
                .find(|c| c.below_sampled())
                .map(|c| (u.as_slice(), c))
        })
    }
}

impl GivenBound {
    /// The entries parsed over the inputs and parameters, for `states` states, or the key
    /// (inside `[system]`) and what is wrong.
    pub fn entries(
        &self,
        states: usize,
        inputs: &[String],
        parameters: &BTreeMap<String, f64>,
    ) -> Result<Vec<Vec<Expr>>, (String, String)> {
        let key = |rest: &str| format!("system.growth_bound.{rest}");
        if self.matrix.len() != states || self.matrix.iter().any(|r| r.len() != states) {
            return Err((
                key("matrix"),
                format!("expected {states} rows of {states} entries, one per pair of states"),
            ));
        }
        if let Some((k, u)) = self
            .inputs
            .iter()
            .enumerate()
            .find(|(_, u)| u.len() != inputs.len() || u.iter().any(|v| !v.is_finite()))
        {
            return Err((
                key(&format!("inputs[{k}]")),
                format!(
                    "expected {} finite numbers ({}), found {u:?}",
                    inputs.len(),
                    inputs.join(", ")
                ),
            ));
        }
        if self.samples == 0 {
            return Err((key("samples"), "at least one sample is needed".into()));
        }
        let mut scope = Scope {
            inputs: inputs.to_vec(),
            parameters: parameters.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            ..Scope::default()
        };
        self.matrix
            .iter()
            .enumerate()
            .map(|(i, row)| {
                row.iter()
                    .enumerate()
                    .map(|(j, text)| {
                        parse::parse(text)
                            .and_then(|t| parse::resolve(&t, &mut scope))
                            .map_err(|e| {
                                (
                                    key(&format!("matrix[{i}][{j}]")),
                                    format!("`{text}`, column {}: {}", e.column, e.message),
                                )
                            })
                    })
                    .collect()
            })
            .collect()
    }
}

/// `L(u)` of the parsed `entries` at input `u`, or the entry that is not a finite number.
pub fn given_at(entries: &[Vec<Expr>], u: &[f64]) -> Result<Vec<Vec<f64>>, (usize, usize, f64)> {
    entries
        .iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, e)| {
                    let v = eval(e, &[], u);
                    if v.is_finite() { Ok(v) } else { Err((i, j, v)) }
                })
                .collect()
        })
        .collect()
}

/// The matrix against the derived bound over the box `[lower, upper]` and against the
/// largest of `samples` sampled Jacobian entries there, at each of `inputs`. The caller has
/// checked with [`given_at`] that every entry is finite at them.
pub fn check(
    model: &Model,
    entries: &[Vec<Expr>],
    (lower, upper): (&[f64], &[f64]),
    inputs: &[Vec<f64>],
    samples: u32,
    seed: u64,
) -> BoundCheck {
    let states = intervals(lower, upper);
    // Each input on its own seed, so the inputs run in parallel and the result does not
    // depend on the threads.
    let at = inputs
        .par_iter()
        .enumerate()
        .map(|(k, u)| {
            let point: Vec<Interval> = u.iter().map(|&v| Interval::point(v)).collect();
            let derived = model.growth_bound(&states, &point).ok();
            let sampled =
                model.sampled_jacobian_sup(lower, upper, u, samples, seed.wrapping_add(k as u64));
            let given = given_at(entries, u)
                .unwrap_or_else(|_| vec![vec![f64::NEG_INFINITY; entries.len()]; entries.len()]);
            let n = entries.len();
            let checks = (0..n * n)
                .map(|e| {
                    let (i, j) = (e / n, e % n);
                    EntryCheck {
                        row: i,
                        column: j,
                        given: given[i][j],
                        derived: derived.as_ref().map(|d| d[i][j]),
                        sampled: sampled[i][j],
                    }
                })
                .collect();
            (u.clone(), checks)
        })
        .collect();
    BoundCheck { at }
}
