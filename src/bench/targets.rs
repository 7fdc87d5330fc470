//! The performance targets, one function each.

use super::hand_written::{HandWrittenPendulum, HandWrittenVehicle};
use super::problems::{
    SCALING_CELLS, build_row, build_row_under, pendulum_file, pendulum_problem, pendulum_system,
    scaled_vehicle, solve_time, vehicle_closed_loop, vehicle_problem, vehicle_system,
};
use super::{BenchError, Measurement, best_of, mb, peak_rss_bytes};
use crate::abstraction::{Abstraction, ActionSet};
use crate::grid::{CellId, Grid};
use crate::integrate::Schedule;
use crate::plan::estimate::estimate_row_bytes;
use crate::plan::{Experiment, Problem, RowMethod, ode_system};
use crate::run::row_setup::RowSetup;
use crate::simulate::Starts;
use crate::spec::BetweenSamples;
use crate::system::{ControlSystem, Ode};
use rayon::prelude::*;
use std::path::Path;

/// The growth-bound build under `avoid` (the reach tube checked against the obstacles at
/// every substep) against the same build under `ignore`, in one process.
pub(super) fn avoid_target() -> Result<Vec<Measurement>, BenchError> {
    let (vehicle, problem) = (vehicle_system()?, vehicle_problem(false)?);
    let (ignore_s, ignore) = best_of(3, || {
        build_row_under(&vehicle, &problem, 0, BetweenSamples::Ignore)
    });
    let ignore = ignore?.1;
    let (avoid_s, avoid) = best_of(3, || {
        build_row_under(&vehicle, &problem, 0, BetweenSamples::Avoid)
    });
    let avoid = avoid?.1;
    let available = |a: &Abstraction| a.stats().available_pairs;
    Ok(vec![Measurement::at_most(
        "reference: growth-bound build under avoid / under ignore",
        avoid_s / ignore_s,
        1.5,
        "x",
        format!(
            "best of 3 each: avoid {avoid_s:.3} s, ignore {ignore_s:.3} s; available pairs \
             {} under avoid, {} under ignore",
            available(&avoid),
            available(&ignore)
        ),
    )])
}

/// The limits of a growth-bound target: build and solve seconds, peak megabytes.
#[derive(Clone, Copy, Debug)]
pub(super) struct GrowthBoundLimits {
    pub(super) build_s: f64,
    pub(super) solve_s: f64,
    pub(super) memory_mb: f64,
    /// Where the solve limit comes from, when it is another tool's time.
    pub(super) solve_from: Option<&'static str>,
}

/// The reference problem (`row` 0) or the temporal abstraction of the same size (`row` 1).
pub(super) fn growth_bound_target(
    name: &str,
    row: usize,
    limits: GrowthBoundLimits,
) -> Result<Vec<Measurement>, BenchError> {
    let (vehicle, problem) = (vehicle_system()?, vehicle_problem(false)?);
    let (build_s, built) = best_of(3, || build_row(&vehicle, &problem, row));
    let (setup, abs) = built?;
    let (grid, actions) = (&setup.grid, &setup.actions);
    let build_peak = peak_rss_bytes();
    let (solve_s, solution) = best_of(3, || solve_time(&setup, &abs));
    let guarantee = solution
        .guarantee(&setup.spec)
        .map_or("infeasible".into(), |g| format!("{g:.2}"));
    let size = format!(
        "{} cells x {} actions, {} transitions, guarantee {guarantee}",
        grid.num_cells(),
        actions.len(),
        abs.num_transitions()
    );
    Ok(vec![
        Measurement::at_most(
            &format!("{name}: growth-bound build"),
            build_s,
            limits.build_s,
            "s",
            format!("best of 3; {size}"),
        ),
        Measurement::at_most(
            &format!("{name}: solve (Dijkstra)"),
            solve_s,
            limits.solve_s,
            "s",
            match limits.solve_from {
                Some(from) => format!("best of 3; limit: {from}"),
                None => "best of 3".into(),
            },
        ),
        Measurement::at_most(
            &format!("{name}: peak memory, build and solve"),
            mb(peak_rss_bytes()),
            limits.memory_mb,
            "MB",
            format!(
                "VmHWM of the process; {:.0} MB after the build; the abstraction's arrays \
                 alone {:.0} MB",
                mb(build_peak),
                mb(abs.memory_bytes() as u64)
            ),
        ),
    ])
}

