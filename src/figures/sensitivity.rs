//! Every row's guarantee, one column per row group: how each group fares across the
//! settings of its sweep. The left half of a column holds the rows under `ignore`, the
//! right half those under `avoid`; infeasible rows are crosses in a band above the values,
//! with their count.

use super::input::{FigureError, FigureInput, FigureRow};
use super::style::{
    FONT, LABEL_SIZE, Mark, TICK_SIZE, TITLE_SIZE, draw_legend, fail, render_svg, series_colour,
    tick, with_legend,
};
use crate::row_result::groups_in_order;
use plotters::prelude::*;

/// Where a row goes across its column: its half by between-samples option, then spread
/// evenly by its place among the rows of that half.
fn x_positions(rows: &[&FigureRow], column: usize) -> Vec<f64> {
    let half = |r: &FigureRow| usize::from(r.result.between_samples == "avoid");
    let mut counts = [0usize; 2];
    for r in rows {
        counts[half(r)] += 1;
    }
    let mut seen = [0usize; 2];
    rows.iter()
        .map(|r| {
            let h = half(r);
            let j = seen[h];
            seen[h] += 1;
            let share = (j as f64 + 0.5) / counts[h] as f64;
            column as f64 + 0.08 + 0.42 * (h as f64) + 0.42 * share
        })
        .collect()
}

pub fn render(input: &FigureInput, title: &str) -> Result<String, FigureError> {
    let names = groups_in_order(input.rows.iter().map(|r| r.result));
    if names.is_empty() {
        return Err(FigureError::NoRows("a row"));
    }
    let max = input
        .rows
        .iter()
        .filter_map(|r| r.result.guarantee)
        .fold(0.0, f64::max);
    let top = if max > 0.0 { max * 1.4 } else { 1.0 };
    let band = if max > 0.0 { max * 1.13 } else { 0.6 };
    let colours = [series_colour(0), series_colour(1)];
    let legend = vec![
        (
            Mark::Dot(colours[0]),
            "ignore (sampling instants only)".to_string(),
        ),
        (
            Mark::Dot(colours[1]),
            "avoid (whole trajectory)".to_string(),
        ),
        (Mark::Cross(RGBColor(90, 90, 90)), "infeasible".to_string()),
    ];
    let width = 260 * names.len() as u32 + 160;
    render_svg((width.max(800), 640), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .margin_right(24)
            .caption(title, (FONT, TITLE_SIZE))
            .x_label_area_size(56)
            .y_label_area_size(72)
            .build_cartesian_2d(0.0..names.len() as f64, 0.0..top)
            .map_err(fail)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(225, 225, 225))
            .x_labels(0)
            .x_desc("row group (left half: ignore, right half: avoid)")
            .y_desc(format!("guarantee v(x0), {}", input.scene.cost))
            .label_style((FONT, TICK_SIZE))
            .axis_desc_style((FONT, LABEL_SIZE))
            // No value ticks in the band of infeasible rows.
            .y_label_formatter(&|v| {
                if *v > 0.5 * (max + band) {
                    String::new()
                } else {
                    tick(*v)
                }
            })
            .draw()
            .map_err(fail)?;
        let grey = RGBColor(150, 150, 150);
        for k in 1..names.len() {
            let x = k as f64;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, 0.0), (x, top)],
                    grey.stroke_width(1),
                )))
                .map_err(fail)?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![
                    (0.0, 0.5 * (max + band)),
                    (names.len() as f64, 0.5 * (max + band)),
                ],
                grey.stroke_width(1),
            )))
            .map_err(fail)?;
        let text = TextStyle::from((FONT, TICK_SIZE).into_font()).color(&BLACK);
        for (k, name) in names.iter().enumerate() {
            let rows: Vec<&FigureRow> = input
                .rows
                .iter()
                .filter(|r| r.result.group == *name)
                .collect();
            let xs = x_positions(&rows, k);
            let colour = |r: &FigureRow| colours[usize::from(r.result.between_samples == "avoid")];
            chart
                .draw_series(rows.iter().zip(&xs).filter_map(|(r, &x)| {
                    r.result
                        .guarantee
                        .map(|g| Circle::new((x, g), 4, colour(r).filled()))
                }))
                .map_err(fail)?;
            chart
                .draw_series(
                    rows.iter()
                        .zip(&xs)
                        .filter(|(r, _)| r.result.guarantee.is_none())
                        .map(|(r, &x)| Cross::new((x, band), 5, colour(r).stroke_width(1))),
                )
                .map_err(fail)?;
            let infeasible = rows.iter().filter(|r| r.result.guarantee.is_none()).count();
            for (line, words) in [
                (0, name.to_string()),
                (1, format!("infeasible: {infeasible} of {}", rows.len())),
            ] {
                chart
                    .draw_series(std::iter::once(Text::new(
                        words,
                        (
                            k as f64 + 0.04,
                            top - (0.03 + 0.045 * f64::from(line)) * top,
                        ),
                        text.clone(),
                    )))
                    .map_err(fail)?;
            }
        }
        draw_legend(&legend_area, &legend)
    })
}
