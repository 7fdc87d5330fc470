//! Paper Fig. 2: the value function over a 2-D state grid, the target and initial sets, and
//! a closed-loop trajectory with one arrow per step coloured by its timestep.

use super::input::{FigureError, FigureRow, Rect, Scene, ValueGrid};
use super::plane::{corners, draw_run, plane_chart};
use super::style::{
    Area, FONT, INITIAL, LABEL_SIZE, Mark, NEUTRAL, PATH, TARGET, TICK_SIZE, TITLE_SIZE,
    draw_legend, fail, render_svg, tick, timestep_colour, viridis, with_legend,
};
use plotters::prelude::*;

/// Colour levels of the heat map (and of its colour bar).
const LEVELS: usize = 64;

fn level(v: f64, max: f64) -> Option<usize> {
    v.is_finite()
        .then(|| ((v / max * LEVELS as f64) as usize).min(LEVELS - 1))
}

fn level_colour(level: usize) -> RGBColor {
    viridis((level as f64 + 0.5) / LEVELS as f64)
}

/// Horizontal runs of cells with the same colour level: `(j, i_start, i_end, level)`, so the
/// SVG holds one rectangle per run instead of one per cell.
fn runs(grid: &ValueGrid, max: f64) -> Vec<(usize, usize, usize, Option<usize>)> {
    let [nx, ny] = grid.counts;
    let mut out = Vec::new();
    for j in 0..ny {
        let mut i = 0;
        while i < nx {
            let l = level(grid.value[i + nx * j], max);
            let mut k = i + 1;
            while k < nx && level(grid.value[k + nx * j], max) == l {
                k += 1;
            }
            out.push((j, i, k, l));
            i = k;
        }
    }
    out
}

pub fn render(scene: &Scene, row: &FigureRow, title: &str) -> Result<String, FigureError> {
    let nothing = |what: &str| FigureError::Nothing {
        row: row.result.row.clone(),
        what: what.into(),
    };
    let grid = row
        .controller
        .as_ref()
        .and_then(|c| c.value.as_ref())
        .ok_or_else(|| nothing("no controller file with a 2-D value function"))?;
    let max = grid
        .value
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    // A safety controller's value is 0 on its whole domain, the invariant set: the map then
    // shows that set in one colour, without a colour bar.
    let set_only = max <= 0.0;
    if set_only && !grid.value.iter().any(|v| v.is_finite()) {
        return Err(nothing("no cell with a value"));
    }
    let max = if set_only { 1.0 } else { max };
    let run = row.initial_run();
    let mut legend: Vec<(Mark, String)> = row
        .result
        .timesteps
        .iter()
        .enumerate()
        .map(|(k, t)| {
            (
                Mark::Patch(timestep_colour(k)),
                format!("step with τ = {t} s"),
            )
        })
        .collect();
    if !scene.targets.is_empty() {
        legend.push((Mark::Outline(TARGET), "target F".into()));
    }
    for (k, (name, _)) in scene.regions.iter().enumerate() {
        legend.push((Mark::Outline(region_colour(k)), format!("region {name}")));
    }
    legend.push((Mark::Outline(INITIAL), "initial set I".into()));
    if set_only {
        legend.push((
            Mark::Patch(level_colour(0)),
            "the controller's domain (value 0: the set it holds)".into(),
        ));
    }
    legend.push((
        Mark::Patch(NEUTRAL),
        "outside the controller's domain".into(),
    ));
    if let Some(r) = run {
        legend.push((
            Mark::Line(PATH),
            format!(
                "closed loop from I: {}, cost {:.2} (bound {})",
                r.outcome.describe_for(row.result.spec),
                r.cost,
                r.bound.map_or("none".into(), |b| format!("{b:.2}"))
            ),
        ));
    }
    render_svg((1000, 760), |root| {
        let (plot, legend_area) = with_legend(root, &legend);
        let (map_area, bar_area) = plot.split_horizontally(840);
        draw_map(&map_area, scene, row, grid, max, title)?;
        if !set_only {
            draw_colour_bar(&bar_area, max, &scene.cost)?;
        }
        draw_legend(&legend_area, &legend)
    })
}

/// The outline colour of the `k`-th named region: the target's red first, then colours
/// that no timestep's arrows use.
fn region_colour(k: usize) -> RGBColor {
    const COLOURS: [RGBColor; 4] = [
        TARGET,
        RGBColor(23, 190, 207),
        RGBColor(0, 0, 0),
        RGBColor(227, 119, 194),
    ];
    COLOURS[k % COLOURS.len()]
}

fn outline(r: &Rect, colour: RGBColor) -> Rectangle<(f64, f64)> {
    Rectangle::new(corners(r), colour.stroke_width(3))
}

fn draw_map(
    area: &Area,
    scene: &Scene,
    row: &FigureRow,
    grid: &ValueGrid,
    max: f64,
    title: &str,
) -> Result<(), FigureError> {
    let mut chart = plane_chart(area, scene, title, false)?;
    let x = |i: usize| grid.lower[0] + i as f64 * grid.cell_size[0];
    let y = |j: usize| grid.lower[1] + j as f64 * grid.cell_size[1];
    chart
        .draw_series(runs(grid, max).into_iter().map(|(j, i0, i1, l)| {
            let colour = l.map_or(NEUTRAL, level_colour);
            Rectangle::new([(x(i0), y(j)), (x(i1), y(j + 1))], colour.filled())
        }))
        .map_err(fail)?;
    chart
        .draw_series(scene.targets.iter().map(|t| outline(t, TARGET)))
        .map_err(fail)?;
    for (k, (_, boxes)) in scene.regions.iter().enumerate() {
        chart
            .draw_series(boxes.iter().map(|b| outline(b, region_colour(k))))
            .map_err(fail)?;
    }
    chart
        .draw_series(std::iter::once(outline(&scene.initial, INITIAL)))
        .map_err(fail)?;
    match row.initial_run() {
        Some(run) => draw_run(area, &mut chart, row, run, &scene.periods),
        None => Ok(()),
    }
}

fn draw_colour_bar(area: &Area, max: f64, label: &str) -> Result<(), FigureError> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(12 + TITLE_SIZE as i32 + 10)
        .margin_bottom(62)
        .margin_right(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, 0.0..max)
        .map_err(fail)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, LABEL_SIZE))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(fail)?;
    let step = max / LEVELS as f64;
    chart
        .draw_series((0..LEVELS).map(|l| {
            Rectangle::new(
                [(0.0, l as f64 * step), (1.0, (l + 1) as f64 * step)],
                level_colour(l).filled(),
            )
        }))
        .map_err(fail)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_cover_every_cell_once_and_merge_equal_levels() {
        let grid = ValueGrid {
            counts: [4, 2],
            lower: [0.0, 0.0],
            cell_size: [1.0, 1.0],
            value: vec![1.0, 1.0, f64::INFINITY, 4.0, 0.0, 4.0, 4.0, 4.0],
        };
        let r = runs(&grid, 4.0);
        assert_eq!(
            r,
            vec![
                (0, 0, 2, Some(16)),
                (0, 2, 3, None),
                (0, 3, 4, Some(63)),
                (1, 0, 1, Some(0)),
                (1, 1, 4, Some(63)),
            ]
        );
    }
}
