//! The state plane (dimensions 0 and 1) that the value map and the maze draw on: its chart,
//! and a closed-loop run drawn as its fine path with one arrow per step.

use super::input::{FigureError, FigureRow, Rect, Scene};
use super::style::{
    Area, FONT, LABEL_SIZE, PATH, TICK_SIZE, TITLE_SIZE, draw_arrow, fail, tick, timestep_colour,
};
use crate::simulate::RecordedRun;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

pub type PlaneChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The chart of the scene's state box, axes labelled; `grid_lines` under the data or none.
pub fn plane_chart<'a, 'b>(
    area: &'a Area<'b>,
    scene: &Scene,
    title: &str,
    grid_lines: bool,
) -> Result<PlaneChart<'a, 'b>, FigureError> {
    let d = &scene.domain;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, TITLE_SIZE))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(d.lower[0]..d.upper[0], d.lower[1]..d.upper[1])
        .map_err(fail)?;
    let mut mesh = chart.configure_mesh();
    if grid_lines {
        mesh.light_line_style(WHITE)
            .bold_line_style(RGBColor(230, 230, 230));
    } else {
        mesh.disable_mesh();
    }
    mesh.x_desc(scene.axes[0].as_str())
        .y_desc(scene.axes[1].as_str())
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, LABEL_SIZE))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(fail)?;
    Ok(chart)
}

/// The corners of a rectangle, as plotters takes them.
pub fn corners(r: &Rect) -> [(f64, f64); 2] {
    [(r.lower[0], r.lower[1]), (r.upper[0], r.upper[1])]
}

/// Every sampling instant of a run and the fine states kept between them, in the plane.
pub fn plane_path(run: &RecordedRun) -> Vec<(f64, f64)> {
    let mut path = Vec::new();
    for step in &run.trajectory {
        path.push((step.state[0], step.state[1]));
        path.extend(step.path.iter().map(|p| (p[0], p[1])));
    }
    path
}

/// A run as the figures show it: where it went (a thin line), then one arrow per step from
/// sampling instant to sampling instant, coloured by the step's timestep.
pub fn draw_run(
    area: &Area,
    chart: &mut PlaneChart,
    row: &FigureRow,
    run: &RecordedRun,
) -> Result<(), FigureError> {
    chart
        .draw_series(std::iter::once(PathElement::new(
            plane_path(run),
            PATH.stroke_width(1),
        )))
        .map_err(fail)?;
    for pair in run.trajectory.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        draw_arrow(
            area,
            chart.backend_coord(&(a.state[0], a.state[1])),
            chart.backend_coord(&(b.state[0], b.state[1])),
            timestep_colour(row.timestep_index(a.timestep)),
        )?;
    }
    Ok(())
}
