//! The `[system]` section of an experiment file: a built-in plant or a system written as
//! equations, with its uncertainties, and the checks it passes before any work is done.

use crate::abstraction::BoundScope;
use crate::equations::{Equations, Model, ModelError};
use crate::system::Uncertainty;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SystemConfig {
    Pendulum {
        g: f64,
        l: f64,
        #[serde(default)]
        jacobian_bound: JacobianBoundConfig,
        /// Where growth-bound rows bound the Jacobian: `"global"` (over X) or `"local"`
        /// (over each cell's reach tube).
        #[serde(default)]
        growth_bound: BoundScope,
    },
    Vehicle {
        #[serde(default)]
        growth_bound: BoundScope,
    },
    /// A system written as equations: `xdot_i = f[i](states, inputs)`.
    Ode(OdeSystem),
}

/// A system written as equations, as the file's `[system]` gives it (with `kind = "ode"`).
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OdeSystem {
    /// State names, in the order of the state box's dimensions (1 to 6).
    pub states: Vec<String>,
    /// Input names, in the order of the input box's dimensions (1 to 4).
    pub inputs: Vec<String>,
    /// Named numbers the expressions may use.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Named sub-expressions; one may use another that does not use it back.
    #[serde(default)]
    pub definitions: BTreeMap<String, String>,
    /// One expression per state.
    pub f: Vec<String>,
    #[serde(default)]
    pub growth_bound: BoundScope,
    /// `w`: an additive disturbance, `xdot = f(x, u) + d(t)` with `|d_i(t)| <= w_i`.
    #[serde(default)]
    pub disturbance: Option<Vec<f64>>,
    /// `z`: the controller reads `x + e` with `|e_i| <= z_i`.
    #[serde(default)]
    pub measurement_error: Option<Vec<f64>>,
}

/// The state and input counts a system written as equations may have: the dispatch
/// instantiates the pipeline for each pair.
pub const ODE_STATES: std::ops::RangeInclusive<usize> = 1..=6;
pub const ODE_INPUTS: std::ops::RangeInclusive<usize> = 1..=4;

