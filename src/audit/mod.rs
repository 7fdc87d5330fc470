//! Checks that do not trust the code they check: sampled Jacobians and trajectories against
//! growth bounds, and sampled abstractions against growth-bound ones and fresh samples.

mod growth;
pub mod pac;
mod pair_flow;
pub mod point;
pub mod sampled;

pub use growth::{
    EscapeReport, JacobianViolation, growth_bound_escapes, growth_bound_escapes_under,
    jacobian_violation, sample_box,
};
pub use pac::{PacCertificate, PairEvidence, StartCells, violation_along_paths};
pub use point::{Departure, PointOutcome};
pub use sampled::{SampledAudit, ValidationOptions, Witness, WitnessSource, audit_sampled};
