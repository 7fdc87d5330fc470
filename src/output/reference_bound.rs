//! The report's comparison of a derived growth bound with a hand-written one, entry by
//! entry, against the largest Jacobian entries sampled over the state box: an entry of
//! either matrix below the sampled one cannot be a bound (Reissig et al., Definition
//! VIII.2: `L_ii >= sup df_i/dx_i`, `L_ij >= sup |df_i/dx_j|`).

use crate::equations::Model;
use crate::equations::eval::eval;
use crate::interval::{Interval, intervals};
use crate::plan::reference_bound::ReferenceBoundConfig;
use crate::plan::schema::ExperimentConfig;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::fmt::Write as _;

/// The largest sampled `df_i/dx_i` and `|df_i/dx_j|` over `samples` uniform points of the
/// box `[lower, upper]` at input `u`.
pub fn sampled_jacobian_sup(
    model: &Model,
    lower: &[f64],
    upper: &[f64],
    u: &[f64],
    samples: u32,
    seed: u64,
) -> Vec<Vec<f64>> {
    let n = model.states.len();
    let mut sup = vec![vec![f64::NEG_INFINITY; n]; n];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = vec![0.0; n];
    for _ in 0..samples {
        for i in 0..n {
            let t: f64 = rng.random();
            x[i] = lower[i] + t * (upper[i] - lower[i]);
        }
        let jacobian = model.jacobian_at(&x, u);
        for i in 0..n {
            for j in 0..n {
                let d = jacobian[i][j];
                let d = if i == j { d } else { d.abs() };
                sup[i][j] = sup[i][j].max(d);
            }
        }
    }
    sup
}

/// The markdown section, or `None` without a `[reference_bound]`.
pub fn reference_bound_section(config: &ExperimentConfig) -> Option<String> {
    let reference: &ReferenceBoundConfig = config.reference_bound.as_ref()?;
    let model = config.system.equations()?.ok()?;
    let entries = reference.entries(&config.system).ok()?;
    let (lower, upper) = config.state.cell_box();
    let (lower, upper) = (&lower, &upper);
    let states = intervals(lower, upper);
    let n = model.states.len();
    let mut out = format!(
        "Growth bound `L(u)` over X: derived from the equations (tempo) beside {} \
         (reference), and the largest entry of {} sampled Jacobians over X (sampled: \
         `df_i/dx_i` on the diagonal, `|df_i/dx_j|` off it). An entry marked **!** lies \
         below the sampled one, so it is not a bound.\n\n",
        reference.source, reference.samples
    );
    let mut below = [0usize; 2];
    for (k, u) in reference.inputs.iter().enumerate() {
        let point: Vec<Interval> = u.iter().map(|&v| Interval::point(v)).collect();
        let derived = match model.growth_bound(&states, &point) {
            Ok(l) => l,
            Err(e) => {
                let _ = writeln!(out, "At input {u:?} the derived bound failed: {e}.\n");
                continue;
            }
        };
        let sampled = sampled_jacobian_sup(
            &model,
            lower,
            upper,
            u,
            reference.samples,
            reference.seed + k as u64,
        );
        let named: Vec<String> = model
            .inputs
            .iter()
            .zip(u)
            .map(|(name, v)| format!("{name} = {v}"))
            .collect();
        let _ = writeln!(out, "Input {}:\n", named.join(", "));
        out += "| entry | tempo | reference | sampled |\n| --- | --- | --- | --- |\n";
        for i in 0..n {
            for j in 0..n {
                let r = eval(&entries[i][j], &[], u);
                let s = sampled[i][j];
                let mark = |v: f64, which: usize, below: &mut [usize; 2]| {
                    if v < s {
                        below[which] += 1;
                        format!("{v:.6e} **!**")
                    } else {
                        format!("{v:.6e}")
                    }
                };
                let t = mark(derived[i][j], 0, &mut below);
                let r = mark(r, 1, &mut below);
                let _ = writeln!(
                    out,
                    "| L[{}][{}] ({} / {}) | {t} | {r} | {s:.6e} |",
                    i, j, model.states[i], model.states[j]
                );
            }
        }
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "Entries below the sampled Jacobian: {} of tempo's, {} of the reference's, over {} \
         inputs.\n",
        below[0],
        below[1],
        reference.inputs.len()
    );
    Some(out)
}
