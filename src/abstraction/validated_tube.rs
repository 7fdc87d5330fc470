//! The reach tube of a validated row under `avoid`: boxes that provably hold every
//! trajectory from a cell (grown by the measurement error) at every time of `[0, tau]`, so
//! that an action whose boxes stay in the safe set provably never meets an obstacle or
//! leaves X between samples.
//!
//! Substep `k` covers the true times `[t_k, t_(k+1)]`. Two enclosures hold every trajectory
//! there, and the segment box is their intersection:
//! 1. **The region's own box.** The a-priori enclosures chained from the whole start box
//!    ([`crate::validated::hull_trajectory`], the region of the Jacobian bound) hold every
//!    trajectory over each substep. Chained without a Taylor step, they only grow: tight
//!    for the first substeps, the whole swept hull for the later ones.
//! 2. **The centre's box grown by the radius.** The validated centre's a-priori enclosure
//!    over the substep holds the centre's trajectory at every time of it; every trajectory
//!    from the start box is within `r(t) = exp(L t) r0 + (integral of exp(L s)) w` of it at
//!    every time `t` (the growth bound holds at all times, with `L` bounded over the region,
//!    which holds both trajectories up to `tau`). With `B` the matrix `L` with its negative
//!    diagonal entries raised to 0, `B >= L` is non-negative, so `r <= r_B`, and `r_B` is
//!    non-decreasing in time (`r_B' = B r_B + w >= 0`). With `H` the longest substep, upward
//!    bounds `rho_(k+1) = exp(B H) rho_k + (integral over [0, H]) w`, `rho_0 = r0`, hold
//!    `r_B(t_(k+1))`, hence `r(t)` for every `t` of substep `k` ([`RadiusEnclosure`] bounds
//!    both matrices from above, every rounding upward).
//!
//! Every box end is rounded outward, and the class's tube serves its other cells shifted,
//! rounded outward again, as the end boxes do.

use super::tube::hull;
use crate::geometry::Hyperbox;
use crate::interval::Interval;
use crate::radius_enclosure::RadiusEnclosure;
use crate::safe_set::SafeSet;
use crate::system::{GrowthMatrix, State};
use crate::validated::StepEnclosure;

/// One timestep's tube of a class and input: its segment boxes, unshifted, and their hull;
/// `None` where some bound was not finite (nothing is claimed: the action is unsafe).
#[derive(Clone, Debug)]
pub(super) struct ClassTube<const N: usize> {
    per_timestep: Vec<Option<(Vec<Hyperbox<N>>, Hyperbox<N>)>>,
}

/// What the tube of one timestep is made of.
pub(super) struct TubeParts<'a, const N: usize> {
    /// The validated centre's steps, one per substep.
    pub centre: &'a [StepEnclosure],
    /// The a-priori enclosures from the whole start box, one per substep.
    pub from_box: &'a [Vec<Interval>],
    /// The Jacobian bound over the region up to the timestep.
    pub l: &'a GrowthMatrix<N>,
    /// The start radius (the class's, which covers each of its cells'), and the
    /// disturbance bound.
    pub r0: &'a State<N>,
    pub w: &'a State<N>,
    /// The longest substep, rounded up.
    pub longest_substep: f64,
    /// The substeps up to the timestep.
    pub substeps: usize,
}

impl<const N: usize> ClassTube<N> {
    /// The tubes of every timestep, from their parts.
    pub fn new<'a>(parts: impl IntoIterator<Item = TubeParts<'a, N>>) -> Self {
        Self {
            per_timestep: parts.into_iter().map(|p| segments(&p)).collect(),
        }
    }

    /// A bit per timestep (bit `t` for timestep `t`): whether the tube, shifted by `shift`,
    /// stays in `safe` (inside X and meeting no obstacle).
    pub fn safe_timesteps(&self, safe: &SafeSet<N>, shift: &[Interval]) -> u64 {
        let mut bits = 0;
        for (t, tube) in self.per_timestep.iter().enumerate() {
            let Some((segments, hull)) = tube else {
                continue;
            };
            let inside = |b: &Hyperbox<N>| shifted(b, shift).is_some_and(|b| safe.contains_box(&b));
            // Most tubes are safe as a whole: their hull first.
            if inside(hull) || segments.iter().all(inside) {
                bits |= 1 << t;
            }
        }
        bits
    }
}

/// The segment boxes of one timestep's tube and their hull, or `None` where a bound is not
/// finite.
fn segments<const N: usize>(p: &TubeParts<'_, N>) -> Option<(Vec<Hyperbox<N>>, Hyperbox<N>)> {
    // B: L with its negative diagonal raised to 0, non-negative (L is Metzler).
    let b = GrowthMatrix::<N>::from_fn(|i, j| {
        if i == j {
            p.l[(i, j)].max(0.0)
        } else {
            p.l[(i, j)]
        }
    });
    let step = RadiusEnclosure::new(&b, p.longest_substep).ok()?;
    let mut rho = *p.r0;
    let mut boxes = Vec::with_capacity(p.substeps);
    for k in 0..p.substeps {
        rho = step.radius(&rho, p.w);
        let (centre, region) = (&p.centre[k].over_step, &p.from_box[k]);
        let mut segment = Hyperbox {
            lower: [0.0; N],
            upper: [0.0; N],
        };
        for i in 0..N {
            let lower = (centre[i].lo - rho[i]).next_down().max(region[i].lo);
            let upper = (centre[i].hi + rho[i]).next_up().min(region[i].hi);
            if !(lower.is_finite() && upper.is_finite()) {
                return None;
            }
            segment.lower[i] = lower;
            segment.upper[i] = upper;
        }
        boxes.push(segment);
    }
    let hull = hull(&boxes)?;
    Some((boxes, hull))
}

/// `b` moved by the enclosed `shift`, its ends rounded outward; `None` if not finite.
fn shifted<const N: usize>(b: &Hyperbox<N>, shift: &[Interval]) -> Option<Hyperbox<N>> {
    let mut out = *b;
    for (i, &by) in shift.iter().enumerate().take(N) {
        let v = Interval::new(b.lower[i], b.upper[i]).add(by).ok()?;
        out.lower[i] = v.lo;
        out.upper[i] = v.hi;
    }
    Some(out)
}
