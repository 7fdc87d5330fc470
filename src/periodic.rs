//! States that live on a circle: a heading whose range `[lower, upper]` is one period, the two
//! ends one point. A trajectory is integrated in unwrapped coordinates (the field is the
//! same one period on, which the plan checks), and every question about a set is asked of
//! its copy wrapped into the period: a point is moved into `[lower, upper]`, a box is cut at
//! the seam into the pieces it covers there.
//!
//! The grid, the safe set and the closed loop share this one type, so that they wrap alike.

use crate::geometry::Hyperbox;

/// Outward slack of a shifted box's bounds, in units of the shift's rounding (`|x| eps`):
/// `x - k P` is rounded once, so a couple of ulps keep the exact shifted bound inside.
const SHIFT_SLACK_ULPS: f64 = 4.0;

/// Which dimensions of a state box are periodic; the period of one is the box's width there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periods<const N: usize> {
    /// Per dimension, `Some((lower, upper))`: the period's ends.
    ends: [Option<(f64, f64)>; N],
    /// Whether some end is given: asked at every point lookup.
    any: bool,
}

impl<const N: usize> Default for Periods<N> {
    fn default() -> Self {
        Self::none()
    }
}

impl<const N: usize> Periods<N> {
    /// No periodic dimension: every state is bounded by its box.
    pub fn none() -> Self {
        Self {
            ends: [None; N],
            any: false,
        }
    }

    /// The dimensions flagged in `periodic` wrap around `domain`'s extent along them.
    pub fn new(domain: &Hyperbox<N>, periodic: [bool; N]) -> Self {
        Self {
            ends: std::array::from_fn(|d| {
                periodic[d].then_some((domain.lower[d], domain.upper[d]))
            }),
            any: periodic.contains(&true),
        }
    }

    pub fn is_periodic(&self, d: usize) -> bool {
        self.ends[d].is_some()
    }

    /// Whether some dimension wraps.
    #[inline]
    pub fn any(&self) -> bool {
        self.any
    }

    /// Per dimension, whether it wraps.
    pub fn flags(&self) -> [bool; N] {
        std::array::from_fn(|d| self.is_periodic(d))
    }

    /// `x` moved by whole periods into the period along every periodic dimension. A point
    /// already in `[lower, upper]` is returned as it is, bit for bit, so that a trajectory
    /// that never crosses the seam is the one a bounded state box would see.
    pub fn wrap(&self, x: &[f64; N]) -> [f64; N] {
        std::array::from_fn(|d| match self.ends[d] {
            Some((lo, hi)) if !(lo <= x[d] && x[d] <= hi) && x[d].is_finite() => {
                let period = hi - lo;
                let y = x[d] - ((x[d] - lo) / period).floor() * period;
                // Rounding may land a hair outside; the seam is one point, so `lo` is right.
                if (lo..=hi).contains(&y) { y } else { lo }
            }
            _ => x[d],
        })
    }

    /// Whether `x` is in `domain` up to whole periods: in it along every dimension that does
    /// not wrap, and finite along those that do (where every finite value has a copy in
    /// the period).
    pub fn contains_point(&self, domain: &Hyperbox<N>, x: &[f64; N]) -> bool {
        (0..N).all(|d| {
            if self.is_periodic(d) {
                x[d].is_finite()
            } else {
                domain.lower[d] <= x[d] && x[d] <= domain.upper[d]
            }
        })
    }

    /// Whether `b` may be tested along `d` as a plain interval: `d` does not wrap, or `b`
    /// lies in the period there.
    fn inside_along(&self, b: &Hyperbox<N>, d: usize) -> bool {
        self.ends[d].is_none_or(|(lo, hi)| lo <= b.lower[d] && b.upper[d] <= hi)
    }

