//! A chart of lines, points, bands and reference lines: the building block of the figures
//! that plot numbers against a timestep or a sample count.

use super::input::FigureError;
use super::style::{
    Area, FONT, LABEL_SIZE, Mark, TICK_SIZE, TITLE_SIZE, draw_legend, fail, render_svg, tick,
    with_legend,
};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Dot,
    /// A cross: points that stand for "no value" (infeasible rows).
    Cross,
}

/// One series of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// Join the points with a line.
    pub line: bool,
    pub marker: Marker,
    /// A shaded band `(x, low, high)` drawn under the series (confidence intervals).
    pub band: Vec<(f64, f64, f64)>,
}

impl Series {
    pub fn new(colour: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            colour,
            points,
            line: true,
            marker: Marker::Dot,
            band: Vec::new(),
        }
    }

    pub fn points_only(mut self, marker: Marker) -> Self {
        self.line = false;
        self.marker = marker;
        self
    }

    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = band;
        self
    }
}

/// A horizontal reference line across the panel.
#[derive(Clone, Debug)]
pub struct Reference {
    pub colour: RGBColor,
    pub y: f64,
}

/// Axes and contents of one panel.
pub struct Panel<'a, X> {
    pub title: Option<&'a str>,
    pub x: X,
    pub y: Range<f64>,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    pub series: &'a [Series],
    pub references: &'a [Reference],
}

pub fn draw_panel<X>(area: &Area, panel: Panel<'_, X>) -> Result<(), FigureError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .margin_right(24)
        .x_label_area_size(48)
        .y_label_area_size(72);
    if let Some(t) = panel.title {
        builder.caption(t, (FONT, TITLE_SIZE));
    }
    let mut chart = builder
        .build_cartesian_2d(panel.x, panel.y.clone())
        .map_err(fail)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc(panel.x_desc)
        .y_desc(panel.y_desc)
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, LABEL_SIZE))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(fail)?;
    let (x0, x1) = {
        let r = chart.x_range();
        (r.start, r.end)
    };
    for s in panel.series {
        if !s.band.is_empty() {
            let mut outline: Vec<(f64, f64)> = s.band.iter().map(|&(x, lo, _)| (x, lo)).collect();
            outline.extend(s.band.iter().rev().map(|&(x, _, hi)| (x, hi)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    s.colour.mix(0.2).filled(),
                )))
                .map_err(fail)?;
        }
    }
    for r in panel.references {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, r.y), (x1, r.y)],
                r.colour.stroke_width(2),
            )))
            .map_err(fail)?;
    }
    for s in panel.series {
        if s.line && s.points.len() > 1 {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    s.points.clone(),
                    s.colour.stroke_width(2),
                )))
                .map_err(fail)?;
        }
        match s.marker {
            Marker::Dot => chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&p| Circle::new(p, 4, s.colour.filled())),
                )
                .map(|_| ()),
            Marker::Cross => chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&p| Cross::new(p, 6, s.colour.stroke_width(2))),
                )
                .map(|_| ()),
        }
        .map_err(fail)?;
    }
    Ok(())
}

/// `[0, max]` padded by a tenth, or `[0, 1]` when there is nothing positive.
pub fn upper_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let max = values.filter(|v| v.is_finite()).fold(0.0, f64::max);
    if max > 0.0 { 0.0..max * 1.1 } else { 0.0..1.0 }
}

/// The x values padded by a twentieth of their span on both sides.
pub fn padded(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(0.05);
    (lo - pad)..(hi + pad)
}

/// A figure of two panels, one above the other, and a legend strip under them.
pub fn two_panels<X>(
    size: (u32, u32),
    legend: &[(Mark, String)],
    upper: Panel<'_, X>,
    lower: Panel<'_, X>,
) -> Result<String, FigureError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    render_svg(size, |root| {
        let (plot, legend_area) = with_legend(root, legend);
        let (top, bottom) = plot.split_vertically(plot.dim_in_pixel().1 / 2);
        draw_panel(&top, upper)?;
        draw_panel(&bottom, lower)?;
        draw_legend(&legend_area, legend)
    })
}
