//! What a row under `[integration] method = "validated"` needs, checked before any work: the
//! validated builder proves its successors only for what it encloses, and a setting it
//! cannot enclose is refused here, naming the key, rather than building a row whose
//! "rigorous" would be false.

use super::load::Experiment;
use super::row_plan::RowPlan;
use super::schema::ConfigError;
use crate::abstraction::BoundScope;
use crate::equations::Model;
use crate::integrate::IntegrationMethod;

pub(super) fn check_validated_rows<const N: usize, const M: usize>(
    exp: &Experiment,
    model: &Model,
    rows: &[RowPlan<N, M>],
) -> Result<(), ConfigError> {
    let c = &exp.config;
    let validated: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].integration == IntegrationMethod::Validated)
        .collect();
    let Some(&first) = validated.first() else {
        return Ok(());
    };
    // Where the method was set: the row's own key, else the file's.
    let method_key = |i: usize| {
        if c.rows[i]
            .integration
            .as_ref()
            .and_then(|o| o.method)
            .is_some()
        {
            exp.row_key(i, "integration.method")
        } else {
            "integration.method".to_string()
        }
    };
    if rows[first].periodic.iter().any(|&p| p) {
        return Err(exp.invalid(
            "state.periodic",
            format!(
                "`{}` = \"validated\" does not handle a periodic state yet (its boxes are \
                 not wrapped); use \"rk4\"",
                method_key(first)
            ),
        ));
    }
    let tape = model.taylor_tape();
    if let Some(expr) = tape.without_series() {
        return Err(exp.invalid(
            "system.f",
            format!(
                "`{expr}` has no Taylor series in the validated mode (`{}`); write sinc(z) \
                 as sin(z) / z, or use \"rk4\"",
                method_key(first)
            ),
        ));
    }
    for &i in &validated {
        let row = &rows[i];
        if row.growth_bound != BoundScope::Global {
            let key = if c.rows[i].growth_bound.is_some() {
                exp.row_key(i, "growth_bound")
            } else {
                "system.growth_bound".to_string()
            };
            return Err(exp.invalid(
                key,
                format!(
                    "is `{}` for row `{}`, which `{}` makes validated: a validated row bounds \
                     the Jacobian over the enclosure of each step's trajectories, always; \
                     leave `growth_bound` at its default",
                    row.growth_bound.name(),
                    row.label,
                    method_key(i)
                ),
            ));
        }
    }
    Ok(())
}
