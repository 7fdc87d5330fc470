//! `tempo bench`: the performance targets, each measured on the code path the
//! experiments run (the same builders, synthesis and Monte Carlo), on problems defined in
//! `experiments/bench_*.toml`. Each target runs in a process of its own so that its peak
//! memory (`VmHWM`) is its own.

mod hand_written;
mod problems;
mod targets;
mod validated;

pub use problems::{
    SCALING_CELLS, build_row, build_row_under, pendulum_problem, pendulum_system, scaled_vehicle,
    solve_time, vehicle_closed_loop, vehicle_problem, vehicle_system,
};
pub use targets::{ScalingPoint, reproduce_target};

use crate::plan::ConfigError;
use std::path::Path;
use std::time::Instant;
use targets::{
    GrowthBoundLimits, aircraft_target, avoid_target, equations_target, growth_bound_target,
    monte_carlo_target, pendulum_target, sampled_target, scaling_target,
};

/// One measured figure beside its target.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    pub target: String,
    pub measured: f64,
    pub limit: f64,
    pub unit: String,
    pub met: bool,
    /// What else the run saw (sizes, the other side of a ratio).
    #[serde(default)]
    pub note: String,
}

impl Measurement {
    /// A figure that must stay at or below `limit`.
    pub(crate) fn at_most(
        target: &str,
        measured: f64,
        limit: f64,
        unit: &str,
        note: String,
    ) -> Self {
        Self {
            target: target.into(),
            measured,
            limit,
            unit: unit.into(),
            met: measured <= limit,
            note,
        }
    }

    /// A figure that must reach at least `limit`.
    pub(crate) fn at_least(
        target: &str,
        measured: f64,
        limit: f64,
        unit: &str,
        note: String,
    ) -> Self {
        Self {
            met: measured >= limit,
            ..Self::at_most(target, measured, limit, unit, note)
        }
    }
}

/// The targets, in the order `tempo bench` runs them.
pub const TARGETS: [&str; 11] = [
    "reference",
    "avoid",
    "temporal",
    "sampled",
    "pendulum",
    "equations",
    "monte_carlo",
    "scaling",
    "reproduce",
    "aircraft",
    "validated",
];

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("unknown benchmark target `{0}`; the targets are {TARGETS:?}")]
    UnknownTarget(String),
    #[error("building the {0} abstraction failed: {1}")]
    Build(&'static str, String),
}

const VEHICLE_FILE: &str = "experiments/bench_vehicle.toml";
const PENDULUM_FILE: &str = "experiments/bench_pendulum.toml";

/// Peak resident memory of this process so far, in bytes (Linux; 0 elsewhere).
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_string();
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        })
        .map_or(0, |kb| kb * 1024)
}

pub(crate) fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

/// Seconds of the fastest of `repeats` runs of `f`, and its last result. The previous
/// result is dropped before each run, so that peak memory is that of one run.
pub(crate) fn best_of<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeats {
        drop(out.take());
        let started = Instant::now();
        let value = f();
        best = best.min(started.elapsed().as_secs_f64());
        out = Some(value);
    }
    (best, out.expect("at least one repeat"))
}

/// What one target process reports.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TargetReport {
    pub measurements: Vec<Measurement>,
    #[serde(default)]
    pub scaling: Vec<ScalingPoint>,
}

/// SCOTS v0.2's solve of the classic vehicle (its example at the classic settings, 91,035
/// cells x 49 inputs, the same problem as the reference row), best of four runs on the
/// machine of results/bench.md, alternating with tempo's (0.167 to 0.175 s). tempo's solve
/// counts its counters' setup; SCOTS's does not count its inverted lists, built with its
/// abstraction.
const SCOTS_REFERENCE_SOLVE_S: f64 = 0.167;

/// Runs one target in this process.
pub fn run_target(name: &str) -> Result<TargetReport, BenchError> {
    let measurements = match name {
        "reference" => growth_bound_target(
            "reference",
            0,
            GrowthBoundLimits {
                build_s: 0.20,
                solve_s: SCOTS_REFERENCE_SOLVE_S,
                memory_mb: 150.0,
                solve_from: Some(
                    "SCOTS v0.2's solve_reachability_game on the same grid and inputs, here",
                ),
            },
        )?,
        "avoid" => avoid_target()?,
        "temporal" => growth_bound_target(
            "temporal {0.2, 0.5, 0.8} x 16",
            1,
            GrowthBoundLimits {
                build_s: 0.25,
                solve_s: 0.12,
                memory_mb: 150.0,
                solve_from: None,
            },
        )?,
        "sampled" => sampled_target()?,
        "pendulum" => pendulum_target()?,
        "monte_carlo" => monte_carlo_target()?,
        "reproduce" => reproduce_target(Path::new("experiments"), Path::new("results"))?,
        "equations" => equations_target()?,
        "aircraft" => aircraft_target()?,
        "validated" => validated::validated_target()?,
        "scaling" => {
            let (measurements, scaling) = scaling_target()?;
            return Ok(TargetReport {
                measurements,
                scaling,
            });
        }
        other => return Err(BenchError::UnknownTarget(other.into())),
    };
    Ok(TargetReport {
        measurements,
        scaling: Vec::new(),
    })
}

/// The Markdown table of measurements.
pub fn render_markdown(measurements: &[Measurement]) -> String {
    let mut out = String::from("| target | measured | limit | unit | met | notes |\n");
    out += "| --- | --- | --- | --- | --- | --- |\n";
    for m in measurements {
        out += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            m.target,
            number(m.measured),
            number(m.limit),
            m.unit,
            if m.met { "yes" } else { "**no**" },
            m.note
        );
    }
    out
}

/// A number with three significant digits.
pub fn number(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-2) {
        format!("{v:.3e}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
}
