//! The one place where the file's system becomes a typed system. The equations fix their
//! state and input dimensions here, and the generic pipeline (`<S, N, M>`) is instantiated
//! for each pair they may have. Code that needs the typed system (or only its dimensions) is
//! a [`SystemTask`].

use super::schema::SystemConfig;
use crate::system::{ControlSystem, Ode};

/// Work generic over the system and its dimensions, run by [`with_system`].
pub trait SystemTask {
    type Output;
    fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
    where
        S: ControlSystem<N, M>;
}

/// The typed system `config` describes, with its uncertainty and the matrix the file gives;
/// `None` where the equations do not have `N` states and `M` inputs.
pub fn ode_system<const N: usize, const M: usize>(config: &SystemConfig) -> Option<Ode<N, M>> {
    let model = config.equations().ok()?;
    if (model.states.len(), model.inputs.len()) != (N, M) {
        return None;
    }
    let mut ode = Ode::<N, M>::new(model).with_uncertainty(config.uncertainty());
    if let Some(Ok(entries)) = config.given_entries() {
        ode = ode.with_given_bound(entries);
    }
    Some(ode)
}

/// Runs `task` on the system `config` describes, for every pair of dimensions a system of
/// equations may have ([`super::schema::ODE_STATES`] x [`super::schema::ODE_INPUTS`]).
pub fn with_system<T: SystemTask>(config: &SystemConfig, task: T) -> T::Output {
    let (n, m) = dimensions(config);
    macro_rules! dims {
        ($($n:literal, $m:literal);*) => {
            match (n, m) {
                $(($n, $m) => {
                    let ode = ode_system::<$n, $m>(config).expect("the dimensions just read");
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
    (config.state_names().0.len(), config.input_names().len())
}
