//! Why an infeasible row is infeasible, in the plane of state dimensions 0 and 1: the
//! initial set, and each initial cell without a value coloured by the reason, around I.

use super::input::{FigureError, FigureRow, Rect, Scene};
use super::plane::{corners, plane_chart};
use super::style::{Area, INITIAL, Mark, TARGET, draw_legend, fail, render_svg, with_legend};
use crate::synthesis::uncovered::UncoveredReason;
use plotters::prelude::*;

const NO_ACTION: RGBColor = RGBColor(255, 127, 14);
const UNCONTROLLED: RGBColor = RGBColor(148, 103, 189);

fn colour(reason: UncoveredReason) -> RGBColor {
    match reason {
        UncoveredReason::Obstacle => BLACK,
        UncoveredReason::NoAction => NO_ACTION,
        UncoveredReason::UncontrolledSuccessor => UNCONTROLLED,
    }
}

/// Cells of margin drawn around I.
const MARGIN_CELLS: f64 = 3.0;

pub fn render(scene: &Scene, row: &FigureRow, title: &str) -> Result<String, FigureError> {
    let result = row.result;
    let cells = &result.uncovered_initial;
    if cells.is_empty() {
        return Err(FigureError::Nothing {
            row: result.row.clone(),
            what: "every initial cell has a value".into(),
        });
    }
    let second = (result.cell_size.len().min(2)) - 1;
    let eta = [result.cell_size[0], result.cell_size[second]];
    // I and every uncovered cell, with a margin of a few cells, within the state box.
    let mut window = scene.initial;
    for c in cells {
        for (k, dim) in [0, second].into_iter().enumerate() {
            window.lower[k] = window.lower[k].min(c.lower[dim]);
            window.upper[k] = window.upper[k].max(c.upper[dim]);
        }
    }
    for (k, e) in eta.iter().enumerate() {
        window.lower[k] = (window.lower[k] - MARGIN_CELLS * e).max(scene.domain.lower[k]);
        window.upper[k] = (window.upper[k] + MARGIN_CELLS * e).min(scene.domain.upper[k]);
    }
    let zoomed = Scene {
        domain: window,
        ..scene.clone()
    };
    let count = |r: UncoveredReason| cells.iter().filter(|c| c.reason == r).count();
    let mut legend: Vec<(Mark, String)> = vec![
        (Mark::Outline(INITIAL), "initial set I".into()),
        (Mark::Patch(TARGET), "target".into()),
    ];
    for reason in [
        UncoveredReason::NoAction,
        UncoveredReason::UncontrolledSuccessor,
        UncoveredReason::Obstacle,
    ] {
        let n = count(reason);
        if n > 0 {
            legend.push((
                Mark::Patch(colour(reason)),
                format!("{n}: {}", reason.describe()),
            ));
        }
    }
    let face_only = cells.iter().filter(|c| c.touches_face_only).count();
    if face_only > 0 {
        legend.push((
            Mark::Note,
            format!("{face_only} of them meet I only on a face (drawn hatched)"),
        ));
    }
    legend.push((
        Mark::Note,
        format!(
            "{} of {} initial cells have a value",
            result.initial_in_domain, result.initial_cells
        ),
    ));
    render_svg((900, 900), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        draw(&plot, &zoomed, row, second, title)?;
        draw_legend(&legend_area, &legend)
    })
}

fn draw(
    area: &Area,
    scene: &Scene,
    row: &FigureRow,
    second: usize,
    title: &str,
) -> Result<(), FigureError> {
    let mut chart = plane_chart(area, scene, title, true)?;
    let clip = |r: &Rect| {
        let lower = [
            r.lower[0].max(scene.domain.lower[0]),
            r.lower[1].max(scene.domain.lower[1]),
        ];
        let upper = [
            r.upper[0].min(scene.domain.upper[0]),
            r.upper[1].min(scene.domain.upper[1]),
        ];
        (lower[0] < upper[0] && lower[1] < upper[1]).then_some(Rect { lower, upper })
    };
    chart
        .draw_series(
            scene
                .obstacles
                .iter()
                .filter_map(clip)
                .map(|o| Rectangle::new(corners(&o), BLACK.mix(0.6).filled())),
        )
        .map_err(fail)?;
    chart
        .draw_series(
            scene
                .targets
                .iter()
                .filter_map(clip)
                .map(|t| Rectangle::new(corners(&t), TARGET.mix(0.85).filled())),
        )
        .map_err(fail)?;
    for c in &row.result.uncovered_initial {
        let r = Rect {
            lower: [c.lower[0], c.lower[second]],
            upper: [c.upper[0], c.upper[second]],
        };
        let fill = colour(c.reason);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                corners(&r),
                fill.mix(0.75).filled(),
            )))
            .map_err(fail)?;
        if c.touches_face_only {
            // Diagonal hatching: the cell is initial only through a face it shares with I.
            let (w, h) = (r.upper[0] - r.lower[0], r.upper[1] - r.lower[1]);
            let lines = (1..4).map(|k| {
                let t = f64::from(k) / 4.0;
                PathElement::new(
                    vec![
                        (r.lower[0] + t * w, r.lower[1]),
                        (r.lower[0], r.lower[1] + t * h),
                    ],
                    WHITE.stroke_width(2),
                )
            });
            chart.draw_series(lines).map_err(fail)?;
        }
    }
    chart
        .draw_series(std::iter::once(Rectangle::new(
            corners(&scene.initial),
            INITIAL.stroke_width(3),
        )))
        .map_err(fail)?;
    Ok(())
}