impl SystemConfig {
    /// The system's name in messages: "the pendulum has 2 state dimensions".
    pub fn name(&self) -> &'static str {
        match self {
            SystemConfig::Pendulum { .. } => "pendulum",
            SystemConfig::Vehicle { .. } => "vehicle",
            SystemConfig::Ode(_) => "system of equations",
        }
    }

    /// The equations of an `ode` system, parsed, with its Jacobian; `None` for a built-in
    /// system. The error names the key, the expression and the column.
    pub fn equations(&self) -> Option<Result<Model, ModelError>> {
        match self {
            SystemConfig::Ode(OdeSystem {
                states,
                inputs,
                parameters,
                definitions,
                f,
                ..
            }) => Some(Model::new(&Equations {
                states,
                inputs,
                parameters,
                definitions,
                f,
            })),
            _ => None,
        }
    }

    /// The parameters' own checks, before anything is built: the key and why it is wrong.
    pub fn check(&self) -> Result<(), (String, String)> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((
                    key.to_string(),
                    format!("must be positive and finite, found {v}"),
                ))
            }
        };
        match self {
            SystemConfig::Pendulum { g, l, .. } => {
                positive("system.g", *g)?;
                positive("system.l", *l)
            }
            SystemConfig::Vehicle { .. } => Ok(()),
            SystemConfig::Ode(OdeSystem { states, inputs, .. }) => {
                let count = |key: &str, n: usize, range: &std::ops::RangeInclusive<usize>| {
                    if range.contains(&n) {
                        Ok(())
                    } else {
                        Err((
                            key.to_string(),
                            format!("{n} names: tempo runs {} to {}", range.start(), range.end()),
                        ))
                    }
                };
                count("system.states", states.len(), &ODE_STATES)?;
                count("system.inputs", inputs.len(), &ODE_INPUTS)?;
                self.uncertainty_bounds()?;
                match self.equations() {
                    Some(Err(e)) => Err((e.key.clone(), e.to_string())),
                    _ => Ok(()),
                }
            }
        }
    }

    /// The names a `where` inequality may use for the states, and the named numbers it may
    /// use.
    pub fn state_names(&self) -> (Vec<String>, BTreeMap<String, f64>) {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        match self {
            SystemConfig::Pendulum { .. } => (names(&["theta", "omega"]), BTreeMap::new()),
            SystemConfig::Vehicle { .. } => (names(&["x", "y", "theta"]), BTreeMap::new()),
            SystemConfig::Ode(OdeSystem {
                states, parameters, ..
            }) => (states.clone(), parameters.clone()),
        }
    }

    /// The names of the inputs, in the order of the input box's dimensions.
    pub fn input_names(&self) -> Vec<String> {
        match self {
            SystemConfig::Pendulum { .. } => vec!["u".into()],
            SystemConfig::Vehicle { .. } => vec!["u1".into(), "u2".into()],
            SystemConfig::Ode(OdeSystem { inputs, .. }) => inputs.clone(),
        }
    }

    /// The disturbance and measurement error bounds, one per state (zeros where the file
    /// gives none), or the key and what is wrong with it.
    pub fn uncertainty_bounds(&self) -> Result<(Vec<f64>, Vec<f64>), (String, String)> {
        let SystemConfig::Ode(OdeSystem {
            states,
            disturbance,
            measurement_error,
            ..
        }) = self
        else {
            return Ok((Vec::new(), Vec::new()));
        };
        let bound = |key: &str, given: &Option<Vec<f64>>| -> Result<Vec<f64>, (String, String)> {
            let Some(v) = given else {
                return Ok(vec![0.0; states.len()]);
            };
            if v.len() != states.len() {
                return Err((
                    key.to_string(),
                    format!("{} numbers for {} states", v.len(), states.len()),
                ));
            }
            if let Some(bad) = v.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
                return Err((
                    key.to_string(),
                    format!("every bound must be finite and not negative, found {bad}"),
                ));
            }
            Ok(v.clone())
        };
        Ok((
            bound("system.disturbance", disturbance)?,
            bound("system.measurement_error", measurement_error)?,
        ))
    }

    /// The bounds as the typed system carries them (zeros for a built-in system; the file's
    /// check has refused bounds of the wrong length).
    pub fn uncertainty<const N: usize>(&self) -> Uncertainty<N> {
        match self.uncertainty_bounds() {
            Ok((w, z)) if w.len() == N && z.len() == N => Uncertainty {
                disturbance: std::array::from_fn(|i| w[i]),
                measurement_error: std::array::from_fn(|i| z[i]),
            },
            _ => Uncertainty::none(),
        }
    }

    /// What the figures call the state plane's axes (dimensions 0 and 1), with units, and
    /// the unit of the effort cost.
    pub fn plane_axes(&self) -> ([String; 2], String) {
        let owned =
            |[a, b]: [&str; 2], unit: &str| ([a.to_string(), b.to_string()], unit.to_string());
        match self {
            SystemConfig::Pendulum { .. } => owned(["θ [rad]", "ω [rad/s]"], "rad²/s³"),
            SystemConfig::Vehicle { .. } => owned(["x [m]", "y [m]"], "(m/s)²·s"),
            // The file's names, without units (the file gives none).
            SystemConfig::Ode(OdeSystem { states, .. }) => {
                let name = |i: usize| states[i.min(states.len() - 1)].clone();
                ([name(0), name(1)], "input units² · s".to_string())
            }
        }
    }

    /// The file's `growth_bound` setting.
    pub fn growth_bound(&self) -> BoundScope {
        match self {
            SystemConfig::Pendulum { growth_bound, .. }
            | SystemConfig::Vehicle { growth_bound }
            | SystemConfig::Ode(OdeSystem { growth_bound, .. }) => *growth_bound,
        }
    }

    /// The same system with a row's `growth_bound` (what its controller file records).
    pub fn with_growth_bound(&self, bound: BoundScope) -> Self {
        let mut out = self.clone();
        match &mut out {
            SystemConfig::Pendulum { growth_bound, .. }
            | SystemConfig::Vehicle { growth_bound }
            | SystemConfig::Ode(OdeSystem { growth_bound, .. }) => *growth_bound = bound,
        }
        out
    }
}

#[derive(Clone, Copy, Debug, Default, Deserialize, serde::Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum JacobianBoundConfig {
    #[default]
    Exact,
    Transposed,
}