/// SCOTS's aircraft landing on its full grid (8,147,535 cells, 16 inputs, tau = 0.25 s, its
/// disturbance, measurement error and sink-rate target): the growth-bound build plus the
/// solve, once, against the 45 s SCOTS v0.2 took here on a grid 1.5 times coarser (it ran
/// out of memory on this one), and the peak memory.
pub(super) fn aircraft_target() -> Result<Vec<Measurement>, BenchError> {
    let exp = Experiment::parse(
        Path::new("experiments/aircraft.toml"),
        include_str!("../../experiments/aircraft.toml"),
    )?;
    let problem = Problem::<3, 2>::new(&exp, false)?;
    let ode: Ode<3, 2> = ode_system(&exp.config.system).ok_or(BenchError::Build(
        "aircraft",
        "not a system of 3 states and 2 inputs".into(),
    ))?;
    let plan = &problem.rows[0];
    let setup = RowSetup::new(plan);
    let start = std::time::Instant::now();
    let abs = setup
        .growth_bound(&ode, plan, &|_| {})
        .map_err(|e| BenchError::Build("aircraft", e.to_string()))?
        .abstraction;
    let build_s = start.elapsed().as_secs_f64();
    let cost = crate::plan::models::cost_model::<3, 2>(&exp.config.cost);
    let solution = setup.solve(&abs, cost.as_ref(), &|_| {});
    let total_s = start.elapsed().as_secs_f64();
    let guarantee = solution
        .guarantee(&setup.spec)
        .map_or("infeasible".into(), |g| format!("{g:.2} s"));
    Ok(vec![
        Measurement::at_most(
            "aircraft (SCOTS's full grid): growth-bound build + solve",
            total_s,
            45.0,
            "s",
            format!(
                "once; build {build_s:.1} s, solve {:.1} s; {} cells x {} actions, {} \
                 transitions, {} cells in the domain, guarantee {guarantee}",
                total_s - build_s,
                setup.grid.num_cells(),
                setup.actions.len(),
                abs.num_transitions(),
                solution.domain_size()
            ),
        ),
        Measurement::at_most(
            "aircraft (SCOTS's full grid): peak memory, build and solve",
            mb(peak_rss_bytes()),
            4096.0,
            "MB",
            format!(
                "VmHWM of the process (aim 4 GB, at most 8 GB); the abstraction's arrays \
                 alone {:.0} MB",
                mb(abs.memory_bytes() as u64)
            ),
        ),
    ])
}

/// The growth-bound build of the reference problem and of the pendulum on their equations,
/// against the same build with the vector field written in Rust and the bounds still the
/// equations' ([`super::hand_written`]), on the same integrator, best of 3 each, in one
/// process.
pub(super) fn equations_target() -> Result<Vec<Measurement>, BenchError> {
    let mut out = Vec::new();
    for vehicle in [true, false] {
        let (name, by_hand_s, equations_s, same) = if vehicle {
            let (ode, problem) = (vehicle_system()?, vehicle_problem(false)?);
            let by_hand = HandWrittenVehicle {
                equations: ode.clone(),
            };
            let (a, built) = best_of(3, || build_row(&by_hand, &problem, 0));
            let (b, derived) = best_of(3, || build_row(&ode, &problem, 0));
            let same = built?.1.num_transitions() == derived?.1.num_transitions();
            ("reference (vehicle)", a, b, same)
        } else {
            let (ode, problem) = (pendulum_system()?, pendulum_problem(false)?);
            let file = pendulum_file()?;
            let crate::plan::schema::SystemConfig::Ode(system) = &file.config.system;
            let parameter = |name: &str| {
                system
                    .parameters
                    .get(name)
                    .copied()
                    .ok_or(BenchError::Build(
                        "equations",
                        format!("bench_pendulum.toml has no parameter `{name}`"),
                    ))
            };
            let by_hand = HandWrittenPendulum {
                equations: ode.clone(),
                g_over_l: parameter("g")? / parameter("l")?,
            };
            let (a, built) = best_of(3, || build_row(&by_hand, &problem, 0));
            let (b, derived) = best_of(3, || build_row(&ode, &problem, 0));
            let same = built?.1.num_transitions() == derived?.1.num_transitions();
            ("pendulum", a, b, same)
        };
        out.push(Measurement::at_most(
            &format!("{name} as equations: growth-bound build / field written by hand"),
            equations_s / by_hand_s,
            1.1,
            "x",
            format!(
                "best of 3 each: equations {equations_s:.3} s, field in Rust {by_hand_s:.3} s \
                 (the same derived bounds); {} transitions",
                if same { "the same" } else { "different" }
            ),
        ));
    }
    Ok(out)
}

