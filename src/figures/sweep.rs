//! The sweep of the sample count `N`: what a sampled abstraction claims, what can be
//! certified of its controller, how often fresh samples find a missed successor, and how
//! often the closed loop fails, each against `N` on a log axis with its 95% interval, and
//! the probabilistic certificate's bound on leaving the predictions beside the failures.

use super::input::{FigureError, FigureInput, FigureRow};
use super::panel::{Marker, Panel, Reference, Series, two_panels, upper_range};
use super::style::{Mark, series_colour};
use crate::row_result::RowResult;
use crate::simulate::MonteCarlo;
use plotters::prelude::*;

const CLAIMED: usize = 0;
const CERTIFIED: usize = 2;
const REFERENCE: usize = 5;
const MISSES: usize = 1;
const FAILURES: usize = 3;
const BOUND_INITIAL: usize = 4;
const FAILURES_INITIAL: usize = 6;
const BOUND_DOMAIN: usize = 7;

/// Points `(N, share)` and their bands `(N, lo, hi)`.
type PointsAndBand = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// The closed-loop failure share [%] of each row's batch with its 95% interval.
fn failure_shares(
    rows: &[&FigureRow],
    batch: impl Fn(&RowResult) -> Option<&MonteCarlo>,
) -> PointsAndBand {
    rows.iter()
        .filter_map(|r| {
            let m = batch(r.result).filter(|m| m.runs > 0)?;
            let (lo, hi) = m.success_interval;
            let n = samples(r);
            Some((
                (n, 100.0 * (1.0 - m.success())),
                (n, 100.0 * (1.0 - hi), 100.0 * (1.0 - lo)),
            ))
        })
        .unzip()
}

/// The certificate's violation bound [%] of each row, from I or over the domain. From a
/// one-point I the row has an exact outcome instead: 100% where its trajectory leaves the
/// predictions, 0% where it stays.
fn bounds(rows: &[&FigureRow], domain: bool) -> Vec<(f64, f64)> {
    rows.iter()
        .filter_map(|r| {
            let a = &r.result.sampled.as_ref()?.audit;
            if domain {
                return Some((samples(r), 100.0 * a.pac_domain.as_ref()?.violation_upper));
            }
            match &a.from_point {
                Some(p) => Some((samples(r), if p.leaves() { 100.0 } else { 0.0 })),
                None => Some((samples(r), 100.0 * a.pac.as_ref()?.violation_upper)),
            }
        })
        .collect()
}

/// The sampled rows of each seed, by increasing `N`.
fn by_seed<'a>(input: &'a FigureInput) -> Vec<(u64, Vec<&'a FigureRow<'a>>)> {
    let mut seeds: Vec<(u64, Vec<&FigureRow>)> = Vec::new();
    for row in &input.rows {
        let Some(s) = &row.result.sampled else {
            continue;
        };
        match seeds.iter_mut().find(|(seed, _)| *seed == s.seed) {
            Some((_, rows)) => rows.push(row),
            None => seeds.push((s.seed, vec![row])),
        }
    }
    for (_, rows) in &mut seeds {
        rows.sort_by_key(|r| r.result.sampled.as_ref().map_or(0, |s| s.samples));
    }
    seeds
}

fn samples(row: &FigureRow) -> f64 {
    f64::from(row.result.sampled.as_ref().map_or(0, |s| s.samples))
}

/// A series with a line for the first seed, crosses for the others; bands on the first only.
fn seed_series(
    colour: RGBColor,
    first: bool,
    points: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
) -> Series {
    let s = Series::new(colour, points);
    if first {
        s.with_band(band)
    } else {
        Series {
            marker: Marker::Cross,
            ..s
        }
    }
}

