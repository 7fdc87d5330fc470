//! What the figures draw from: the rows, their runs and controllers, the sets in the plane;
//! filled by the writing layer, so that a figure never needs the system or the abstraction.

use super::config::FigureKind;
use crate::row_result::RowResult;
use crate::simulate::{RecordedRun, RunOrigin};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("row `{0}` has not been run (see --rows)")]
    MissingRow(String),
    #[error("row `{row}` has {what}, so there is nothing to draw")]
    Nothing { row: String, what: String },
    #[error("no row of this experiment has {0}")]
    NoRows(&'static str),
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("cannot write {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// An axis-aligned rectangle in the plane the figures draw (state dimensions 0 and 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub lower: [f64; 2],
    pub upper: [f64; 2],
}

/// The specification projected onto the plane of state dimensions 0 and 1.
#[derive(Clone, Debug)]
pub struct Scene {
    pub domain: Rect,
    pub initial: Rect,
    pub targets: Vec<Rect>,
    pub obstacles: Vec<Rect>,
    /// A temporal-logic specification's named regions (their boxes in the plane).
    pub regions: Vec<(String, Vec<Rect>)>,
    /// Axis labels with units, for dimensions 0 and 1.
    pub axes: [String; 2],
    /// The value function's name and unit, for colour bars and guarantee axes.
    pub cost: String,
    /// Per plane axis, the period of a state that wraps (`None`: bounded): a run's line is
    /// broken where it crosses the seam, not drawn across the plane.
    pub periods: [Option<f64>; 2],
}

/// The value function of a 2-D grid, `value[i + counts[0] * j]`, infinite outside the
/// controller's domain.
#[derive(Clone, Debug)]
pub struct ValueGrid {
    pub counts: [usize; 2],
    pub lower: [f64; 2],
    pub cell_size: [f64; 2],
    pub value: Vec<f64>,
}

/// What a row's exported controller says, read back from its file.
#[derive(Clone, Debug)]
pub struct ControllerData {
    /// Domain cells whose action uses each of the row's timesteps.
    pub cells_per_timestep: Vec<u64>,
    /// Present for 2-D states.
    pub value: Option<ValueGrid>,
}

/// One finished row as the figures see it.
#[derive(Clone, Debug)]
pub struct FigureRow<'a> {
    pub result: &'a RowResult,
    /// The row's own state box and specification (a row may override the file's).
    pub scene: Scene,
    pub runs: &'a [RecordedRun],
    pub controller: Option<ControllerData>,
}

/// Everything an experiment's figures draw from.
#[derive(Clone, Debug)]
pub struct FigureInput<'a> {
    /// The file's state box and specification, and the axis and cost names.
    pub scene: Scene,
    pub rows: Vec<FigureRow<'a>>,
    /// The run's `--quick` flag, said in every title so a quick figure is never taken for
    /// the real one.
    pub quick: bool,
    /// The experiment's timestep search, when it has one.
    pub tune: Option<crate::tune_result::TuneOutcome>,
}

/// A figure written to disk, or why it was not.
#[derive(Clone, Debug)]
pub struct DrawnFigure {
    /// The file name, beside the experiment's tables.
    pub file: String,
    pub title: String,
    pub kind: FigureKind,
    /// Why the figure could not be drawn (then no file was written).
    pub skipped: Option<String>,
}

impl FigureInput<'_> {
    pub(super) fn row(&self, label: &str) -> Result<&FigureRow<'_>, FigureError> {
        self.rows
            .iter()
            .find(|r| r.result.row == label)
            .ok_or_else(|| FigureError::MissingRow(label.into()))
    }

    pub(super) fn title(&self, title: &str) -> String {
        if self.quick {
            format!("{title} (quick settings)")
        } else {
            title.to_string()
        }
    }
}

impl FigureRow<'_> {
    /// The recorded run from the initial set, if the row had one.
    pub(super) fn initial_run(&self) -> Option<&RecordedRun> {
        self.runs.iter().find(|r| r.origin == RunOrigin::Initial)
    }

    pub(super) fn timestep_index(&self, tau: f64) -> usize {
        self.result
            .timesteps
            .iter()
            .position(|&t| t == tau)
            .unwrap_or(0)
    }
}