pub(super) fn sampled_target() -> Result<Vec<Measurement>, BenchError> {
    let problem = vehicle_problem(false)?;
    let plan = &problem.rows[2];
    let RowMethod::Sampled { builder, .. } = &plan.method else {
        unreachable!("row 3 of bench_vehicle.toml is sampled")
    };
    let setup = RowSetup::new(plan);
    let (grid, actions) = (&setup.grid, &setup.actions);
    // Best of 3, as the other builds: one 4 s run varied by 30% between runs here.
    let vehicle = vehicle_system()?;
    let (build_s, built) = best_of(3, || setup.sampled(&vehicle, builder, &|_| {}));
    let (abs, _) = built.map_err(|e| BenchError::Build("sampled", e.to_string()))?;
    Ok(vec![Measurement::at_most(
        "sampled: build, N = 100, 5 timesteps x 9 inputs",
        build_s,
        2.0,
        "s",
        format!(
            "best of 3; {} cells x {} actions x {} samples, {} transitions",
            grid.num_cells(),
            actions.len() / actions.timesteps().len(),
            builder.samples,
            abs.num_transitions()
        ),
    )])
}

/// (cell, action) pairs per second of integrating every cell centre for every input
/// (one pass with snapshots, as the builder does), with nothing else.
fn raw_rk4_pairs_per_s<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    max_substep: f64,
) -> f64
where
    S: ControlSystem<N, M>,
{
    let schedule = Schedule::new(actions.timesteps(), max_substep).expect("checked");
    let terms: Vec<S::InputTerms> = actions
        .inputs()
        .iter()
        .map(|u| system.input_terms(u))
        .collect();
    let taus = actions.timesteps().len();
    let (seconds, checksum) = best_of(3, || {
        (0..grid.num_cells() as u32)
            .into_par_iter()
            .map(|c| {
                let centre = grid.centre(CellId(c));
                let mut snapshots = vec![[0.0; N]; taus];
                let mut sum = 0.0;
                for t in &terms {
                    schedule.flow(system, t, &centre, &mut snapshots);
                    sum += snapshots[0][0];
                }
                sum
            })
            .sum::<f64>()
    });
    // The sum keeps the integration from being optimised away.
    std::hint::black_box(checksum);
    (grid.num_cells() * actions.len()) as f64 / seconds
}

pub(super) fn pendulum_target() -> Result<Vec<Measurement>, BenchError> {
    let problem = pendulum_problem(false)?;
    let system = pendulum_system()?;
    let (build_s, built) = best_of(3, || build_row(&system, &problem, 0));
    let (setup, abs) = built?;
    let (grid, actions) = (&setup.grid, &setup.actions);
    let threads = rayon::current_num_threads() as f64;
    let pairs = (grid.num_cells() * actions.len()) as f64;
    let build_rate = pairs / build_s / threads;
    let raw_rate =
        raw_rk4_pairs_per_s(&system, grid, actions, problem.rows[0].max_substep) / threads;
    Ok(vec![
        Measurement::at_least(
            "pendulum: build throughput",
            build_rate,
            raw_rate / 2.0,
            "pairs/s/core",
            format!(
                "{} cells x {} actions in {build_s:.2} s (best of 3), {} transitions; limit: half \
                 the raw RK4 throughput",
                grid.num_cells(),
                actions.len(),
                abs.num_transitions()
            ),
        ),
        Measurement::at_most(
            "pendulum: raw RK4 / build throughput",
            raw_rate / build_rate,
            2.0,
            "x",
            format!("raw RK4 of the same pairs: {raw_rate:.3e} pairs/s/core"),
        ),
    ])
}

