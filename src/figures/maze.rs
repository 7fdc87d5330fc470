//! Paper Figs. 3 and 4: the (x, y) plane of a path-planning problem with obstacles, target
//! and initial state, the closed loop from the initial state with one arrow per step
//! coloured by its timestep, where it crossed an obstacle between samples, and a few of the
//! failed Monte Carlo runs.

use super::input::{FigureError, FigureRow, Rect, Scene};
use super::plane::{corners, draw_run, plane_chart, plane_paths};
use super::style::{
    Area, CROSSING, FAILED, INITIAL, Mark, PATH, TARGET, draw_legend, fail, render_svg,
    timestep_colour, with_legend,
};
use crate::simulate::{RecordedRun, RunOrigin};
use plotters::prelude::*;

fn describe(run: &RecordedRun, kind: crate::objective::SpecKind) -> String {
    let from = match run.origin {
        RunOrigin::Initial => "closed loop from I",
        RunOrigin::FailedFromInitial => "failed run from I",
        RunOrigin::FailedFromDomain => "failed run from the domain",
    };
    format!(
        "{from} (run {}): {} after {} steps",
        run.index,
        run.outcome.describe_for(kind),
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
        legend.push((Mark::Line(PATH), describe(r, row.result.spec)));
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
        legend.push((
            Mark::Line(FAILED),
            format!("{}{more}", describe(f, row.result.spec)),
        ));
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
    let mut chart = plane_chart(area, scene, title, true)?;
    chart
        .draw_series(
            scene
                .obstacles
                .iter()
                .map(|o| Rectangle::new(corners(o), BLACK.filled())),
        )
        .map_err(fail)?;
    chart
        .draw_series(
            scene
                .targets
                .iter()
                .map(|t| Rectangle::new(corners(t), TARGET.mix(0.85).filled())),
        )
        .map_err(fail)?;
    for f in failed {
        chart
            .draw_series(
                plane_paths(f, &scene.periods)
                    .into_iter()
                    .map(|line| PathElement::new(line, FAILED.mix(0.8).stroke_width(1))),
            )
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
    draw_run(area, &mut chart, row, run, &scene.periods)?;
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
