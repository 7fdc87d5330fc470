//! The `[system]` section of an experiment file: a system written as equations, with its
//! uncertainties, and the checks it passes before any work is done.

use super::given_bound::{GivenBound, GivenEntries};
use crate::abstraction::BoundScope;
use crate::equations::{Equations, Model, ModelError};
use crate::system::Uncertainty;
use serde::Deserialize;
use std::collections::BTreeMap;

/// The file's plant. `kind` names how it is written; equations (`"ode"`) are the one way
/// today, and the tag leaves room for another without breaking a file.
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SystemConfig {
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
    /// The closed-form flow, one expression per state: the state `t` seconds after the
    /// start (the states' names) under a held input. Checked before use; sampled rows and
    /// the closed loop then integrate with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow: Option<Vec<String>>,
    /// `"global"`, `"local"`, or a matrix the file gives: `{ matrix = [[...], ...] }`.
    #[serde(default)]
    pub growth_bound: GrowthBoundSetting,
    /// What the figures call a state (its name by default): `{ theta = "θ [rad]" }`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub labels: BTreeMap<String, String>,
    /// The unit the figures give the effort cost `u² τ` ("input units² · s" by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort_unit: Option<String>,
    /// `w`: an additive disturbance, `xdot = f(x, u) + d(t)` with `|d_i(t)| <= w_i`.
    #[serde(default)]
    pub disturbance: Option<Vec<f64>>,
    /// `z`: the controller reads `x + e` with `|e_i| <= z_i`.
    #[serde(default)]
    pub measurement_error: Option<Vec<f64>>,
}

/// Where growth-bound rows bound the Jacobian: derived from the equations over X or over
/// each cell's tube (`"global"`, `"local"`), or by a matrix the file gives (a table).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum GrowthBoundSetting {
    Derived(BoundScope),
    Given(Box<GivenBound>),
}

impl Default for GrowthBoundSetting {
    fn default() -> Self {
        GrowthBoundSetting::Derived(BoundScope::Global)
    }
}

impl GrowthBoundSetting {
    /// The rows' default scope.
    pub fn scope(&self) -> BoundScope {
        match self {
            GrowthBoundSetting::Derived(scope) => *scope,
            GrowthBoundSetting::Given(given) => given.scope,
        }
    }

    pub fn given(&self) -> Option<&GivenBound> {
        match self {
            GrowthBoundSetting::Derived(_) => None,
            GrowthBoundSetting::Given(given) => Some(given),
        }
    }
}

/// A string names a scope; a table gives a matrix. Written by hand so that each form's own
/// errors (an unknown scope, a missing `matrix`) reach the user with their key, where an
/// untagged enum would only say that no form matched.
impl<'de> Deserialize<'de> for GrowthBoundSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Setting;
        impl<'de> serde::de::Visitor<'de> for Setting {
            type Value = GrowthBoundSetting;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"global\", \"local\" or a table with a `matrix`")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "global" => Ok(GrowthBoundSetting::Derived(BoundScope::Global)),
                    "local" => Ok(GrowthBoundSetting::Derived(BoundScope::Local)),
                    "given" => Err(E::custom(
                        "\"given\" needs the matrix: write growth_bound = { matrix = [...] }",
                    )),
                    other => Err(E::unknown_variant(other, &["global", "local"])),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<Self::Value, A::Error> {
                GivenBound::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(|g| GrowthBoundSetting::Given(Box::new(g)))
            }
        }
        d.deserialize_any(Setting)
    }
}

/// The state and input counts a system written as equations may have: the dispatch
/// instantiates the pipeline for each pair.
pub const ODE_STATES: std::ops::RangeInclusive<usize> = 1..=6;
pub const ODE_INPUTS: std::ops::RangeInclusive<usize> = 1..=4;

