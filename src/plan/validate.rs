//! The whole check of an experiment before any work: every row's settings, and unless
//! forced, every row's estimated memory against what the machine has.

use super::dispatch::{SystemTask, with_system};
use super::estimate::check_memory;
use super::load::Experiment;
use super::problem::Problem;
use super::schema::ConfigError;
use crate::system::ControlSystem;

/// Checks an experiment completely (every row) without running it; unless `force`, also
/// refuses a row whose estimated memory exceeds what the machine has available.
pub fn validate(exp: &Experiment, quick: bool, force: bool) -> Result<(), ConfigError> {
    struct Validate<'a> {
        exp: &'a Experiment,
        quick: bool,
        force: bool,
    }
    impl SystemTask for Validate<'_> {
        type Output = Result<(), ConfigError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.exp, self.quick)?;
            if !self.force {
                check_memory(self.exp, system, &problem)?;
            }
            Ok(())
        }
    }
    with_system(&exp.config.system, Validate { exp, quick, force })
}
