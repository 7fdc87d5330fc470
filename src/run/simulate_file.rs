//! `tempo simulate`: one closed loop of an exported controller, printed step by step.

use crate::output::controller_file::{ControllerFileError, load_controller, read_header};
use crate::plan::models::cost_model;
use crate::plan::{SystemTask, with_system};
use crate::system::ControlSystem;
use std::path::Path;

/// Why a single closed loop from a controller file could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    File(#[from] ControllerFileError),
    #[error("--from has {found} values, the {system} has {expected} state dimensions")]
    Dimension {
        system: &'static str,
        expected: usize,
        found: usize,
    },
}

/// One closed loop of a controller file: the trajectory as printed, and how it ended.
#[derive(Clone, Debug)]
pub struct Simulation {
    pub text: String,
    pub outcome: crate::simulate::Outcome,
}

/// Loads a controller and runs one closed loop from `from`.
pub fn simulate_controller_file(
    path: &Path,
    from: &[f64],
    substep: f64,
    max_steps: u32,
) -> Result<Simulation, SimulateError> {
    struct Simulate<'a> {
        path: &'a Path,
        from: &'a [f64],
        substep: f64,
        max_steps: u32,
    }
    impl SystemTask for Simulate<'_> {
        type Output = Result<Simulation, SimulateError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            simulate_typed(self.path, system, self.from, self.substep, self.max_steps)
        }
    }
    let header = read_header(path)?;
    with_system(
        &header.system,
        Simulate {
            path,
            from,
            substep,
            max_steps,
        },
    )
}

fn simulate_typed<S, const N: usize, const M: usize>(
    path: &Path,
    system: &S,
    from: &[f64],
    substep: f64,
    max_steps: u32,
) -> Result<Simulation, SimulateError>
where
    S: ControlSystem<N, M>,
{
    let x0: [f64; N] = from.try_into().map_err(|_| SimulateError::Dimension {
        system: system.name(),
        expected: N,
        found: from.len(),
    })?;
    let loaded = load_controller::<N, M>(path)?;
    let cost = cost_model::<N, M>(&loaded.header.cost);
    let closed_loop = crate::simulate::ClosedLoop {
        system,
        grid: &loaded.grid,
        actions: &loaded.actions,
        controller: &loaded.controller,
        value: &loaded.value,
        spec: &loaded.spec,
        cost: cost.as_ref(),
        abstraction: None,
        memory: loaded
            .memory
            .as_ref()
            .map(|(spec, controller)| crate::simulate::LtlMemory::new(spec, controller)),
        options: crate::simulate::SimulationOptions {
            substep,
            max_steps,
            between_samples: loaded.header.between_samples,
            goal: crate::simulate::Goal::of(
                loaded.header.kind,
                loaded
                    .header
                    .simulation
                    .and_then(|s| s.horizon)
                    .unwrap_or(crate::plan::schema::DEFAULT_HORIZON),
            ),
        },
    };
    let run = closed_loop.run(&x0, true);
    let states = column_names(&loaded.header.columns, 1, N);
    let inputs = column_names(&loaded.header.columns, N + 2, M);
    let start: Vec<String> = states
        .iter()
        .zip(&x0)
        .map(|(name, v)| format!("{name} = {}", number(*v)))
        .collect();
    let mut out = format!(
        "controller: {} [{}], {}\nstart {}: {}\n",
        loaded.header.experiment,
        loaded.header.row,
        loaded.header.guarantee.map_or(
            "infeasible from I (the controller of its domain)".to_string(),
            |g| format!("guarantee {}", number(g))
        ),
        start.join(", "),
        if run.bound.is_finite() {
            format!("v1(x0) = {}", number(run.bound))
        } else {
            "no value (the start is outside the controller's domain)".to_string()
        }
    );
    let mut header = vec!["step".to_string(), "time".to_string()];
    header.extend(states.iter().cloned());
    header.extend(inputs.iter().cloned());
    header.extend(["timestep".to_string(), "cost".to_string()]);
    out += &header.join(",");
    out.push('\n');
    let mut time = 0.0;
    for (k, step) in run.trajectory.iter().enumerate() {
        let mut line = vec![k.to_string(), number(time)];
        line.extend(step.state.iter().map(|v| number(*v)));
        line.extend(step.input.iter().map(|v| number(*v)));
        line.extend([number(step.timestep), number(step.cost)]);
        out += &line.join(",");
        out.push('\n');
        time += step.timestep;
    }
    out += &format!(
        "outcome: {} after {} steps, cost {}{}\n",
        run.outcome.describe_for(loaded.header.kind),
        run.steps,
        number(run.cost),
        if run.intersample {
            " (crossed an obstacle between sampling instants)"
        } else {
            ""
        }
    );
    Ok(Simulation {
        text: out,
        outcome: run.outcome,
    })
}

/// `count` names of a controller table's columns from `first` on: the file's own names for
/// states and inputs (generic ones for a header that lists too few).
fn column_names(columns: &[String], first: usize, count: usize) -> Vec<String> {
    (0..count)
        .map(|i| {
            columns
                .get(first + i)
                .cloned()
                .unwrap_or_else(|| format!("column_{}", first + i))
        })
        .collect()
}

/// A number of the trajectory at 12 significant digits.
fn number(v: f64) -> String {
    crate::display::significant(v, 12)
}
