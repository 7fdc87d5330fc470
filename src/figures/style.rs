//! What every figure shares: colours, fonts, the legend strip and the arrows.
//!
//! Text is written as SVG `<text>` in the generic `sans-serif` family: plotters is built
//! without its font features, so generating a figure reads no font file and the viewer picks
//! whatever sans-serif face it has.

use super::input::FigureError;
use plotters::coord::Shift;
use plotters::prelude::*;

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

pub const FONT: &str = "sans-serif";
pub const TITLE_SIZE: u32 = 22;
pub const LABEL_SIZE: u32 = 17;
pub const TICK_SIZE: u32 = 14;

/// Outside a controller's domain.
pub const NEUTRAL: RGBColor = RGBColor(215, 215, 215);
pub const PATH: RGBColor = RGBColor(60, 60, 60);
pub const TARGET: RGBColor = RGBColor(214, 39, 40);
pub const INITIAL: RGBColor = RGBColor(44, 160, 44);
/// Where a run was inside an obstacle between samples (drawn as crosses).
pub const CROSSING: RGBColor = RGBColor(214, 39, 40);
/// Failed Monte Carlo runs: a gold no timestep colour uses.
pub const FAILED: RGBColor = RGBColor(204, 163, 0);

/// One colour per timestep, in the order of the row's timesteps (Tableau 10 without the
/// red and green that mark target and initial set).
const TIMESTEP_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub fn timestep_colour(index: usize) -> RGBColor {
    TIMESTEP_COLOURS[index % TIMESTEP_COLOURS.len()]
}

/// A colour per series (rows, seeds) of the line figures.
pub fn series_colour(index: usize) -> RGBColor {
    timestep_colour(index)
}

/// Viridis, linearly interpolated between nine of its samples; `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

pub fn fail(e: impl std::fmt::Display) -> FigureError {
    FigureError::Draw(e.to_string())
}

/// A legend entry's mark.
#[derive(Clone, Copy, Debug)]
pub enum Mark {
    /// A filled square (areas, bars, timesteps).
    Patch(RGBColor),
    /// A short line (paths, series).
    Line(RGBColor),
    /// A dot (points, start states).
    Dot(RGBColor),
    /// An outlined square (set boundaries).
    Outline(RGBColor),
    /// A cross (points that stand for a missing value).
    Cross(RGBColor),
    /// No mark: a note in the legend.
    Note,
}

/// Width in pixels the naive text layout gives `text` at `size` (as plotters estimates it).
fn text_width(text: &str, size: u32) -> i32 {
    (f64::from(size) / 1.24 / 1.24 * 0.7 * text.chars().count() as f64).round() as i32 + 4
}

/// Height of a legend strip that lays `items` out in rows across `width` pixels.
pub fn legend_height(items: &[(Mark, String)], width: u32) -> u32 {
    let rows = legend_layout(items, width as i32)
        .last()
        .map_or(0, |p| p.1 + 1);
    (rows as u32) * 24 + 12
}

/// Position (x, row) of each legend item, flowing left to right.
fn legend_layout(items: &[(Mark, String)], width: i32) -> Vec<(i32, i32)> {
    let mut out = Vec::with_capacity(items.len());
    let (mut x, mut row) = (12, 0);
    for (_, text) in items {
        let w = 26 + text_width(text, TICK_SIZE) + 18;
        if x + w > width - 12 && x > 12 {
            x = 12;
            row += 1;
        }
        out.push((x, row));
        x += w;
    }
    out
}

/// Draws a legend strip on `area` (its own part of the figure, so it hides no data).
pub fn draw_legend(area: &Area, items: &[(Mark, String)]) -> Result<(), FigureError> {
    let (width, _) = area.dim_in_pixel();
    let style = TextStyle::from((FONT, TICK_SIZE).into_font()).color(&BLACK);
    for ((mark, text), (x, row)) in items.iter().zip(legend_layout(items, width as i32)) {
        let y = 12 + row * 24 + 8;
        match *mark {
            Mark::Patch(c) => area.draw(&Rectangle::new([(x, y - 7), (x + 18, y + 7)], c.filled())),
            Mark::Outline(c) => area.draw(&Rectangle::new(
                [(x, y - 7), (x + 18, y + 7)],
                c.stroke_width(2),
            )),
            Mark::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 18, y)],
                c.stroke_width(3),
            )),
            Mark::Dot(c) => area.draw(&Circle::new((x + 9, y), 5, c.filled())),
            Mark::Cross(c) => area.draw(&Cross::new((x + 9, y), 6, c.stroke_width(2))),
            Mark::Note => Ok(()),
        }
        .map_err(fail)?;
        area.draw(&Text::new(text.clone(), (x + 26, y - 8), style.clone()))
            .map_err(fail)?;
    }
    Ok(())
}

/// An arrow from `from` to `to` (backend pixels): a line and a filled triangular head, the
/// head being the figure's only `<polygon>` per arrow (the tests count them).
pub fn draw_arrow(
    area: &Area,
    from: (i32, i32),
    to: (i32, i32),
    colour: RGBColor,
) -> Result<(), FigureError> {
    let (dx, dy) = (f64::from(to.0 - from.0), f64::from(to.1 - from.1));
    let len = dx.hypot(dy);
    // A step shorter than a pixel still gets its head, pointing right.
    let (ux, uy) = if len > 0.5 {
        (dx / len, dy / len)
    } else {
        (1.0, 0.0)
    };
    let head = 9.0f64.min(0.6 * len).max(5.0);
    let base = (f64::from(to.0) - ux * head, f64::from(to.1) - uy * head);
    let half = 0.45 * head;
    let left = (
        (base.0 - uy * half).round() as i32,
        (base.1 + ux * half).round() as i32,
    );
    let right = (
        (base.0 + uy * half).round() as i32,
        (base.1 - ux * half).round() as i32,
    );
    if len > head {
        let end = (base.0.round() as i32, base.1.round() as i32);
        area.draw(&PathElement::new(vec![from, end], colour.stroke_width(2)))
            .map_err(fail)?;
    }
    area.draw(&Polygon::new(vec![to, left, right], colour.filled()))
        .map_err(fail)
}

/// Renders a figure of `size` pixels into an SVG string.
pub fn render_svg(
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), FigureError>,
) -> Result<String, FigureError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        draw(&root)?;
        root.present().map_err(fail)?;
    }
    Ok(svg)
}

/// Splits off a legend strip at the bottom of `root`; returns (plot, legend).
pub fn with_legend<'a>(root: &Area<'a>, items: &[(Mark, String)]) -> (Area<'a>, Area<'a>) {
    let (w, h) = root.dim_in_pixel();
    let legend = legend_height(items, w).min(h / 2);
    root.split_vertically(h - legend)
}

/// A number for an axis tick: short, without trailing zeros.
pub fn tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}
