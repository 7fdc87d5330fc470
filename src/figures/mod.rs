//! Figures (SVG, plotters) drawn from an experiment's finished rows: the paper's plots and
//! the ones that show why several timesteps win. Each kind has a module; this one holds the
//! data they draw from, which the runner fills from the rows and the controller files, so a
//! figure never needs the system or the abstraction.

pub mod config;
mod maze;
mod panel;
mod plane;
pub mod scaling;
mod sensitivity;
mod style;
mod sweep;
mod timestep_range;
pub mod tune;
mod usage;
mod value_map;

use crate::row_result::RowResult;
use crate::simulate::{RecordedRun, RunOrigin};
pub use config::{FigureConfig, FigureKind};
use std::path::{Path, PathBuf};

pub use style::tick;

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
    #[error("cannot write {path}: {source}")]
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
    /// Axis labels with units, for dimensions 0 and 1.
    pub axes: [String; 2],
    /// The value function's name and unit, for colour bars and guarantee axes.
    pub cost: String,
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
    fn row(&self, label: &str) -> Result<&FigureRow<'_>, FigureError> {
        self.rows
            .iter()
            .find(|r| r.result.row == label)
            .ok_or_else(|| FigureError::MissingRow(label.into()))
    }

    fn title(&self, title: &str) -> String {
        if self.quick {
            format!("{title} (quick settings)")
        } else {
            title.to_string()
        }
    }
}

impl FigureRow<'_> {
    /// The recorded run from the initial set, if the row had one.
    fn initial_run(&self) -> Option<&RecordedRun> {
        self.runs.iter().find(|r| r.origin == RunOrigin::Initial)
    }

    fn timestep_index(&self, tau: f64) -> usize {
        self.result
            .timesteps
            .iter()
            .position(|&t| t == tau)
            .unwrap_or(0)
    }
}

/// The SVG text of one figure.
pub fn render(input: &FigureInput, figure: &FigureConfig) -> Result<String, FigureError> {
    let title = input.title(&figure.title);
    let row = || {
        figure
            .row
            .as_deref()
            .ok_or(FigureError::NoRows("a row named by the figure"))
            .and_then(|label| input.row(label))
    };
    match figure.kind {
        FigureKind::ValueMap => {
            let row = row()?;
            value_map::render(&row.scene, row, &title)
        }
        FigureKind::Maze => {
            let row = row()?;
            maze::render(&row.scene, row, &title)
        }
        FigureKind::TimestepUsage => usage::render(row()?, &title),
        FigureKind::TimestepRange => timestep_range::render_range(input, &title),
        FigureKind::Stutter => timestep_range::render_stutter(input, &title),
        FigureKind::Sweep => sweep::render(input, &title),
        FigureKind::Sensitivity => sensitivity::render(input, &title),
        FigureKind::TimestepSearch => {
            let outcome = input
                .tune
                .as_ref()
                .ok_or(FigureError::NoRows("a timestep search ([tune])"))?;
            let reference = match figure.row.as_deref() {
                Some(label) => Some((label, input.row(label)?.result.guarantee)),
                None => None,
            };
            tune::render(outcome, reference, &title)
        }
    }
}

/// Draws every figure of an experiment into `dir`. A figure that cannot be drawn (its row
/// was not run, or has no controller) is reported, not fatal: the rows are already safe.
pub fn draw_all(
    input: &FigureInput,
    figures: &[FigureConfig],
    dir: &Path,
) -> Result<Vec<DrawnFigure>, FigureError> {
    let mut out = Vec::with_capacity(figures.len());
    for figure in figures {
        let file = format!("{}.svg", figure.stem());
        let path = dir.join(&file);
        let skipped = match render(input, figure) {
            Ok(svg) => {
                crate::atomic_file::write_atomic(&path, |f| f.write_all(svg.as_bytes())).map_err(
                    |source| FigureError::Io {
                        path: path.clone(),
                        source,
                    },
                )?;
                None
            }
            Err(e @ FigureError::Io { .. }) => return Err(e),
            Err(e) => {
                // A stale figure from an earlier run must not pass for this run's.
                let _ = std::fs::remove_file(&path);
                Some(e.to_string())
            }
        };
        out.push(DrawnFigure {
            file,
            title: input.title(&figure.title),
            kind: figure.kind,
            skipped,
        });
    }
    Ok(out)
}
