//! One figure's SVG by its kind, and every figure of an experiment written to disk.

use super::config::{FigureConfig, FigureKind};
use super::input::{DrawnFigure, FigureError, FigureInput};
use super::{maze, sensitivity, sweep, timestep_range, tune, uncovered, usage, value_map};
use std::path::Path;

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
        FigureKind::UncoveredInitial => {
            let row = row()?;
            uncovered::render(&row.scene, row, &title)
        }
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
