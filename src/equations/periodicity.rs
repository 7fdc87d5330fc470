//! Whether a field repeats over a state's period: what a periodic state needs for its
//! trajectories to be integrated in unwrapped coordinates and its bounds taken over one
//! period.
//!
//! The test is sampled, not proved: `f(x + P e_d, u)` against `f(x, u)` at seeded points of
//! `X x U`, with a tolerance for the rounding of `x + P` and of the two evaluations. A field
//! that is periodic passes; one that is not (`theta` itself, `sin(theta / 2)` over
//! `[-pi, pi]`, a period typed short) fails at almost every sample.

use super::Model;
use super::tape::Tape;
use crate::interval::Interval;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// Points of `X x U` the test draws.
pub const PERIODICITY_SAMPLES: usize = 512;
/// Relative tolerance of a difference, against `1 + |f(x)| + |f(x + P)|`.
const TOLERANCE: f64 = 1e-9;

/// A point where the field differs one period on.
#[derive(Clone, Debug, PartialEq)]
pub struct NotPeriodic {
    /// The component of `f` that differs.
    pub component: usize,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    /// `f_i(x)` and `f_i(x + P e_d)`.
    pub here: f64,
    pub one_period_on: f64,
}

impl Model {
    /// The first sampled point where `f` differs after adding `period` to state `dim`, or
    /// `None` where it repeats at every sample ([`PERIODICITY_SAMPLES`] seeded points).
    pub fn not_periodic(
        &self,
        dim: usize,
        period: f64,
        x: &[Interval],
        u: &[Interval],
    ) -> Option<NotPeriodic> {
        let tape = Tape::new(&self.f);
        let n = self.f.len();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x7e71_0d1c ^ dim as u64);
        let mut draw = |b: &[Interval]| -> Vec<f64> {
            b.iter()
                .map(|i| i.lo + (i.hi - i.lo) * rng.random::<f64>())
                .collect()
        };
        let (mut here, mut on) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..PERIODICITY_SAMPLES {
            let point = draw(x);
            let input = draw(u);
            let terms = tape.terms(&input);
            tape.eval(&point, &input, &terms, &mut here);
            let mut shifted = point.clone();
            shifted[dim] += period;
            tape.eval(&shifted, &input, &terms, &mut on);
            let differs = (0..n).find(|&i| {
                let (a, b) = (here[i], on[i]);
                // NaN on one side only, or a difference above the rounding.
                a.is_nan() != b.is_nan() || (a - b).abs() > TOLERANCE * (1.0 + a.abs() + b.abs())
            });
            if let Some(i) = differs {
                return Some(NotPeriodic {
                    component: i,
                    x: point,
                    u: input,
                    here: here[i],
                    one_period_on: on[i],
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::Equations;
    use std::collections::BTreeMap;
    use std::f64::consts::PI;

    fn model(f: &[&str]) -> Model {
        let states = vec!["x".to_string(), "theta".to_string()];
        let inputs = vec!["u".to_string()];
        let f: Vec<String> = f.iter().map(|s| s.to_string()).collect();
        Model::new(&Equations {
            states: &states,
            inputs: &inputs,
            parameters: &BTreeMap::new(),
            definitions: &BTreeMap::new(),
            f: &f,
        })
        .unwrap()
    }

    #[test]
    fn a_field_that_repeats_passes_and_one_that_does_not_is_caught() {
        let x = [Interval::new(0.0, 1.0), Interval::new(-PI, PI)];
        let u = [Interval::new(-1.0, 1.0)];
        let unicycle = model(&["u * cos(theta)", "u + 100 * sin(3 * theta) * x"]);
        assert_eq!(unicycle.not_periodic(1, 2.0 * PI, &x, &u), None);
        for bad in ["theta", "sin(theta / 2)", "u * x"] {
            let m = model(&["cos(theta)", bad]);
            let period = if bad == "u * x" { 1.0 } else { 2.0 * PI };
            let dim = if bad == "u * x" { 0 } else { 1 };
            let found = m.not_periodic(dim, period, &x, &u).expect(bad);
            assert_eq!(found.component, 1, "{bad}");
        }
        // A period typed short (3.14159 for pi) is caught too.
        let short = model(&["cos(theta)", "sin(theta)"]);
        let typed = "3.14159".parse::<f64>().unwrap();
        assert!(short.not_periodic(1, 2.0 * typed, &x, &u).is_some());
    }
}
