//! Figures (SVG, plotters) drawn from an experiment's finished rows: the paper's plots and
//! the ones that show why several timesteps win. Each kind has a module; this one holds the
//! data they draw from, which the runner fills from the rows and the controller files, so a
//! figure never needs the system or the abstraction.

pub mod config;
mod draw;
mod input;
mod maze;
mod panel;
mod plane;
pub mod scaling;
mod sensitivity;
mod style;
mod sweep;
mod timestep_range;
pub mod tune;
mod uncovered;
mod usage;
mod value_map;

pub use config::{FigureConfig, FigureKind};
pub use draw::{draw_all, render};
pub use input::{
    ControllerData, DrawnFigure, FigureError, FigureInput, FigureRow, Rect, Scene, ValueGrid,
};
pub use style::tick;
