//! tempo: symbolic optimal control with temporal abstractions.
//!
//! The pipeline, one module per stage: a [`system`] and its growth bound, a [`grid`] over the
//! state box, an [`abstraction`] whose actions are (input, timestep) pairs, a reach-avoid
//! [`spec`] (with the [`safe_set`] that trajectories keep to between samples) and a [`cost`],
//! the worst-case [`synthesis`], and [`audit`]s that check soundness by sampling.
//!
//! Above them, the experiment layer in three rooms that follow the data: [`plan`] reads and
//! checks an experiment file into row plans (what to run), [`run`] takes each row through
//! the stages into [`row_result`]s (running it), and [`output`] writes the finished rows
//! as tables, the report, [`figures`] and controller files (writing it out). `run` imports
//! the other two; neither of them imports `run`, and `plan` imports neither.

pub mod abstraction;
pub mod atomic_file;
pub mod audit;
pub mod bench;
pub mod cost;
pub mod display;
pub mod equations;
pub mod figures;
pub mod geometry;
pub mod grid;
pub mod growth_radius;
pub mod integrate;
pub mod interval;
pub mod ltl;
pub mod machine;
pub mod objective;
pub mod output;
pub mod periodic;
pub mod plan;
pub mod radius_enclosure;
pub mod row_result;
pub mod run;
pub mod safe_set;
pub mod set_conditions;
pub mod signal;
pub mod simulate;
pub mod spec;
pub mod special;
pub mod stats;
pub mod synthesis;
pub mod system;
pub mod tune_result;
pub mod validated;
