//! The disturbance signal and the measurement errors of one closed-loop run: seeded by the
//! batch seed and the run's index, so a run is the same on any thread and can be rerun.
//!
//! Three kinds of signal, by run index modulo 3, so that every batch holds all three:
//! - **constant**: one value for the whole run, each component at `-w_i`, at `+w_i` or
//!   uniform in between, a third of the time each (so the constant extremes are drawn);
//! - **switching**: a fresh uniform value in `[-w, w]` at every fine integration step;
//! - **extreme**: a random vertex of `[-w, w]` at every fine step (bang-bang).
//!
//! The measurement error is drawn at every sampling instant: a random vertex of `[-z, z]`
//! in the extreme runs, uniform otherwise. Nothing is drawn for an exact system, whose runs
//! are then the same as without this module. What the signals do not explore: a
//! disturbance that switches faster than the fine step, or one chosen adversarially from
//! the state (the growth bound covers both; a Monte Carlo cannot search for them).

use crate::abstraction::sampled::stream_seed;
use crate::grid::CellId;
use crate::system::{State, Uncertainty};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// The kinds of disturbance signal, in the order run indices cycle through them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignalKind {
    Constant,
    Switching,
    Extreme,
}

impl SignalKind {
    pub fn of_run(run: u64) -> Self {
        match run % 3 {
            0 => SignalKind::Constant,
            1 => SignalKind::Switching,
            _ => SignalKind::Extreme,
        }
    }
}

/// How the closed loop draws disturbances and measurement errors, in words (written to the
/// controller file and the report).
pub const SIGNAL_DESCRIPTION: &str = "run k draws its disturbance signal by k mod 3: constant over the run (each \
     component at -w, +w or uniform, a third each), a fresh uniform value at every fine step, or a random \
     vertex of [-w, w] at every fine step; the measurement error is drawn at every sampling instant (a vertex \
     of [-z, z] in the third kind, uniform otherwise); seeded by the batch seed and k";

/// The draws of one run.
pub struct RunNoise<const N: usize> {
    uncertainty: Uncertainty<N>,
    kind: SignalKind,
    rng: Xoshiro256PlusPlus,
    constant: State<N>,
}

impl<const N: usize> RunNoise<N> {
    /// The draws of run `run` of a batch seeded `seed`.
    pub fn new(uncertainty: Uncertainty<N>, seed: u64, run: u64) -> Self {
        let kind = SignalKind::of_run(run);
        // A stream apart from the start states' (which use the seed itself).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(
            seed ^ 0x6a09_e667_f3bc_c908,
            CellId((run & 0xffff_ffff) as u32),
            (run >> 32) as usize,
        ));
        let mut constant = [0.0; N];
        if kind == SignalKind::Constant && uncertainty.has_disturbance() {
            for (c, &w) in constant.iter_mut().zip(&uncertainty.disturbance) {
                *c = match rng.random_range(0..3u32) {
                    0 => -w,
                    1 => w,
                    _ => uniform(&mut rng, w),
                };
            }
        }
        Self {
            uncertainty,
            kind,
            rng,
            constant,
        }
    }

    pub fn kind(&self) -> SignalKind {
        self.kind
    }

    pub fn has_disturbance(&self) -> bool {
        self.uncertainty.has_disturbance()
    }

    /// The disturbance over the next fine step.
    pub fn disturbance(&mut self) -> State<N> {
        let w = self.uncertainty.disturbance;
        match self.kind {
            SignalKind::Constant => self.constant,
            SignalKind::Switching => std::array::from_fn(|i| uniform(&mut self.rng, w[i])),
            SignalKind::Extreme => std::array::from_fn(|i| vertex(&mut self.rng, w[i])),
        }
    }

    /// What the controller reads at a sampling instant where the state is `x`.
    pub fn measure(&mut self, x: &State<N>) -> State<N> {
        if !self.uncertainty.has_measurement_error() {
            return *x;
        }
        let e = self.error();
        std::array::from_fn(|i| x[i] + e[i])
    }

    /// One draw of the measurement error.
    pub fn error(&mut self) -> State<N> {
        let z = self.uncertainty.measurement_error;
        let extreme = self.kind == SignalKind::Extreme;
        std::array::from_fn(|i| {
            if extreme {
                vertex(&mut self.rng, z[i])
            } else {
                uniform(&mut self.rng, z[i])
            }
        })
    }
}

/// Uniform in `[-w, w]`.
fn uniform(rng: &mut Xoshiro256PlusPlus, w: f64) -> f64 {
    let t: f64 = rng.random();
    w * (2.0 * t - 1.0)
}

/// `-w` or `w`, each with probability one half.
fn vertex(rng: &mut Xoshiro256PlusPlus, w: f64) -> f64 {
    if rng.random::<bool>() { w } else { -w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_stay_in_their_bounds_and_reach_the_extremes() {
        let u = Uncertainty {
            disturbance: [0.5, 0.0],
            measurement_error: [0.1, 0.2],
        };
        let mut hit_extreme = [false; 3];
        for run in 0..30 {
            let mut noise = RunNoise::new(u, 7, run);
            let first = noise.disturbance();
            for _ in 0..50 {
                let d = noise.disturbance();
                assert!(d[0].abs() <= 0.5 && d[1] == 0.0);
                if noise.kind() == SignalKind::Constant {
                    assert_eq!(d, first);
                }
                if d[0].abs() == 0.5 {
                    hit_extreme[run as usize % 3] = true;
                }
                let m = noise.measure(&[1.0, 2.0]);
                assert!((m[0] - 1.0).abs() <= 0.1 + 1e-15 && (m[1] - 2.0).abs() <= 0.2 + 1e-15);
            }
        }
        // Constant runs draw the extremes a third of the time, extreme runs always.
        assert!(hit_extreme[0] && hit_extreme[2] && !hit_extreme[1]);
        // Seeded: the same run draws the same signal.
        let a: Vec<_> = (0..5)
            .map(|_| RunNoise::new(u, 3, 4).disturbance())
            .collect();
        assert!(a.windows(2).all(|p| p[0] == p[1]));
    }
}
