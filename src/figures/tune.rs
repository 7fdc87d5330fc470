//! The timestep search: the guarantee of every evaluated set against the order it was
//! evaluated in, coloured by the set's size, with the best set and the reference row's
//! guarantee marked. Infeasible sets are crosses along the top edge.

use super::input::FigureError;
use super::panel::{Marker, Panel, Reference, Series, draw_panel, padded};
use super::style::{Mark, draw_legend, render_svg, series_colour, timestep_colour, with_legend};
use crate::tune_result::{Evaluation, TuneOutcome};

/// `reference`: the label and guarantee of the row the search started from (drawn as a
/// line when feasible).
pub fn render(
    outcome: &TuneOutcome,
    reference: Option<(&str, Option<f64>)>,
    title: &str,
) -> Result<String, FigureError> {
    if outcome.evaluations.is_empty() {
        return Err(FigureError::NoRows("an evaluated set"));
    }
    let feasible: Vec<f64> = outcome
        .evaluations
        .iter()
        .filter_map(|e| e.guarantee)
        .chain(reference.and_then(|r| r.1))
        .collect();
    let y = if feasible.is_empty() {
        0.0..1.0
    } else {
        padded(feasible.iter().copied())
    };
    let top = y.end;
    let sizes = outcome
        .evaluations
        .iter()
        .map(|e| e.timesteps.len())
        .max()
        .unwrap_or(1);
    let mut series = Vec::new();
    let mut legend = Vec::new();
    for size in 1..=sizes {
        let at = |e: &Evaluation| e.timesteps.len() == size;
        let points: Vec<(f64, f64)> = outcome
            .evaluations
            .iter()
            .enumerate()
            .filter(|(_, e)| at(e))
            .filter_map(|(i, e)| e.guarantee.map(|g| ((i + 1) as f64, g)))
            .collect();
        let crosses: Vec<(f64, f64)> = outcome
            .evaluations
            .iter()
            .enumerate()
            .filter(|(_, e)| at(e) && e.guarantee.is_none())
            .map(|(i, _)| ((i + 1) as f64, top))
            .collect();
        if points.is_empty() && crosses.is_empty() {
            continue;
        }
        let colour = timestep_colour(size - 1);
        let infeasible = crosses.len();
        series.push(Series::new(colour, points).points_only(Marker::Dot));
        series.push(Series::new(colour, crosses).points_only(Marker::Cross));
        let noun = if size == 1 { "timestep" } else { "timesteps" };
        legend.push((
            Mark::Dot(colour),
            if infeasible > 0 {
                format!("{size} {noun} ({infeasible} infeasible: crosses)")
            } else {
                format!("{size} {noun}")
            },
        ));
    }
    let best = outcome.best();
    if let Some(g) = best.guarantee {
        series.push(
            Series::new(series_colour(3), vec![((outcome.best + 1) as f64, g)])
                .points_only(Marker::Cross),
        );
        legend.push((
            Mark::Cross(series_colour(3)),
            format!(
                "best: {{{}}}, {} inputs per dimension, {g:.2}",
                best.label(),
                best.inputs_per_dim
            ),
        ));
    }
    let mut references = Vec::new();
    if let Some((label, guarantee)) = reference {
        match guarantee {
            Some(g) => {
                references.push(Reference {
                    colour: series_colour(1),
                    y: g,
                });
                legend.push((Mark::Line(series_colour(1)), format!("row {label}: {g:.2}")));
            }
            None => legend.push((
                Mark::Line(series_colour(1)),
                format!("row {label}: infeasible"),
            )),
        }
    }
    let n = outcome.evaluations.len() as f64;
    render_svg((900, 640), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        draw_panel(
            &plot,
            Panel {
                title: Some(title),
                x: 0.0..n + 1.0,
                y,
                x_desc: "evaluated set, in search order",
                y_desc: "worst-case guarantee",
                series: &series,
                references: &references,
            },
        )?;
        draw_legend(&legend_area, &legend)
    })
}
