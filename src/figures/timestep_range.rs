//! Why one timestep is fragile. `render_range`: controller domain and guarantee of every
//! single-timestep row against its timestep, each multi-timestep row a reference line.
//! `render_stutter`: per timestep, the share of (cell, action) pairs with a self-loop and the
//! mean number of successors, the paper's explanation of the trade-off.

use super::input::{FigureError, FigureInput, FigureRow};
use super::panel::{Marker, Panel, Reference, Series, padded, two_panels, upper_range};
use super::style::{Mark, TARGET, series_colour};
use std::ops::Range;

/// A panel plotted against the timestep.
fn tau_panel<'a>(
    title: Option<&'a str>,
    x: Range<f64>,
    y: Range<f64>,
    y_desc: &'a str,
    series: &'a [Series],
    references: &'a [Reference],
) -> Panel<'a, Range<f64>> {
    Panel {
        title,
        x,
        y,
        x_desc: "timestep τ [s]",
        y_desc,
        series,
        references,
    }
}

/// A multi-timestep row as a legend reads it.
fn multi_label(row: &FigureRow) -> String {
    let r = row.result;
    format!("{} ({} inputs, {} actions)", r.row, r.inputs, r.actions)
}

fn single_rows<'a>(input: &'a FigureInput) -> Vec<&'a FigureRow<'a>> {
    let mut rows: Vec<&FigureRow> = input
        .rows
        .iter()
        .filter(|r| r.result.timesteps.len() == 1)
        .collect();
    rows.sort_by(|a, b| a.result.timesteps[0].total_cmp(&b.result.timesteps[0]));
    rows
}

fn multi_rows<'a>(input: &'a FigureInput) -> Vec<&'a FigureRow<'a>> {
    input
        .rows
        .iter()
        .filter(|r| r.result.timesteps.len() > 1)
        .collect()
}

fn domain_share(row: &FigureRow) -> f64 {
    100.0 * row.result.domain_cells as f64 / row.result.stats.cells.max(1) as f64
}

pub fn render_range(input: &FigureInput, title: &str) -> Result<String, FigureError> {
    let singles = single_rows(input);
    if singles.is_empty() {
        return Err(FigureError::NoRows("a single timestep"));
    }
    let multis = multi_rows(input);
    let tau = |r: &FigureRow| r.result.timesteps[0];
    let x = padded(singles.iter().map(|r| tau(r)));
    let colour = series_colour(0);
    let domain = vec![Series::new(
        colour,
        singles.iter().map(|r| (tau(r), domain_share(r))).collect(),
    )];
    let domain_refs: Vec<Reference> = multis
        .iter()
        .enumerate()
        .map(|(k, r)| Reference {
            colour: series_colour(k + 1),
            y: domain_share(r),
        })
        .collect();
    let finite = |r: &&&FigureRow| r.result.guarantee.is_some();
    let y_guarantee = upper_range(input.rows.iter().filter_map(|r| r.result.guarantee));
    let top = y_guarantee.end;
    let guarantee = vec![
        Series::new(
            colour,
            singles
                .iter()
                .filter(finite)
                .map(|r| (tau(r), r.result.guarantee.expect("filtered")))
                .collect(),
        ),
        // Infeasible rows sit on the top edge as crosses: they have no guarantee at all.
        Series::new(
            TARGET,
            singles
                .iter()
                .filter(|r| r.result.guarantee.is_none())
                .map(|r| (tau(r), top * 0.97))
                .collect(),
        )
        .points_only(Marker::Cross),
    ];
    let guarantee_refs: Vec<Reference> = multis
        .iter()
        .enumerate()
        .filter_map(|(k, r)| {
            r.result.guarantee.map(|y| Reference {
                colour: series_colour(k + 1),
                y,
            })
        })
        .collect();
    let mut legend = vec![(
        Mark::Line(colour),
        "one timestep, by its length".to_string(),
    )];
    legend.extend(
        multis
            .iter()
            .enumerate()
            .map(|(k, r)| (Mark::Line(series_colour(k + 1)), multi_label(r))),
    );
    legend.push((
        Mark::Cross(TARGET),
        "infeasible: no controller from the initial set".into(),
    ));
    let guarantee_desc = format!("guarantee v1(x0), {}", input.scene.cost);
    two_panels(
        (900, 900),
        &legend,
        tau_panel(
            Some(title),
            x.clone(),
            0.0..105.0,
            "controller domain [% of cells]",
            &domain,
            &domain_refs,
        ),
        tau_panel(
            None,
            x.clone(),
            y_guarantee.clone(),
            &guarantee_desc,
            &guarantee,
            &guarantee_refs,
        ),
    )
}

/// `(timestep, self-loop share in %, mean successors)` of each timestep of a row, over its
/// available pairs.
fn per_timestep(row: &FigureRow) -> Vec<(f64, f64, f64)> {
    row.result
        .timesteps
        .iter()
        .zip(&row.result.stats.per_timestep)
        .filter(|(_, s)| s.available_pairs > 0)
        .map(|(&t, s)| {
            let n = s.available_pairs as f64;
            (
                t,
                100.0 * s.self_loop_pairs as f64 / n,
                s.transitions as f64 / n,
            )
        })
        .collect()
}

pub fn render_stutter(input: &FigureInput, title: &str) -> Result<String, FigureError> {
    let singles = single_rows(input);
    let multis = multi_rows(input);
    let single: Vec<(f64, f64, f64)> = singles.iter().flat_map(|r| per_timestep(r)).collect();
    let multi: Vec<Vec<(f64, f64, f64)>> = multis.iter().map(|r| per_timestep(r)).collect();
    if single.is_empty() && multi.iter().all(Vec::is_empty) {
        return Err(FigureError::NoRows("an available (cell, action) pair"));
    }
    let all = || single.iter().chain(multi.iter().flatten());
    let x = padded(all().map(|p| p.0));
    let mut loops = vec![Series::new(
        series_colour(0),
        single.iter().map(|p| (p.0, p.1)).collect(),
    )];
    let mut spread = vec![Series::new(
        series_colour(0),
        single.iter().map(|p| (p.0, p.2)).collect(),
    )];
    let mut legend = Vec::new();
    if !single.is_empty() {
        legend.push((
            Mark::Line(series_colour(0)),
            "rows with one timestep".to_string(),
        ));
    }
    for (k, (row, points)) in multis.iter().zip(&multi).enumerate() {
        let colour = series_colour(k + 1);
        loops.push(
            Series::new(colour, points.iter().map(|p| (p.0, p.1)).collect())
                .points_only(Marker::Dot),
        );
        spread.push(
            Series::new(colour, points.iter().map(|p| (p.0, p.2)).collect())
                .points_only(Marker::Dot),
        );
        legend.push((
            Mark::Dot(colour),
            format!("per timestep of {}", multi_label(row)),
        ));
    }
    two_panels(
        (900, 900),
        &legend,
        tau_panel(
            Some(title),
            x.clone(),
            0.0..105.0,
            "pairs with a self-loop [%]",
            &loops,
            &[],
        ),
        tau_panel(
            None,
            x.clone(),
            upper_range(all().map(|p| p.2)),
            "mean successors per pair [cells]",
            &spread,
            &[],
        ),
    )
}