pub(super) fn monte_carlo_target() -> Result<Vec<Measurement>, BenchError> {
    let (vehicle, problem) = (vehicle_system()?, vehicle_problem(false)?);
    let (setup, abs) = build_row(&vehicle, &problem, 0)?;
    let solution = solve_time(&setup, &abs);
    let sim = &problem.simulation;
    let plan = &problem.rows[0];
    let mut out = Vec::new();
    // At the experiments' fidelity (a tenth of the abstraction's substep), then at the
    // abstraction's own substep: the target is met or missed by the integrator alone.
    for (label, substep) in [
        (
            "Monte Carlo: controller steps",
            sim.substep_for(plan.max_substep),
        ),
        (
            "Monte Carlo at the abstraction's substep: controller steps",
            plan.max_substep,
        ),
    ] {
        let closed_loop = vehicle_closed_loop(&vehicle, &problem, &setup, &abs, &solution, substep);
        let (seconds, mc) = best_of(3, || {
            closed_loop.monte_carlo(Starts::Domain, sim.stress_runs, sim.seed)
        });
        let steps: u64 = mc.steps_per_timestep.iter().sum();
        out.push(Measurement::at_least(
            label,
            steps as f64 / seconds,
            1e6,
            "steps/s",
            format!(
                "{} runs from the domain, {steps} steps in {seconds:.2} s (best of 3), the \
                 exact flow at fine states {substep} s apart ({} per step), every fine state \
                 checked against the obstacles; {} of the runs failed",
                mc.runs,
                (0.3 / substep).round(),
                mc.failures()
            ),
        ));
    }
    Ok(out)
}

/// One point of the scaling curve, as the report and the figure read it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScalingPoint {
    pub cells: u64,
    pub transitions: u64,
    pub build_s: f64,
    /// The time-optimal solve on the abstraction just built.
    pub solve_s: f64,
    /// The process's peak resident memory after the build and the solve.
    pub peak_bytes: u64,
}

