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

/// Every sampling instant of a run and the fine states kept between them, in the plane, as
/// lines: one, unless the run crosses the seam of a periodic axis, where the line breaks
/// (a jump of more than half a period between two kept states is a crossing).
pub fn plane_paths(run: &RecordedRun, periods: &[Option<f64>; 2]) -> Vec<Vec<(f64, f64)>> {
    let mut lines: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    let mut push = |p: (f64, f64)| {
        let line = lines.last_mut().expect("one line at least");
        if let Some(&q) = line.last()
            && crosses_seam(q, p, periods)
        {
            lines.push(vec![p]);
        } else {
            line.push(p);
        }
    };
    for step in &run.trajectory {
        push((step.state[0], step.state[1]));
        for p in &step.path {
            push((p[0], p[1]));
        }
    }
    lines
}

/// Whether two consecutive points of a run lie on two sides of a periodic axis's seam.
pub fn crosses_seam(a: (f64, f64), b: (f64, f64), periods: &[Option<f64>; 2]) -> bool {
    let jump = |d: f64, p: Option<f64>| p.is_some_and(|p| d.abs() > 0.5 * p);
    jump(b.0 - a.0, periods[0]) || jump(b.1 - a.1, periods[1])
}

/// A run as the figures show it: where it went (a thin line), then one arrow per step from
/// sampling instant to sampling instant, coloured by the step's timestep.
pub fn draw_run(
    area: &Area,
    chart: &mut PlaneChart,
    row: &FigureRow,
    run: &RecordedRun,
    scene_periods: &[Option<f64>; 2],
) -> Result<(), FigureError> {
    chart
        .draw_series(
            plane_paths(run, scene_periods)
                .into_iter()
                .map(|line| PathElement::new(line, PATH.stroke_width(1))),
        )
        .map_err(fail)?;
    for pair in run.trajectory.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        // A step across a seam has no straight arrow in the plane.
        if crosses_seam(
            (a.state[0], a.state[1]),
            (b.state[0], b.state[1]),
            scene_periods,
        ) {
            continue;
        }
        draw_arrow(
            area,
            chart.backend_coord(&(a.state[0], a.state[1])),
            chart.backend_coord(&(b.state[0], b.state[1])),
            timestep_colour(row.timestep_index(a.timestep)),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{Outcome, RunOrigin, Step};

    #[test]
    fn a_run_across_a_periodic_seam_is_drawn_as_two_lines() {
        let step = |y: f64, path: Vec<Vec<f64>>| Step {
            state: vec![1.0, y],
            input: vec![0.0],
            timestep: 0.5,
            cost: 0.0,
            path,
            crossing: None,
        };
        let run = RecordedRun {
            origin: RunOrigin::Initial,
            index: 0,
            outcome: Outcome::Reached,
            bound: None,
            cost: 1.0,
            intersample: false,
            // Up through 3.0 to pi, then on from -pi.
            trajectory: vec![
                step(2.8, vec![vec![1.0, 3.0], vec![1.0, -3.1]]),
                step(-3.1, vec![vec![1.0, -2.9]]),
            ],
        };
        let lines = plane_paths(&run, &[None, Some(2.0 * std::f64::consts::PI)]);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!(lines[0], vec![(1.0, 2.8), (1.0, 3.0)]);
        assert_eq!(lines[1], vec![(1.0, -3.1), (1.0, -3.1), (1.0, -2.9)]);
        assert_eq!(
            plane_paths(&run, &[None, None]).len(),
            1,
            "bounded: one line"
        );
    }
}