impl SystemConfig {
    /// The system's name in messages: "the system of equations has 2 state dimensions".
    pub fn name(&self) -> &'static str {
        "system of equations"
    }

    fn ode(&self) -> &OdeSystem {
        let SystemConfig::Ode(ode) = self;
        ode
    }

    /// The equations, parsed, with their Jacobian. The error names the key, the expression
    /// and the column.
    pub fn equations(&self) -> Result<Model, ModelError> {
        let OdeSystem {
            states,
            inputs,
            parameters,
            definitions,
            f,
            flow,
            ..
        } = self.ode();
        Model::with_flow(
            &Equations {
                states,
                inputs,
                parameters,
                definitions,
                f,
            },
            flow.as_deref(),
        )
    }

    /// The parameters' own checks, before anything is built: the key and why it is wrong.
    pub fn check(&self) -> Result<(), (String, String)> {
        let OdeSystem {
            states,
            inputs,
            labels,
            ..
        } = self.ode();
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
        if let Some(name) = labels.keys().find(|k| !states.contains(k)) {
            return Err((
                format!("system.labels.{name}"),
                format!("labels a state, and the states are {}", states.join(", ")),
            ));
        }
        count("system.states", states.len(), &ODE_STATES)?;
        count("system.inputs", inputs.len(), &ODE_INPUTS)?;
        self.uncertainty_bounds()?;
        self.equations()
            .map(|_| ())
            .map_err(|e| (e.key.clone(), e.to_string()))
    }

    /// The names a `where` inequality may use for the states, and the named numbers it may
    /// use.
    pub fn state_names(&self) -> (Vec<String>, BTreeMap<String, f64>) {
        let ode = self.ode();
        (ode.states.clone(), ode.parameters.clone())
    }

    /// The names of the inputs, in the order of the input box's dimensions.
    pub fn input_names(&self) -> Vec<String> {
        self.ode().inputs.clone()
    }

    /// The disturbance and measurement error bounds, one per state (zeros where the file
    /// gives none), or the key and what is wrong with it.
    pub fn uncertainty_bounds(&self) -> Result<(Vec<f64>, Vec<f64>), (String, String)> {
        let OdeSystem {
            states,
            disturbance,
            measurement_error,
            ..
        } = self.ode();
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

    /// The bounds as the typed system carries them (the file's check has refused bounds of
    /// the wrong length).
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
    /// the unit of the effort cost: the file's labels, else the states' names without units.
    pub fn plane_axes(&self) -> ([String; 2], String) {
        let OdeSystem {
            states,
            labels,
            effort_unit,
            ..
        } = self.ode();
        let name = |i: usize| {
            let state = &states[i.min(states.len() - 1)];
            labels.get(state).unwrap_or(state).clone()
        };
        let unit = effort_unit.as_deref().unwrap_or("input units² · s");
        ([name(0), name(1)], unit.to_string())
    }

    /// The file's `growth_bound` setting.
    pub fn growth_bound(&self) -> BoundScope {
        self.ode().growth_bound.scope()
    }

    /// The matrix the file gives, if any.
    pub fn given_bound(&self) -> Option<&GivenBound> {
        self.ode().growth_bound.given()
    }

    /// The given matrix's entries parsed, or the key and what is wrong; `None` without one.
    pub fn given_entries(&self) -> Option<Result<GivenEntries, (String, String)>> {
        let OdeSystem {
            states,
            inputs,
            parameters,
            growth_bound,
            ..
        } = self.ode();
        let given = growth_bound.given()?;
        Some(given.entries(states.len(), inputs, parameters))
    }

    /// The same system with a row's `growth_bound` (what its controller file records). A
    /// controller file keeps the matrix: `simulate` rebuilds nothing from it, but the file
    /// says what the row was built with.
    pub fn with_growth_bound(&self, bound: BoundScope) -> Self {
        let mut out = self.clone();
        let SystemConfig::Ode(ode) = &mut out;
        match &mut ode.growth_bound {
            GrowthBoundSetting::Given(given) => given.scope = bound,
            GrowthBoundSetting::Derived(scope) => *scope = bound,
        }
        out
    }
}