    /// Calls `f` with each piece of the closed box `b` wrapped into the period (one piece
    /// where `b` does not cross the seam, up to two per periodic dimension where it does, the
    /// whole period where `b` is as wide) until `f` returns `false`; whether every call
    /// returned `true`. Non-periodic dimensions are passed through as they are. A bound that
    /// is not finite along a periodic dimension gives one piece, `b` itself, which no test
    /// inside the period passes.
    pub fn all_pieces(&self, b: &Hyperbox<N>, mut f: impl FnMut(&Hyperbox<N>) -> bool) -> bool {
        if (0..N).all(|d| self.inside_along(b, d)) {
            return f(b);
        }
        // Per dimension the one or two intervals the box covers in the period.
        let mut parts: [[(f64, f64); 2]; N] = [[(0.0, 0.0); 2]; N];
        let mut counts = [1usize; N];
        for d in 0..N {
            let (l, u) = (b.lower[d], b.upper[d]);
            parts[d][0] = (l, u);
            let Some((lo, hi)) = self.ends[d] else {
                continue;
            };
            if self.inside_along(b, d) || !(l.is_finite() && u.is_finite()) {
                continue;
            }
            let period = hi - lo;
            if u - l >= period {
                parts[d][0] = (lo, hi);
                continue;
            }
            let shift = ((l - lo) / period).floor() * period;
            let slack = |x: f64| SHIFT_SLACK_ULPS * f64::EPSILON * x.abs().max(period);
            let (l, u) = (l - shift, u - shift);
            let (l, u) = ((l - slack(l)).max(lo), u + slack(u));
            if u <= hi {
                parts[d][0] = (l, u);
            } else {
                parts[d] = [(l, hi), (lo, (u - period).min(hi))];
                counts[d] = 2;
            }
        }
        // The product of the per-dimension intervals, an odometer over `counts`.
        let mut pick = [0usize; N];
        loop {
            let piece = Hyperbox {
                lower: std::array::from_fn(|d| parts[d][pick[d]].0),
                upper: std::array::from_fn(|d| parts[d][pick[d]].1),
            };
            if !f(&piece) {
                return false;
            }
            let mut next = false;
            for d in 0..N {
                if pick[d] + 1 < counts[d] {
                    pick[d] += 1;
                    next = true;
                    break;
                }
                pick[d] = 0;
            }
            if !next {
                return true;
            }
        }
    }

    /// Whether some piece of `b` wrapped into the period passes `f`.
    pub fn any_piece(&self, b: &Hyperbox<N>, mut f: impl FnMut(&Hyperbox<N>) -> bool) -> bool {
        !self.all_pieces(b, |p| !f(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn heading() -> Periods<2> {
        Periods::new(
            &Hyperbox::new([0.0, -PI], [1.0, PI]).unwrap(),
            [false, true],
        )
    }

    #[test]
    fn points_wrap_by_whole_periods_and_points_inside_stay_as_they_are() {
        let p = heading();
        assert_eq!(
            p.wrap(&[5.0, 0.3]),
            [5.0, 0.3],
            "the bounded dimension is left"
        );
        assert_eq!(p.wrap(&[0.5, PI]), [0.5, PI], "the upper end is inside");
        let y = p.wrap(&[0.5, PI + 0.5])[1];
        assert!((y - (-PI + 0.5)).abs() < 1e-15, "{y}");
        let y = p.wrap(&[0.5, -PI - 7.0 * 2.0 * PI - 0.25])[1];
        assert!((y - (PI - 0.25)).abs() < 1e-12, "{y}");
        assert!(p.wrap(&[0.5, f64::NAN])[1].is_nan());
    }

    #[test]
    fn a_box_across_the_seam_is_cut_into_the_pieces_it_covers() {
        let p = heading();
        let b = Hyperbox::new([0.2, PI - 0.1], [0.4, PI + 0.3]).unwrap();
        let mut pieces = Vec::new();
        p.all_pieces(&b, |piece| {
            pieces.push(*piece);
            true
        });
        assert_eq!(pieces.len(), 2);
        assert!((pieces[0].lower[1] - (PI - 0.1)).abs() < 1e-12 && pieces[0].upper[1] == PI);
        assert_eq!(pieces[1].lower[1], -PI);
        assert!((pieces[1].upper[1] - (-PI + 0.3)).abs() < 1e-12);
        assert!(
            pieces
                .iter()
                .all(|q| q.lower[0] == 0.2 && q.upper[0] == 0.4)
        );
        // Wider than a period: the whole period, once.
        let wide = Hyperbox::new([0.2, -4.0], [0.4, 4.0]).unwrap();
        let mut n = 0;
        p.all_pieces(&wide, |q| {
            n += 1;
            q.lower[1] == -PI && q.upper[1] == PI
        });
        assert_eq!(n, 1);
        // Wholly one period on: shifted back, one piece.
        let on = Hyperbox::new([0.2, PI + 1.0], [0.4, PI + 1.5]).unwrap();
        assert!(p.all_pieces(&on, |q| q.lower[1] < -PI + 1.0 + 1e-12
            && q.lower[1] > -PI + 1.0 - 1e-12
            && q.upper[1] > -PI + 1.5 - 1e-12));
        assert!(p.any_piece(&b, |q| q.lower[1] == -PI));
        assert!(!p.any_piece(&b, |q| q.lower[1] > PI));
    }
}
