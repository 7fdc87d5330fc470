//! tempo: symbolic optimal control with temporal abstractions.
//!
//! The pipeline, one module per stage: a [`system`] and its growth bound, a [`grid`] over the
//! state box, an [`abstraction`] whose actions are (input, timestep) pairs, a reach-avoid
//! [`spec`] (with the [`safe_set`] that trajectories keep to between samples) and a [`cost`],
//! the worst-case [`synthesis`], and [`audit`]s that check soundness by sampling.
//! [`experiment`] runs the rows of an experiment file into [`row_result`]s, which the
//! [`figures`] draw.

pub mod abstraction;
pub mod atomic_file;
pub mod audit;
pub mod bench;
pub mod cost;
pub mod experiment;
pub mod figures;
pub mod geometry;
pub mod grid;
pub mod integrate;
pub mod row_result;
pub mod safe_set;
pub mod simulate;
pub mod spec;
pub mod stats;
pub mod synthesis;
pub mod system;
pub mod tune_result;