pub(super) fn scaling_target() -> Result<(Vec<Measurement>, Vec<ScalingPoint>), BenchError> {
    let mut points = Vec::new();
    let vehicle = vehicle_system()?;
    for &cells in &SCALING_CELLS {
        let problem = scaled_vehicle(cells)?;
        let (build_s, built) = best_of(1, || build_row(&vehicle, &problem, 0));
        let (setup, abs) = built?;
        // The solve too: a row holds the predecessor lists with the abstraction, so the
        // memory per transition extrapolated below is that of a whole row.
        let (solve_s, _) = best_of(1, || solve_time(&setup, &abs));
        points.push(ScalingPoint {
            cells: setup.grid.num_cells() as u64,
            transitions: abs.num_transitions(),
            build_s,
            solve_s,
            peak_bytes: peak_rss_bytes(),
        });
    }
    // Least-squares slope of log(build time) against log(cells): 1 is linear.
    let xs: Vec<f64> = points.iter().map(|p| (p.cells as f64).ln()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.build_s.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    // 10^7 cells: transitions extrapolated along the fit of transitions against cells,
    // at the measured peak bytes per transition of the largest grid.
    let big = scaled_vehicle(1e7)?;
    let big_cells = big.rows[0].grid().num_cells() as f64;
    let ts: Vec<f64> = points.iter().map(|p| (p.transitions as f64).ln()).collect();
    let mt = ts.iter().sum::<f64>() / n;
    let t_slope = xs
        .iter()
        .zip(&ts)
        .map(|(x, t)| (x - mx) * (t - mt))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    let last = points.last().expect("five sizes");
    let big_transitions = last.transitions as f64 * (big_cells / last.cells as f64).powf(t_slope);
    let per_transition = last.peak_bytes as f64 / last.transitions as f64;
    let extrapolated = big_transitions * per_transition;
    let upper = estimate_row_bytes(&vehicle, &big.rows[0]);
    Ok((
        vec![
            Measurement::at_most(
                "scaling: exponent of build time in cells",
                slope,
                1.1,
                "",
                format!(
                    "log-log fit over {} to {} cells; at the largest, build {:.2} s, solve \
                     {:.2} s, peak {:.0} MB after both",
                    points[0].cells,
                    last.cells,
                    last.build_s,
                    last.solve_s,
                    mb(last.peak_bytes)
                ),
            ),
            // The solve grows with the transitions as the build does; at the largest grid
            // it should not be the slower of the two.
            Measurement::at_most(
                "scaling: solve / build at the largest grid",
                last.solve_s / last.build_s,
                1.0,
                "x",
                format!(
                    "{} cells, {} transitions: build {:.2} s, solve {:.2} s (one run each)",
                    last.cells, last.transitions, last.build_s, last.solve_s
                ),
            ),
            Measurement::at_most(
                "scaling: memory at 10^7 cells x 49 actions (extrapolated)",
                extrapolated / 1073741824.0,
                20.0,
                "GiB",
                format!(
                    "{:.2e} transitions for {big_cells} cells at {per_transition:.1} bytes each \
                     (measured at the largest grid, build and solve); the runner's upper estimate, which would \
                     refuse the row, is {:.0} GiB",
                    big_transitions,
                    upper as f64 / 1073741824.0
                ),
            ),
        ],
        points,
    ))
}

/// The wall clock of the last full `reproduce`, as its `run.json` files record it (a full
/// run takes far longer than a benchmark should): the sum of each paper experiment's start
/// to end. One limit is on the files of the paper's own plants (the pendulum and the vehicle,
/// told by their equations, which are those of `bench_pendulum.toml` and
/// `bench_vehicle.toml`), one on all the files `reproduce` runs (the field's benchmarks
/// among them). Refused when a paper experiment has no run.json or a quick one.
pub fn reproduce_target(
    experiments: &Path,
    results: &Path,
) -> Result<Vec<Measurement>, BenchError> {
    use crate::output::provenance::parse_rfc3339;
    use crate::plan::schema::SystemConfig;
    let unmeasured = |why: String| BenchError::Build("reproduce", why);
    let files = crate::plan::experiment_files(experiments)
        .map_err(|e| unmeasured(format!("cannot read {}: {e}", experiments.display())))?;
    // The paper's plants, by their equations (and parameters): the benchmark files'.
    let equations_of = |exp: &Experiment| {
        let SystemConfig::Ode(system) = &exp.config.system;
        (
            system.states.clone(),
            system.f.clone(),
            system.definitions.clone(),
            system
                .parameters
                .iter()
                .map(|(k, v)| (k.clone(), v.to_bits()))
                .collect::<Vec<_>>(),
        )
    };
    let paper_plants = [
        equations_of(&super::problems::pendulum_file()?),
        equations_of(&super::problems::vehicle_file()?),
    ];
    // (seconds, files) of the paper's plants' experiments and of all.
    let (mut paper, mut all) = ((0u64, 0usize), (0u64, 0usize));
    for file in files {
        let exp = Experiment::load(&file)?;
        if !exp.config.paper {
            continue;
        }
        let path = results.join(&exp.name).join("run.json");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| unmeasured(format!("{}: {e}", path.display())))?;
        let p: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| unmeasured(format!("{}: {e}", path.display())))?;
        if p["quick"] != serde_json::Value::Bool(false) {
            return Err(unmeasured(format!(
                "{} is not from a full run",
                path.display()
            )));
        }
        let stamp = |key: &str| {
            p[key]
                .as_str()
                .and_then(parse_rfc3339)
                .ok_or_else(|| unmeasured(format!("{}: no time `{key}`", path.display())))
        };
        let seconds = stamp("finished")?.saturating_sub(stamp("started")?);
        if paper_plants.contains(&equations_of(&exp)) {
            paper.0 += seconds;
            paper.1 += 1;
        }
        all.0 += seconds;
        all.1 += 1;
    }
    if paper.1 == 0 {
        return Err(unmeasured(
            "no experiment of the paper's pendulum or vehicle".into(),
        ));
    }
    let how = "from each run.json, the sum of start-to-end times; a later --resume or --rows \
               run of one experiment would shift it";
    Ok(vec![
        Measurement::at_most(
            "full reproduce: wall clock, the paper's plants",
            paper.0 as f64 / 60.0,
            10.0,
            "min",
            format!(
                "the last full run's {} experiments of the pendulum and the vehicle ({how})",
                paper.1
            ),
        ),
        Measurement::at_most(
            "full reproduce: wall clock, every file",
            all.0 as f64 / 60.0,
            20.0,
            "min",
            format!("the last full run's {} experiments ({how})", all.1),
        ),
    ])
}
