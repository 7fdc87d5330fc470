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

/// Loads a controller and runs one closed loop from `from`; returns the printed trajectory.
pub fn simulate_controller_file(
    path: &Path,
    from: &[f64],
    substep: f64,
    max_steps: u32,
) -> Result<String, SimulateError> {
    struct Simulate<'a> {
        path: &'a Path,
        from: &'a [f64],
        substep: f64,
        max_steps: u32,
    }
    impl SystemTask for Simulate<'_> {
        type Output = Result<String, SimulateError>;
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
) -> Result<String, SimulateError>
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
        options: crate::simulate::SimulationOptions {
            substep,
            max_steps,
            between_samples: loaded.header.between_samples,
        },
    };
    let run = closed_loop.run(&x0, true);
    let mut out = format!(
        "controller: {} [{}], guarantee {}\nstart {:?}: v1(x0) = {}\n",
        loaded.header.experiment,
        loaded.header.row,
        loaded
            .header
            .guarantee
            .map_or("infeasible".to_string(), |g| format!("{g}")),
        x0,
        run.bound
    );
    out += "step,time,state,input,timestep,cost\n";
    let mut time = 0.0;
    for (k, step) in run.trajectory.iter().enumerate() {
        let state: Vec<String> = step.state.iter().map(|v| format!("{v:.6}")).collect();
        let input: Vec<String> = step.input.iter().map(|v| format!("{v}")).collect();
        out += &format!(
            "{k},{time:.4},{},{},{},{:.6}\n",
            state.join(";"),
            input.join(";"),
            step.timestep,
            step.cost
        );
        time += step.timestep;
    }
    out += &format!(
        "outcome: {:?} after {} steps, cost {:.6}{}\n",
        run.outcome,
        run.steps,
        run.cost,
        if run.intersample {
            " (crossed an obstacle between sampling instants)"
        } else {
            ""
        }
    );
    Ok(out)
}
