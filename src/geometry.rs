//! Axis-aligned boxes in `R^N`: the shape of state sets, cells, reachable-set bounds and
//! specification sets.

use std::fmt;

/// A closed axis-aligned box `[lower_0, upper_0] x ... x [lower_{N-1}, upper_{N-1}]`.
///
/// A degenerate box (`lower_i == upper_i`) is allowed: it is how a single initial state is
/// written. An empty box (`lower_i > upper_i`) cannot be constructed through [`Hyperbox::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hyperbox<const N: usize> {
    pub lower: [f64; N],
    pub upper: [f64; N],
}

/// Why a box could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BoxError {
    #[error("dimension {dim}: lower bound {lower} is above upper bound {upper}")]
    Empty { dim: usize, lower: f64, upper: f64 },
    #[error("dimension {dim}: bound is not a finite number")]
    NotFinite { dim: usize },
}

impl<const N: usize> Hyperbox<N> {
    /// A box, refused when a bound is not finite or a lower bound exceeds its upper bound.
    pub fn new(lower: [f64; N], upper: [f64; N]) -> Result<Self, BoxError> {
        for dim in 0..N {
            if !lower[dim].is_finite() || !upper[dim].is_finite() {
                return Err(BoxError::NotFinite { dim });
            }
            if lower[dim] > upper[dim] {
                return Err(BoxError::Empty {
                    dim,
                    lower: lower[dim],
                    upper: upper[dim],
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The box `centre +- radius`.
    pub fn around(centre: &[f64; N], radius: &[f64; N]) -> Self {
        Self {
            lower: std::array::from_fn(|i| centre[i] - radius[i]),
            upper: std::array::from_fn(|i| centre[i] + radius[i]),
        }
    }

    pub fn centre(&self) -> [f64; N] {
        std::array::from_fn(|i| 0.5 * (self.lower[i] + self.upper[i]))
    }

    pub fn width(&self, dim: usize) -> f64 {
        self.upper[dim] - self.lower[dim]
    }

    /// Whether the box is a single point (every width zero).
    pub fn is_point(&self) -> bool {
        self.lower == self.upper
    }

    /// Whether the closed box contains `x`.
    pub fn contains_point(&self, x: &[f64; N]) -> bool {
        (0..N).all(|i| self.lower[i] <= x[i] && x[i] <= self.upper[i])
    }

    /// Whether `other` lies inside this box (boundaries may touch).
    pub fn contains_box(&self, other: &Self) -> bool {
        (0..N).all(|i| self.lower[i] <= other.lower[i] && other.upper[i] <= self.upper[i])
    }

    /// Whether the two closed boxes share at least one point (touching counts).
    pub fn meets(&self, other: &Self) -> bool {
        (0..N).all(|i| self.lower[i] <= other.upper[i] && other.lower[i] <= self.upper[i])
    }

    /// The common part of the two closed boxes, when they meet.
    pub fn intersection(&self, other: &Self) -> Option<Self> {
        self.meets(other).then(|| Self {
            lower: std::array::from_fn(|i| self.lower[i].max(other.lower[i])),
            upper: std::array::from_fn(|i| self.upper[i].min(other.upper[i])),
        })
    }
}

impl<const N: usize> fmt::Display for Hyperbox<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in 0..N {
            if i > 0 {
                write!(f, " x ")?;
            }
            write!(f, "[{}, {}]", self.lower[i], self.upper[i])?;
        }
        Ok(())
    }
}

/// Boxes whose union is the closure of `domain` minus the boxes `inside`: the product of
/// the slabs between every face of `domain` and of `inside` (clipped to it), less the slab
/// boxes that lie in one of `inside`. Each slab box lies in an `inside` box or meets the
/// union only on faces, so the boxes cover exactly the part of `domain` outside it.
pub fn complement_boxes<const N: usize>(
    domain: &Hyperbox<N>,
    inside: &[Hyperbox<N>],
) -> Vec<Hyperbox<N>> {
    let breaks: [Vec<f64>; N] = std::array::from_fn(|i| {
        let mut b = vec![domain.lower[i], domain.upper[i]];
        for s in inside {
            b.extend([s.lower[i], s.upper[i]].map(|v| v.clamp(domain.lower[i], domain.upper[i])));
        }
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    });
    let counts: [usize; N] = std::array::from_fn(|i| breaks[i].len().saturating_sub(1));
    let total: usize = counts.iter().product();
    let mut out = Vec::new();
    for k in 0..total {
        let mut rest = k;
        let mut slab = *domain;
        for i in 0..N {
            let j = rest % counts[i];
            rest /= counts[i];
            slab.lower[i] = breaks[i][j];
            slab.upper[i] = breaks[i][j + 1];
        }
        if !inside.iter().any(|s| s.contains_box(&slab)) {
            out.push(slab);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_non_finite_boxes_are_refused() {
        assert_eq!(
            Hyperbox::new([0.0, 1.0], [1.0, 0.5]),
            Err(BoxError::Empty {
                dim: 1,
                lower: 1.0,
                upper: 0.5
            })
        );
        assert!(Hyperbox::new([f64::NAN], [1.0]).is_err());
        assert!(Hyperbox::new([0.0], [0.0]).is_ok(), "a point is a box");
    }

    #[test]
    fn touching_boxes_meet_and_disjoint_ones_do_not() {
        let a = Hyperbox::new([0.0, 0.0], [1.0, 1.0]).unwrap();
        let b = Hyperbox::new([1.0, 0.5], [2.0, 2.0]).unwrap();
        let c = Hyperbox::new([1.0 + 1e-12, 0.5], [2.0, 2.0]).unwrap();
        assert!(a.meets(&b) && b.meets(&a));
        assert!(!a.meets(&c));
        assert!(a.contains_box(&Hyperbox::new([0.0, 0.2], [1.0, 0.3]).unwrap()));
        assert!(!a.contains_box(&b));
    }

    #[test]
    fn the_complement_covers_what_the_boxes_leave_and_nothing_inside_them() {
        let domain = Hyperbox::new([0.0, 0.0], [4.0, 3.0]).unwrap();
        let inside = [
            Hyperbox::new([1.0, 1.0], [2.0, 2.0]).unwrap(),
            Hyperbox::new([2.0, 0.5], [5.0, 1.5]).unwrap(),
        ];
        let out = complement_boxes(&domain, &inside);
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let x = [4.0 * next(), 3.0 * next()];
            let strictly_in = inside
                .iter()
                .any(|b| (0..2).all(|i| b.lower[i] < x[i] && x[i] < b.upper[i]));
            let in_union = inside.iter().any(|b| b.contains_point(&x));
            let covered = out.iter().any(|b| b.contains_point(&x));
            assert!(
                !(strictly_in && covered),
                "{x:?} inside a box is in the complement"
            );
            assert!(
                in_union || covered,
                "{x:?} outside the boxes is not covered"
            );
        }
        // No safe boxes: the domain itself.
        assert_eq!(complement_boxes(&domain, &[]), vec![domain]);
        // A box covering the domain leaves nothing.
        assert!(complement_boxes(&domain, &[domain]).is_empty());
    }
}
