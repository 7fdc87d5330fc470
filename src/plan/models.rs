//! The typed cost model an experiment or controller file describes.

use super::schema::CostConfig;
use crate::cost::{CostModel, Effort, Time};

pub fn cost_model<const N: usize, const M: usize>(c: &CostConfig) -> Box<dyn CostModel<N, M>> {
    match *c {
        CostConfig::Effort { epsilon } => Box::new(Effort { epsilon }),
        CostConfig::Time {} => Box::new(Time),
    }
}
