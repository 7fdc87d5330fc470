//! A sound enclosure of the whole reach tube of a (cell, input) over `[0, tau]`, not only of
//! its end at `tau`: what the `avoid` specification checks against the obstacles and the
//! state box.
//!
//! Let `c_k` be the RK4 centre after substep `k` (time `t_k`, `c_0` the cell's centre) and
//! `B_k = c_k +- exp(L t_k) r0` the growth-bound box there: every trajectory from the cell is
//! in `B_k` at `t_k` (the growth bound holds at every time, not only at the timesteps).
//! Between `t_k` and `t_{k+1} = t_k + h`:
//!
//! 1. *A priori region.* A box `R` with `B_k + [0, h] F(R) ⊆ R`, `F(R)` an interval
//!    enclosure of `f(R, u)`, contains every trajectory from `B_k` on `[t_k, t_{k+1}]`
//!    (the standard first-order a priori enclosure: a trajectory that left `R` first would
//!    have to move faster than `F(R)` allows). Found by inflating `B_k + [0, h] F(B_k)`.
//! 2. *Both ends.* With `f ∈ [q, p] = F(R)` along the segment, a trajectory at `t_k + s`
//!    satisfies `x <= x_k + s p` and `x <= x_{k+1} - (h - s) q`, with `x_k ∈ B_k` and
//!    `x_{k+1} ∈ B_{k+1}`; the largest `min` of the two over `s ∈ [0, h]` is the segment's
//!    upper bound, and symmetrically below. A component that moves one way only (`q >= 0`)
//!    is thus bounded by the hull of its two end boxes; one that may turn back rises at most
//!    `h / 2 · max(|p|, |q|)` above the higher of the two.
//!
//! The segment box is (2) intersected with `R`, widened by a rounding margin. The union of
//! the segment boxes contains every trajectory from the cell over `[0, tau]`;
//! `tests/reach_tube.rs` checks it against trajectories integrated ten times finer, and
//! shows that the boxes at the substeps alone (without the segments between them) miss.

use crate::geometry::Hyperbox;
use crate::growth_radius::disturbed_growth_radius;
use crate::integrate::Schedule;
use crate::system::{ControlSystem, Input, State};

/// Inflation rounds of the a priori region before a segment is given up (then the action is
/// unusable from that substep on: conservative).
const A_PRIORI_ROUNDS: usize = 6;

/// Outward margin of every segment box, in cell widths: covers the rounding of the centres,
/// of shifting a tube along invariant dimensions, and the RK4 error of the centres, which is
/// what the growth bound is placed around (measured: 7.7e-8 m, 8e-7 cells, for a pendulum
/// cell corner after one 0.05 s substep against a ten times finer integration).
pub const TUBE_MARGIN: f64 = 1e-5;

/// What the tube of one input needs besides the centres: the growth-bound radius at every
/// substep time and the substep lengths. Computed once per input, never per cell.
#[derive(Clone, Debug)]
pub struct TubeRadii<const N: usize> {
    /// `exp(L t_k) r0` for `k = 0 ..= steps` (`r0` first).
    pub radius: Vec<State<N>>,
    /// Length of substep `k`.
    pub substep: Vec<f64>,
}

impl<const N: usize> TubeRadii<N> {
    pub fn new<S, const M: usize>(
        system: &S,
        domain: &Hyperbox<N>,
        u: &Input<M>,
        r0: &State<N>,
        schedule: &Schedule,
        given: bool,
    ) -> Self
    where
        S: ControlSystem<N, M>,
    {
        let l = system.growth_bound_or_given(u, domain, given);
        let w = system.uncertainty().disturbance;
        let mut radius = Vec::with_capacity(schedule.steps() as usize + 1);
        radius.push(*r0);
        radius.extend(
            schedule
                .substep_times()
                .into_iter()
                .map(|t| disturbed_growth_radius(&l, t, r0, &w)),
        );
        Self {
            radius,
            substep: schedule.substeps().collect(),
        }
    }
}

