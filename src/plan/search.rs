//! What the timestep search reads (a `[tune]` section or `tempo tune`'s flags) and the checks
//! it passes before any work.

use crate::abstraction::{AbstractionError, InputGridError};
pub use crate::tune_result::Search;

/// What to search.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneSettings {
    /// At most this many actions (inputs x timesteps) per set.
    pub budget: usize,
    /// The candidate timesteps [s], distinct and positive.
    pub candidates: Vec<f64>,
    pub search: Search,
}

/// Why a search could not run.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("the candidate timesteps are empty")]
    NoCandidates,
    #[error("candidate timestep {0} is not positive and finite")]
    BadCandidate(f64),
    #[error("candidate timestep {0} is listed twice")]
    RepeatedCandidate(f64),
    #[error("a budget of {0} actions leaves no input for a single timestep")]
    BudgetTooSmall(usize),
    #[error("an exhaustive search over {0} candidates is more than 2^16 sets: use greedy")]
    TooManySubsets(usize),
    #[error(transparent)]
    Inputs(#[from] InputGridError),
    #[error(transparent)]
    Abstraction(#[from] AbstractionError),
}

/// Inputs per dimension for a set of `size` timesteps within `budget` actions.
pub fn inputs_per_dim(budget: usize, size: usize, input_dims: usize) -> usize {
    let per_set = budget / size;
    let mut k = (per_set as f64).powf(1.0 / input_dims as f64).floor() as usize;
    // Guard the floating root against rounding either way.
    while (k + 1).pow(input_dims as u32) <= per_set {
        k += 1;
    }
    while k > 0 && k.pow(input_dims as u32) > per_set {
        k -= 1;
    }
    k
}

/// Whether a search can run, and which setting is wrong if not (`tune.candidates`,
/// `tune.budget`, `tune.search`).
pub fn check_settings(
    settings: &TuneSettings,
    input_dims: usize,
) -> Result<(), (&'static str, TuneError)> {
    checked_candidates(settings).map_err(|e| ("tune.candidates", e))?;
    if inputs_per_dim(settings.budget, 1, input_dims) == 0 {
        return Err(("tune.budget", TuneError::BudgetTooSmall(settings.budget)));
    }
    if settings.search == Search::Exhaustive && settings.candidates.len() > 16 {
        return Err((
            "tune.search",
            TuneError::TooManySubsets(settings.candidates.len()),
        ));
    }
    Ok(())
}

fn checked_candidates(settings: &TuneSettings) -> Result<(), TuneError> {
    if settings.candidates.is_empty() {
        return Err(TuneError::NoCandidates);
    }
    let mut seen: Vec<f64> = Vec::new();
    for &c in &settings.candidates {
        if !(c.is_finite() && c > 0.0) {
            return Err(TuneError::BadCandidate(c));
        }
        if seen.contains(&c) {
            return Err(TuneError::RepeatedCandidate(c));
        }
        seen.push(c);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_grids_fit_the_budget() {
        assert_eq!(inputs_per_dim(45, 1, 1), 45);
        assert_eq!(inputs_per_dim(45, 5, 1), 9);
        assert_eq!(inputs_per_dim(49, 1, 2), 7);
        assert_eq!(inputs_per_dim(49, 3, 2), 4);
        assert_eq!(inputs_per_dim(48, 3, 2), 4);
        assert_eq!(inputs_per_dim(49, 5, 2), 3);
        assert_eq!(inputs_per_dim(3, 4, 1), 0);
    }
}
