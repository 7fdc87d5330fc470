//! The typed system and cost an experiment or controller file describes.

use super::schema::{CostConfig, JacobianBoundConfig};
use crate::cost::{CostModel, Effort, Time};
use crate::system::{JacobianBound, Pendulum};

/// The pendulum an experiment or controller file describes.
pub fn pendulum(g: f64, l: f64, bound: JacobianBoundConfig) -> Pendulum {
    let mut p = Pendulum::new(g, l);
    p.bound = match bound {
        JacobianBoundConfig::Exact => JacobianBound::Exact,
        JacobianBoundConfig::Transposed => JacobianBound::Transposed,
    };
    p
}

pub fn cost_model<const N: usize, const M: usize>(c: &CostConfig) -> Box<dyn CostModel<N, M>> {
    match *c {
        CostConfig::Effort { epsilon } => Box::new(Effort { epsilon }),
        CostConfig::Time {} => Box::new(Time),
    }
}