/// The segment boxes of one tube, in time order: segment `k` encloses every trajectory on
/// `[t_k, t_{k+1}]`. Shorter than the number of substeps when an a priori region could not
/// be found from some substep on.
#[derive(Clone, Debug, PartialEq)]
pub struct Tube<const N: usize> {
    pub segments: Vec<Hyperbox<N>>,
    /// The smallest box holding every segment (`None` without segments).
    pub hull: Option<Hyperbox<N>>,
}

impl<const N: usize> Tube<N> {
    /// The tube around the RK4 centres `centres` (`steps + 1` states, the start first).
    pub fn new<S, const M: usize>(
        system: &S,
        u: &Input<M>,
        centres: &[State<N>],
        radii: &TubeRadii<N>,
        margin: &State<N>,
    ) -> Self
    where
        S: ControlSystem<N, M>,
    {
        let mut segments = Vec::with_capacity(radii.substep.len());
        for (k, &h) in radii.substep.iter().enumerate() {
            let start = Hyperbox::around(&centres[k], &radii.radius[k]);
            let end = Hyperbox::around(&centres[k + 1], &radii.radius[k + 1]);
            let Some(region) = a_priori_region(system, u, &start, h) else {
                break;
            };
            let f = disturbed_enclosure(system, u, &region);
            let mut segment = region;
            for (i, pad) in margin.iter().enumerate() {
                let (q, p) = (f.lower[i], f.upper[i]);
                let upper = highest_between(start.upper[i], end.upper[i], q, p, h);
                let lower = -highest_between(-start.lower[i], -end.lower[i], -p, -q, h);
                segment.lower[i] = segment.lower[i].max(lower) - pad;
                segment.upper[i] = segment.upper[i].min(upper) + pad;
            }
            segments.push(segment);
        }
        let hull = hull(&segments);
        Self { segments, hull }
    }

    /// The smallest box holding the first `segments` segments (the tube over `[0, t_k]`,
    /// `k = segments`), or `None` when the tube has fewer segments or `segments` is 0.
    pub fn hull_of(&self, segments: usize) -> Option<Hyperbox<N>> {
        if segments > self.segments.len() {
            return None;
        }
        hull(&self.segments[..segments])
    }

    /// The number of leading segments that satisfy `safe`; the tube is safe up to
    /// timestep `tau` when that count reaches the substeps to `tau`. `safe` is told which
    /// part it is asked about (`None` the hull, `Some(k)` segment `k`) and given its box,
    /// unshifted: a caller that shifts the tube shifts the box ([`shifted`]) only where it
    /// needs it.
    pub fn safe_segments(
        &self,
        mut safe: impl FnMut(Option<usize>, &Hyperbox<N>) -> bool,
    ) -> usize {
        // Most tubes are safe as a whole: one query for their hull first.
        if let Some(hull) = &self.hull
            && self.segments.len() > 1
            && safe(None, hull)
        {
            return self.segments.len();
        }
        self.segments
            .iter()
            .enumerate()
            .position(|(k, s)| !safe(Some(k), s))
            .unwrap_or(self.segments.len())
    }
}

/// `b` moved by `shift`: a class's tube box where a cell of the class has it.
pub fn shifted<const N: usize>(b: &Hyperbox<N>, shift: &State<N>) -> Hyperbox<N> {
    Hyperbox {
        lower: std::array::from_fn(|i| b.lower[i] + shift[i]),
        upper: std::array::from_fn(|i| b.upper[i] + shift[i]),
    }
}

/// The smallest box holding every box of `boxes`, `None` when there is none.
pub(super) fn hull<const N: usize>(boxes: &[Hyperbox<N>]) -> Option<Hyperbox<N>> {
    let (&first, rest) = boxes.split_first()?;
    Some(rest.iter().fold(first, |h, s| Hyperbox {
        lower: std::array::from_fn(|i| h.lower[i].min(s.lower[i])),
        upper: std::array::from_fn(|i| h.upper[i].max(s.upper[i])),
    }))
}

