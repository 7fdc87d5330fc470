//! A growth-bound matrix `L(u)` written by hand elsewhere (SCOTS's `radius_post`, say), to
//! be set beside the one tempo derives from the equations.

use super::system_config::{OdeSystem, SystemConfig};
use crate::equations::expr::Expr;
use crate::equations::parse::{self, Scope};
use serde::Deserialize;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceBoundConfig {
    /// Where the matrix comes from, for the report.
    pub source: String,
    /// `L(u)` entry by entry: expressions over the inputs and the system's parameters.
    pub matrix: Vec<Vec<String>>,
    /// The inputs at which the two are compared.
    pub inputs: Vec<Vec<f64>>,
    /// Uniform samples of the state box for the largest sampled Jacobian entries.
    #[serde(default = "default_samples")]
    pub samples: u32,
    #[serde(default)]
    pub seed: u64,
}

fn default_samples() -> u32 {
    200_000
}

impl ReferenceBoundConfig {
    /// The matrix's entries parsed over the system's inputs and parameters, or the key and
    /// what is wrong.
    pub fn entries(&self, system: &SystemConfig) -> Result<Vec<Vec<Expr>>, (String, String)> {
        let SystemConfig::Ode(OdeSystem {
            states,
            inputs,
            parameters,
            ..
        }) = system
        else {
            return Err((
                "reference_bound".into(),
                "compares with a system written as equations (kind = \"ode\")".into(),
            ));
        };
        let n = states.len();
        if self.matrix.len() != n || self.matrix.iter().any(|r| r.len() != n) {
            return Err((
                "reference_bound.matrix".into(),
                format!("expected {n} rows of {n} entries, one per pair of states"),
            ));
        }
        if let Some((k, u)) = self
            .inputs
            .iter()
            .enumerate()
            .find(|(_, u)| u.len() != inputs.len() || u.iter().any(|v| !v.is_finite()))
        {
            return Err((
                format!("reference_bound.inputs[{k}]"),
                format!(
                    "expected {} finite numbers ({}), found {:?}",
                    inputs.len(),
                    inputs.join(", "),
                    u
                ),
            ));
        }
        if self.samples == 0 {
            return Err((
                "reference_bound.samples".into(),
                "at least one sample is needed".into(),
            ));
        }
        let mut scope = Scope {
            inputs: inputs.clone(),
            parameters: parameters.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            ..Scope::default()
        };
        let mut out = Vec::with_capacity(n);
        for (i, row) in self.matrix.iter().enumerate() {
            let mut parsed = Vec::with_capacity(n);
            for (j, text) in row.iter().enumerate() {
                let key = format!("reference_bound.matrix[{i}][{j}]");
                let e = parse::parse(text)
                    .and_then(|t| parse::resolve(&t, &mut scope))
                    .map_err(|e| (key, format!("`{text}`, column {}: {}", e.column, e.message)))?;
                parsed.push(e);
            }
            out.push(parsed);
        }
        Ok(out)
    }
}
