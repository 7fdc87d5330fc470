//! Paper Figs. 3 and 4: the (x, y) plane of a path-planning problem with obstacles, target
//! and initial state, the closed loop from the initial state with one arrow per step
//! coloured by its timestep, where it crossed an obstacle between samples, and a few of the
//! failed Monte Carlo runs.

use super::style::{
    Area, CROSSING, FAILED, FONT, INITIAL, LABEL_SIZE, Mark, PATH, TARGET, TICK_SIZE, TITLE_SIZE,
    draw_arrow, draw_legend, fail, render_svg, tick, timestep_colour, with_legend,
};
use super::{FigureError, FigureRow, Rect, Scene};
use crate::simulate::{RecordedRun, RunOrigin};
use plotters::prelude::*;

fn rect(r: &Rect) -> [(f64, f64); 2] {
    [(r.lower[0], r.lower[1]), (r.upper[0], r.upper[1])]
}

/// The fine path of a run in the plane: every sampling instant and the states kept between.
fn plane_path(run: &RecordedRun) -> Vec<(f64, f64)> {
    let mut path = Vec::new();
    for step in &run.trajectory {
        path.push((step.state[0], step.state[1]));
        path.extend(step.path.iter().map(|p| (p[0], p[1])));
    }
    path
}

fn describe(run: &RecordedRun) -> String {
    let from = match run.origin {
        RunOrigin::Initial => "closed loop from I",
        RunOrigin::FailedFromInitial => "failed run from I",
        RunOrigin::FailedFromDomain => "failed run from the domain",
    };
    format!(
        "{from} (run {}): {} after {} steps",
        run.index,
        run.outcome.describe(),
        run.trajectory.len().saturating_sub(1)
    )
}

pub fn render(scene: &Scene, row: &FigureRow, title: &str) -> Result<String, FigureError> {
    let main = row.initial_run();
    let failed: Vec<&RecordedRun> = row
        .runs
        .iter()
        .filter(|r| r.origin != RunOrigin::Initial)
        .collect();
    if main.is_none() && failed.is_empty() {
        return Err(FigureError::Nothing {
            row: row.result.row.clone(),
            what: "no closed-loop run".into(),
        });
    }
    let crossings = main.map_or(0, |r| {
        r.trajectory.iter().filter(|s| s.crossing.is_some()).count()
    });
    let mut legend: Vec<(Mark, String)> = vec![
        (Mark::Patch(BLACK), "obstacles".into()),
        (Mark::Patch(TARGET), "target".into()),
        (Mark::Dot(INITIAL), "initial state".into()),
    ];
    legend.extend(row.result.timesteps.iter().enumerate().map(|(k, t)| {
        (
            Mark::Patch(timestep_colour(k)),
            format!("step with τ = {t} s"),
        )
    }));
    if let Some(r) = main {
        legend.push((Mark::Line(PATH), describe(r)));
        if crossings > 0 {
            legend.push((
                Mark::Cross(CROSSING),
                format!("inside an obstacle between samples ({crossings} steps)"),
            ));
        }
    }
    if let Some(f) = failed.first() {
        let more = match failed.len() - 1 {
            0 => String::new(),
            n => format!(" and {n} more"),
        };
        legend.push((Mark::Line(FAILED), format!("{}{more}", describe(f))));
    }
    render_svg((900, 960), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        draw_plane(&plot, scene, row, main, &failed, title)?;
        draw_legend(&legend_area, &legend)
    })
}

fn draw_plane(
    area: &Area,
    scene: &Scene,
    row: &FigureRow,
    main: Option<&RecordedRun>,
    failed: &[&RecordedRun],
    title: &str,
) -> Result<(), FigureError> {
    let d = &scene.domain;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, TITLE_SIZE))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(d.lower[0]..d.upper[0], d.lower[1]..d.upper[1])
        .map_err(fail)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(230, 230, 230))
        .x_desc(scene.axes[0].as_str())
        .y_desc(scene.axes[1].as_str())
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, LABEL_SIZE))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(fail)?;
    chart
        .draw_series(
            scene
                .obstacles
                .iter()
                .map(|o| Rectangle::new(rect(o), BLACK.filled())),
        )
        .map_err(fail)?;
    chart
        .draw_series(
            scene
                .targets
                .iter()
                .map(|t| Rectangle::new(rect(t), TARGET.mix(0.85).filled())),
        )
        .map_err(fail)?;
    for f in failed {
        chart
            .draw_series(std::iter::once(PathElement::new(
                plane_path(f),
                FAILED.mix(0.8).stroke_width(1),
            )))
            .map_err(fail)?;
        if let Some(end) = f.trajectory.last() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (end.state[0], end.state[1]),
                    4,
                    FAILED.filled(),
                )))
                .map_err(fail)?;
        }
    }
    let centre = |r: &Rect, k: usize| 0.5 * (r.lower[k] + r.upper[k]);
    chart
        .draw_series(std::iter::once(Circle::new(
            (centre(&scene.initial, 0), centre(&scene.initial, 1)),
            7,
            INITIAL.filled(),
        )))
        .map_err(fail)?;
    let Some(run) = main else {
        return Ok(());
    };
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
    chart
        .draw_series(
            run.trajectory
                .iter()
                .filter_map(|s| s.crossing.as_ref())
                .map(|c| Cross::new((c[0], c[1]), 6, CROSSING.stroke_width(3))),
        )
        .map_err(fail)?;
    Ok(())
}