/// `B + [0, h] F(R) ⊆ R` for an inflated `R`, or `None` after [`A_PRIORI_ROUNDS`].
pub fn a_priori_region<S, const N: usize, const M: usize>(
    system: &S,
    u: &Input<M>,
    start: &Hyperbox<N>,
    h: f64,
) -> Option<Hyperbox<N>>
where
    S: ControlSystem<N, M>,
{
    let reach = |region: &Hyperbox<N>| {
        let f = disturbed_enclosure(system, u, region);
        Hyperbox {
            lower: std::array::from_fn(|i| start.lower[i] + h * f.lower[i].min(0.0)),
            upper: std::array::from_fn(|i| start.upper[i] + h * f.upper[i].max(0.0)),
        }
    };
    let mut region = reach(start);
    for round in 0..A_PRIORI_ROUNDS {
        // Inflate the last reach by a growing share of its motion (and a pad for components
        // that do not move), then test whether F over the inflated box keeps the reach in it.
        let grow = 0.1 * f64::from(1u32 << round);
        let pad = |i: usize| 1e-6 * start.width(i) + 1e-12;
        let candidate = Hyperbox {
            lower: std::array::from_fn(|i| {
                region.lower[i] - grow * (start.lower[i] - region.lower[i]) - pad(i)
            }),
            upper: std::array::from_fn(|i| {
                region.upper[i] + grow * (region.upper[i] - start.upper[i]) + pad(i)
            }),
        };
        let next = reach(&candidate);
        if candidate.contains_box(&next) {
            return Some(candidate);
        }
        region = next;
    }
    None
}

/// `max over s in [0, h] of min(a + s p, b - (h - s) q)`, with `q <= p`: the highest a
/// trajectory can be on a substep of length `h` that starts at most at `a`, ends at most at
/// `b`, and moves at a rate in `[q, p]`.
pub fn highest_between(a: f64, b: f64, q: f64, p: f64, h: f64) -> f64 {
    let at = |s: f64| (a + s * p).min(b - (h - s) * q);
    // The min of the two lines is concave: its maximum is where they cross, or at an end.
    let mut best = at(0.0).max(at(h));
    if p > q {
        let cross = (b - h * q - a) / (p - q);
        if cross > 0.0 && cross < h {
            best = best.max(at(cross));
        }
    }
    best
}

/// An enclosure of `f(x, u) + d` over `region` for every disturbance `|d_i| <= w_i`: what
/// a disturbed trajectory's velocity may be.
fn disturbed_enclosure<S, const N: usize, const M: usize>(
    system: &S,
    u: &Input<M>,
    region: &Hyperbox<N>,
) -> Hyperbox<N>
where
    S: ControlSystem<N, M>,
{
    let f = system.field_enclosure(u, region);
    let w = system.uncertainty().disturbance;
    Hyperbox {
        lower: std::array::from_fn(|i| f.lower[i] - w[i]),
        upper: std::array::from_fn(|i| f.upper[i] + w[i]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_highest_point_of_a_segment_matches_brute_force() {
        let cases = [
            (0.0, 1.0, 0.5, 2.0, 1.0),   // moving up only: bounded by the end
            (0.0, 0.0, -1.0, 1.0, 1.0),  // may go up and come back: 0.5 above
            (1.0, 0.0, -2.0, -0.5, 1.0), // moving down only: bounded by the start
            (0.3, 0.1, -1.0, 1.0, 0.4),
            (0.0, 0.0, 0.0, 0.0, 0.7),
        ];
        for (a, b, q, p, h) in cases {
            let brute = (0..=100_000)
                .map(|k| {
                    let s = h * f64::from(k) / 100_000.0;
                    (a + s * p).min(b - (h - s) * q)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            let got = highest_between(a, b, q, p, h);
            assert!(
                got >= brute - 1e-12 && got <= brute + 1e-4,
                "{a} {b} {q} {p} {h}: {got} {brute}"
            );
        }
        assert_eq!(highest_between(0.0, 1.0, 0.5, 2.0, 1.0), 1.0);
        assert!((highest_between(0.0, 0.0, -1.0, 1.0, 1.0) - 0.5).abs() < 1e-15);
    }
}