pub fn render(input: &FigureInput, title: &str) -> Result<String, FigureError> {
    let seeds = by_seed(input);
    if seeds.is_empty() {
        return Err(FigureError::NoRows("a sampled abstraction"));
    }
    let all = || seeds.iter().flat_map(|(_, rows)| rows.iter().copied());
    let n_min = all().map(samples).fold(f64::INFINITY, f64::min).max(1.0);
    let n_max = all().map(samples).fold(1.0, f64::max);
    let x = || (n_min / 1.5..n_max * 1.5).log_scale();
    let mut guarantees = Vec::new();
    let mut shares = Vec::new();
    let mut legend = Vec::new();
    let mut certified_any = false;
    for (k, (seed, rows)) in seeds.iter().enumerate() {
        let first = k == 0;
        let which = if first {
            format!("seed {seed}: dots and bands")
        } else {
            format!("seed {seed}: crosses")
        };
        guarantees.push(seed_series(
            series_colour(CLAIMED),
            first,
            rows.iter()
                .filter_map(|r| r.result.guarantee.map(|g| (samples(r), g)))
                .collect(),
            Vec::new(),
        ));
        let certified: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| {
                let s = r.result.sampled.as_ref()?;
                s.audit.certified_guarantee.map(|g| (samples(r), g))
            })
            .collect();
        certified_any |= !certified.is_empty();
        guarantees.push(seed_series(
            series_colour(CERTIFIED),
            first,
            certified,
            Vec::new(),
        ));
        let misses: Vec<(f64, f64, f64, f64)> = rows
            .iter()
            .filter_map(|r| {
                let a = &r.result.sampled.as_ref()?.audit;
                Some((
                    samples(r),
                    100.0 * a.validation_miss_share(),
                    100.0 * a.miss_share_interval.0,
                    100.0 * a.miss_share_interval.1,
                ))
            })
            .collect();
        shares.push(seed_series(
            series_colour(MISSES),
            first,
            misses.iter().map(|m| (m.0, m.1)).collect(),
            misses.iter().map(|m| (m.0, m.2, m.3)).collect(),
        ));
        let (points, band) = failure_shares(rows, |r| r.stress.as_ref());
        shares.push(seed_series(series_colour(FAILURES), first, points, band));
        let (points, band) = failure_shares(rows, |r| r.mc.as_ref());
        shares.push(seed_series(
            series_colour(FAILURES_INITIAL),
            first,
            points,
            band,
        ));
        for (colour, domain) in [(BOUND_INITIAL, false), (BOUND_DOMAIN, true)] {
            let points = bounds(rows, domain);
            shares.push(seed_series(
                series_colour(colour),
                first,
                points,
                Vec::new(),
            ));
        }
        if first {
            legend.push((
                Mark::Line(series_colour(CLAIMED)),
                "claimed guarantee".into(),
            ));
            legend.push((
                Mark::Line(series_colour(MISSES)),
                "random pairs where fresh samples miss a successor (band: 95% CI)".into(),
            ));
            legend.push((
                Mark::Line(series_colour(FAILURES)),
                "closed-loop runs from the domain that fail (band: 95% CI)".into(),
            ));
            legend.push((
                Mark::Line(series_colour(FAILURES_INITIAL)),
                "closed-loop runs from I that fail (band: 95% CI)".into(),
            ));
            let exact = rows.iter().any(|r| {
                r.result
                    .sampled
                    .as_ref()
                    .is_some_and(|s| s.audit.from_point.is_some())
            });
            legend.push((
                Mark::Line(series_colour(BOUND_INITIAL)),
                if exact {
                    "from the one-point I: its trajectory leaves the predictions (100%) or not (0%)"
                        .into()
                } else {
                    "probabilistic bound on leaving the predictions, from I".into()
                },
            ));
            legend.push((
                Mark::Line(series_colour(BOUND_DOMAIN)),
                "probabilistic bound, mean over the domain".into(),
            ));
        }
        legend.push((Mark::Note, which));
    }
    legend.push((
        Mark::Line(series_colour(CERTIFIED)),
        if certified_any {
            "certified bound (sampled controller on the growth-bound abstraction)".into()
        } else {
            "certified bound: none, at any N (infinite on the growth-bound abstraction)".into()
        },
    ));
    // The growth-bound abstraction with the same actions, when it has a guarantee.
    let reference: Vec<Reference> = all()
        .find_map(|r| r.result.sampled.as_ref()?.gb_guarantee)
        .map(|y| Reference {
            colour: series_colour(REFERENCE),
            y,
        })
        .into_iter()
        .collect();
    if let Some(r) = reference.first() {
        legend.push((
            Mark::Line(r.colour),
            format!("growth-bound guarantee with the same actions: {:.2}", r.y),
        ));
    }
    let y_guarantee = upper_range(
        guarantees
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(reference.iter().map(|r| r.y)),
    );
    let guarantee_desc = format!("v1(x0), {}", input.scene.cost);
    two_panels(
        (900, 960),
        &legend,
        Panel {
            title: Some(title),
            x: x(),
            y: y_guarantee.clone(),
            x_desc: "samples per (cell, input) N",
            y_desc: &guarantee_desc,
            series: &guarantees,
            references: &reference,
        },
        Panel {
            title: None,
            x: x(),
            y: 0.0..105.0,
            x_desc: "samples per (cell, input) N",
            y_desc: "share [%]",
            series: &shares,
            references: &[],
        },
    )
}
