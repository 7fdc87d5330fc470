//! The one place where a system kind of the schema becomes a typed system. Each kind fixes
//! its state and input dimensions here, and the generic pipeline (`<S, N, M>`) is
//! instantiated for them: adding a system kind touches this match and the schema, nothing
//! else. Code that needs the typed system (or only its dimensions) is a [`SystemTask`].

use super::models::pendulum;
use super::schema::SystemConfig;
use crate::system::{ControlSystem, Vehicle};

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
    }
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
