//! The scaling figure of `tempo bench`: build time and peak memory per cell against the
//! number of cells. Linear scaling is a flat line.

use super::input::FigureError;
use super::panel::{Panel, Series, two_panels, upper_range};
use super::style::{Mark, series_colour};
use crate::bench::ScalingPoint;
use plotters::prelude::*;

pub fn render(points: &[ScalingPoint], title: &str) -> Result<String, FigureError> {
    if points.is_empty() {
        return Err(FigureError::NoRows("a scaling point"));
    }
    let cells = |p: &ScalingPoint| p.cells as f64;
    let lo = points.iter().map(cells).fold(f64::INFINITY, f64::min);
    let hi = points.iter().map(cells).fold(0.0, f64::max);
    let x = || (lo / 1.5..hi * 1.5).log_scale();
    let time = vec![Series::new(
        series_colour(0),
        points
            .iter()
            .map(|p| (cells(p), 1e6 * p.build_s / cells(p)))
            .collect(),
    )];
    let memory = vec![Series::new(
        series_colour(1),
        points
            .iter()
            .map(|p| (cells(p), p.peak_bytes as f64 / cells(p) / 1e3))
            .collect(),
    )];
    let legend = vec![
        (
            Mark::Line(series_colour(0)),
            "build time per cell".to_string(),
        ),
        (
            Mark::Line(series_colour(1)),
            "peak memory of the process per cell, build and solve (VmHWM)".to_string(),
        ),
    ];
    two_panels(
        (900, 860),
        &legend,
        Panel {
            title: Some(title),
            x: x(),
            y: upper_range(time[0].points.iter().map(|p| p.1)),
            x_desc: "cells",
            y_desc: "build time per cell [µs]",
            series: &time,
            references: &[],
        },
        Panel {
            title: None,
            x: x(),
            y: upper_range(memory[0].points.iter().map(|p| p.1)),
            x_desc: "cells",
            y_desc: "peak memory per cell [kB]",
            series: &memory,
            references: &[],
        },
    )
}
