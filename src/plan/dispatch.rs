//! The one place where a system kind of the schema becomes a typed system. Each kind fixes
//! its state and input dimensions here, and the generic pipeline (`<S, N, M>`) is
//! instantiated for them: adding a system kind touches this match and the schema, nothing
//! else. Code that needs the typed system (or only its dimensions) is a [`SystemTask`].

use super::models::pendulum;
use super::schema::SystemConfig;
use crate::equations::Model;
use crate::system::{ControlSystem, Ode, Vehicle};

/// Work generic over the system and its dimensions, run by [`with_system`].
pub trait SystemTask {
    type Output;
    fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
    where
        S: ControlSystem<N, M>;
}

/// Runs `task` on the system `config` describes.
pub fn with_system<T: SystemTask>(config: &SystemConfig, task: T) -> T::Output {
    match config {
        SystemConfig::Pendulum {
            g,
            l,
            jacobian_bound,
            ..
        } => task.run::<_, 2, 1>(&pendulum(*g, *l, *jacobian_bound)),
        SystemConfig::Vehicle { .. } => task.run::<_, 3, 2>(&Vehicle),
        SystemConfig::Ode(_) => {
            let model = match config.equations() {
                Some(Ok(model)) => model,
                _ => unreachable!("equations are checked when their file is read"),
            };
            with_equations(config, model, task)
        }
    }
}

/// The pipeline for every pair of dimensions a system of equations may have
/// ([`super::schema::ODE_STATES`] x [`super::schema::ODE_INPUTS`]).
fn with_equations<T: SystemTask>(config: &SystemConfig, model: Model, task: T) -> T::Output {
    macro_rules! dims {
        ($($n:literal, $m:literal);*) => {
            match (model.states.len(), model.inputs.len()) {
                $(($n, $m) => {
                    let mut ode = Ode::<$n, $m>::new(model).with_uncertainty(config.uncertainty());
                    if let Some(Ok(entries)) = config.given_entries() {
                        ode = ode.with_given_bound(entries);
                    }
                    task.run::<_, $n, $m>(&ode)
                },)*
                (n, m) => unreachable!("{n} states and {m} inputs are refused when read"),
            }
        };
    }
    dims!(1, 1; 1, 2; 1, 3; 1, 4; 2, 1; 2, 2; 2, 3; 2, 4; 3, 1; 3, 2; 3, 3; 3, 4;
          4, 1; 4, 2; 4, 3; 4, 4; 5, 1; 5, 2; 5, 3; 5, 4; 6, 1; 6, 2; 6, 3; 6, 4)
}

/// The state and input dimensions of a system.
pub fn dimensions(config: &SystemConfig) -> (usize, usize) {
    struct Dimensions;
    impl SystemTask for Dimensions {
        type Output = (usize, usize);
        fn run<S, const N: usize, const M: usize>(self, _: &S) -> (usize, usize)
        where
            S: ControlSystem<N, M>,
        {
            (N, M)
        }
    }
    with_system(config, Dimensions)
}
