//! Timestep usage: how often the controller picks each timestep, over the cells of its
//! domain and over the steps of the simulated closed loops.

use super::input::{FigureError, FigureRow};
use super::style::{
    FONT, LABEL_SIZE, Mark, TICK_SIZE, TITLE_SIZE, draw_legend, fail, render_svg, series_colour,
    tick, with_legend,
};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

fn shares(counts: &[u64]) -> Vec<f64> {
    let total: u64 = counts.iter().sum();
    counts
        .iter()
        .map(|&c| {
            if total == 0 {
                0.0
            } else {
                100.0 * c as f64 / total as f64
            }
        })
        .collect()
}

pub fn render(row: &FigureRow, title: &str) -> Result<String, FigureError> {
    let r = row.result;
    let timesteps = &r.timesteps;
    let domain = row
        .controller
        .as_ref()
        .map(|c| c.cells_per_timestep.clone())
        .filter(|c| c.iter().sum::<u64>() > 0)
        .ok_or_else(|| FigureError::Nothing {
            row: r.row.clone(),
            what: "no controller file".into(),
        })?;
    let mut steps = vec![0u64; timesteps.len()];
    let mut runs = 0;
    for m in r.mc.iter().chain(r.stress.iter()) {
        runs += m.runs;
        for (total, n) in steps.iter_mut().zip(&m.steps_per_timestep) {
            *total += n;
        }
    }
    let domain_share = shares(&domain);
    let step_share = shares(&steps);
    let legend = vec![
        (
            Mark::Patch(series_colour(0)),
            format!(
                "cells of the controller's domain ({} cells)",
                domain.iter().sum::<u64>()
            ),
        ),
        (
            Mark::Patch(series_colour(1)),
            format!(
                "steps of {runs} closed-loop runs ({} steps)",
                steps.iter().sum::<u64>()
            ),
        ),
    ];
    let n = timesteps.len();
    render_svg((900, 620), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, (FONT, TITLE_SIZE))
            .margin(12)
            .x_label_area_size(56)
            .y_label_area_size(72)
            .build_cartesian_2d(0.0..n as f64, 0.0..105.0)
            .map_err(fail)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(225, 225, 225))
            .x_labels(0)
            .x_desc("timestep τ [s]")
            .y_desc("share picking the timestep [%]")
            .label_style((FONT, TICK_SIZE))
            .axis_desc_style((FONT, LABEL_SIZE))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(fail)?;
        for (k, share) in [&domain_share, &step_share].into_iter().enumerate() {
            let offset = 0.1 + 0.4 * k as f64;
            chart
                .draw_series(share.iter().enumerate().map(|(i, &s)| {
                    let x0 = i as f64 + offset;
                    Rectangle::new([(x0, 0.0), (x0 + 0.4, s)], series_colour(k).filled())
                }))
                .map_err(fail)?;
        }
        // The timesteps under their bars, where the mesh would put tick labels.
        let style =
            TextStyle::from((FONT, TICK_SIZE).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        for (i, t) in timesteps.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
            plot.draw(&Text::new(format!("{t}"), (px, py + 8), style.clone()))
                .map_err(fail)?;
        }
        draw_legend(&legend_area, &legend)
    })
}
