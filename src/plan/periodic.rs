//! `[state] periodic = { theta = [-pi, pi] }`, checked: which states wrap, and everything a
//! wrapping state needs before any work is done.
//!
//! - The field repeats over the period, which tempo tests on the equations: trajectories are integrated in unwrapped coordinates and the Jacobian is
//!   bounded over one period, which is sound only for a field with that period.
//! - The period is the state box along that state, written the same in both places.
//! - The grid cuts the period into whole cells (`grid = "box"`): SCOTS's points at
//!   multiples of eta need not tile a period.
//! - Every set lies inside the period along it; a set across the seam is written as two.

use super::load::Experiment;
use super::schema::ConfigError;
use super::scots_grid::GridPlacement;
use crate::equations::Model;
use crate::geometry::Hyperbox;
use crate::interval::intervals;
use crate::spec::ReachAvoid;

/// The key of the table.
const KEY: &str = "state.periodic";

/// Per state, whether it wraps; refused with the key and the reason where the file's
/// `[state] periodic` cannot hold.
pub fn periodic_dims<const N: usize, const M: usize>(
    exp: &Experiment,
    domain: &Hyperbox<N>,
    input_box: &Hyperbox<M>,
    model: &Model,
) -> Result<[bool; N], ConfigError> {
    let c = &exp.config;
    let mut periodic = [false; N];
    if c.state.periodic.is_empty() {
        return Ok(periodic);
    }
    if c.state.grid != GridPlacement::Box {
        return Err(exp.invalid(
            KEY,
            "periodic states need `state.grid = \"box\"`: SCOTS's points at multiples of the \
             cell size need not cut a period into whole cells",
        ));
    }
    let (names, _) = c.system.state_names();
    for (name, ends) in &c.state.periodic {
        let key = format!("{KEY}.{name}");
        let Some(d) = names.iter().position(|s| s == name) else {
            return Err(exp.invalid(
                key,
                format!(
                    "`{name}` is not a state; the states are {}",
                    names.join(", ")
                ),
            ));
        };
        let &[lo, hi] = ends.as_slice() else {
            return Err(exp.invalid(
                key,
                format!("expected [lower, upper], found {} values", ends.len()),
            ));
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(exp.invalid(
                key,
                format!("the period [{lo}, {hi}] must be finite with lower below upper"),
            ));
        }
        if (lo, hi) != (domain.lower[d], domain.upper[d]) {
            return Err(exp.invalid(
                key,
                format!(
                    "the period [{lo}, {hi}] must be the state box along `{name}`, \
                     state.lower[{d}] and state.upper[{d}], which are [{}, {}]",
                    domain.lower[d], domain.upper[d]
                ),
            ));
        }
        let x = intervals(&domain.lower, &domain.upper);
        let u = intervals(&input_box.lower, &input_box.upper);
        if let Some(found) = model.not_periodic(d, hi - lo, &x, &u) {
            return Err(exp.invalid(
                key,
                format!(
                    "f[{i}] = `{text}` does not repeat over the period {period}: at {name} = \
                     {at} it is {here:e}, one period on {on:e}. A periodic state needs a \
                     field with that period",
                    i = found.component,
                    text = model.f_text[found.component],
                    period = hi - lo,
                    at = found.x[d],
                    here = found.here,
                    on = found.one_period_on,
                ),
            ));
        }
        periodic[d] = true;
    }
    Ok(periodic)
}

/// Refuses a row whose own state box moves a period, or a set that reaches past one.
pub fn check_periods<const N: usize>(
    exp: &Experiment,
    periodic: &[bool; N],
    file_domain: &Hyperbox<N>,
    state_key: &str,
    domain: &Hyperbox<N>,
    spec_key: &str,
    spec: &ReachAvoid<N>,
) -> Result<(), ConfigError> {
    for d in (0..N).filter(|&d| periodic[d]) {
        if (domain.lower[d], domain.upper[d]) != (file_domain.lower[d], file_domain.upper[d]) {
            return Err(exp.invalid(
                format!("{state_key}.lower"),
                format!(
                    "dimension {d} is periodic: a row's state box must keep its period \
                     [{}, {}]",
                    file_domain.lower[d], file_domain.upper[d]
                ),
            ));
        }
        let inside =
            |b: &Hyperbox<N>| domain.lower[d] <= b.lower[d] && b.upper[d] <= domain.upper[d];
        let named = std::iter::once(("initial".to_string(), &spec.initial))
            .chain(
                spec.targets
                    .iter()
                    .enumerate()
                    .map(|(k, t)| (format!("targets[{k}]"), t)),
            )
            .chain(
                spec.obstacles
                    .iter()
                    .enumerate()
                    .map(|(k, o)| (format!("obstacles[{k}]"), o)),
            );
        for (name, b) in named {
            if !inside(b) {
                return Err(exp.invalid(
                    format!("{spec_key}.{name}"),
                    format!(
                        "{b} reaches past the period [{}, {}] of dimension {d}: write a set \
                         across the seam as two boxes, one on each side",
                        domain.lower[d], domain.upper[d]
                    ),
                ));
            }
        }
    }
    Ok(())
}
