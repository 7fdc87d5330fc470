//! Upper bounds on the growth bound's radius that hold in exact arithmetic: entry by entry,
//! `Phi >= exp(L t)` and `Gamma >= integral of exp(L s) over [0, t]` for a Metzler `L`,
//! every rounding directed upward.
//!
//! [`crate::growth_radius`] computes the same matrices rounded to nearest: accurate to a few
//! units in the last place, but on either side of the truth. Here nothing is subtracted, so
//! rounding up at each operation gives an upper bound:
//! - `exp([[L, I], [0, 0]] t)` holds `Phi` and `Gamma` as its top blocks. Its matrix `E` is
//!   Metzler, so `B = E + c I` with `c = max(0, -min_i L_ii)` is non-negative, and
//!   `exp(E t) = exp(-c t) exp(B t)`;
//! - `exp(B t)` of a non-negative matrix is a sum of non-negative terms, increasing in every
//!   entry of `B`: each sum and product rounded up only raises it. The matrix is scaled by
//!   `2^-s` to norm at most 1/2, summed to 30 terms, the tail bounded by the norm's powers
//!   (every entry of `A^k` is at most `|A|^k` in the max-row-sum norm) and added to every
//!   entry, and squared `s` times;
//! - `exp(-c t)` is bounded above by the outward interval exponential of `-c t` rounded
//!   down.
//!
//! `tests/radius_enclosure.rs` checks the bounds against 256-bit references: never below,
//! and above by at most a few units in the last place per operation.

use crate::interval::Interval;
use crate::system::{GrowthMatrix, State};

/// Taylor terms of the scaled exponential; at norm 1/2 the tail is below `1e-43`, so that
/// the bound on it, added to every entry, stays below the rounding of entries many orders of
/// magnitude smaller than their row (a contracting diagonal beside a growing one).
const TERMS: u32 = 30;

/// Why a radius cannot be enclosed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RadiusError {
    #[error(
        "the growth-bound matrix has the negative off-diagonal entry L[{row}][{col}] = {value}: a Metzler bound needs every off-diagonal entry at least 0"
    )]
    NotMetzler { row: usize, col: usize, value: f64 },
    #[error("the time {0} is not a finite number of seconds at least 0")]
    BadTime(f64),
}

/// Upper bounds on `exp(L t)` and its integral over `[0, t]`, entry by entry.
#[derive(Clone, Debug, PartialEq)]
pub struct RadiusEnclosure<const N: usize> {
    pub phi: GrowthMatrix<N>,
    pub gamma: GrowthMatrix<N>,
}

impl<const N: usize> RadiusEnclosure<N> {
    /// The enclosure for `L` (Metzler) over `t` seconds. An entry of `L` that is not finite
    /// gives infinite bounds: nothing is claimed.
    pub fn new(l: &GrowthMatrix<N>, t: f64) -> Result<Self, RadiusError> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(RadiusError::BadTime(t));
        }
        for row in 0..N {
            for col in 0..N {
                let value = l[(row, col)];
                if row != col && value < 0.0 {
                    return Err(RadiusError::NotMetzler { row, col, value });
                }
            }
        }
        if l.iter().any(|v| !v.is_finite()) {
            return Ok(Self {
                phi: GrowthMatrix::<N>::from_element(f64::INFINITY),
                gamma: GrowthMatrix::<N>::from_element(f64::INFINITY),
            });
        }
        let n = 2 * N;
        // c = max(0, -min L_ii): exact (a negation).
        let c = (0..N).map(|i| -l[(i, i)]).fold(0.0, f64::max);
        // B = [[L, I], [0, 0]] + c I, non-negative, each entry rounded up.
        let mut b = Square::zeros(n);
        for i in 0..N {
            for j in 0..N {
                b.set(
                    i,
                    j,
                    if i == j {
                        add_up(l[(i, j)], c)
                    } else {
                        l[(i, j)]
                    },
                );
            }
            b.set(i, N + i, 1.0);
            b.set(N + i, N + i, c);
        }
        let exp_bt = exp_non_negative(&b.scaled_up(t));
        // exp(-c t) <= exp(-(c t rounded down)).
        let ct_down = if c == 0.0 || t == 0.0 {
            0.0
        } else {
            (c * t).next_down().max(0.0)
        };
        let factor = Interval::point(-ct_down)
            .exp()
            .map_or(1.0, |e| e.hi.min(1.0));
        let block = |row: usize, col: usize| {
            GrowthMatrix::<N>::from_fn(|i, j| {
                let v = mul_up(factor, exp_bt.get(row + i, col + j));
                if v.is_nan() { f64::INFINITY } else { v }
            })
        };
        Ok(Self {
            phi: block(0, 0),
            gamma: block(0, N),
        })
    }

    /// An upper bound on `exp(L t) r0 + Gamma w` for `r0, w >= 0`, entry by entry.
    pub fn radius(&self, r0: &State<N>, w: &State<N>) -> State<N> {
        std::array::from_fn(|i| {
            let mut r = 0.0;
            for j in 0..N {
                r = add_up(r, mul_up(self.phi[(i, j)], r0[j]));
                r = add_up(r, mul_up(self.gamma[(i, j)], w[j]));
            }
            r
        })
    }
}

/// `a + b` rounded up, for `a, b` not NaN (a correctly rounded sum is within one unit).
pub(crate) fn add_up(a: f64, b: f64) -> f64 {
    if a == 0.0 {
        b
    } else if b == 0.0 {
        a
    } else {
        (a + b).next_up()
    }
}

/// `a b` rounded up, for `a, b >= 0` (exact where a factor is 0).
fn mul_up(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        0.0
    } else {
        (a * b).next_up()
    }
}

/// `a / k` rounded up, for `a >= 0` and `k > 0`.
fn div_up(a: f64, k: f64) -> f64 {
    if a == 0.0 { 0.0 } else { (a / k).next_up() }
}

/// A small dense square matrix of non-negative entries, row-major.
#[derive(Clone, Debug)]
struct Square {
    n: usize,
    entries: Vec<f64>,
}

impl Square {
    fn zeros(n: usize) -> Self {
        Self {
            n,
            entries: vec![0.0; n * n],
        }
    }

    fn identity(n: usize) -> Self {
        let mut m = Self::zeros(n);
        for i in 0..n {
            m.set(i, i, 1.0);
        }
        m
    }

    fn get(&self, i: usize, j: usize) -> f64 {
        self.entries[i * self.n + j]
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.entries[i * self.n + j] = v;
    }

    fn scaled_up(&self, s: f64) -> Self {
        Self {
            n: self.n,
            entries: self.entries.iter().map(|&v| mul_up(v, s)).collect(),
        }
    }

    /// The max-row-sum norm, rounded up.
    fn norm_up(&self) -> f64 {
        (0..self.n)
            .map(|i| (0..self.n).fold(0.0, |s, j| add_up(s, self.get(i, j))))
            .fold(0.0, f64::max)
    }

    /// `self * other`, every sum and product rounded up.
    fn product_up(&self, other: &Self) -> Self {
        let n = self.n;
        let mut out = Self::zeros(n);
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s = add_up(s, mul_up(self.get(i, k), other.get(k, j)));
                }
                out.set(i, j, s);
            }
        }
        out
    }
}

/// An upper bound on `exp(a)` for a non-negative `a`, entry by entry.
fn exp_non_negative(a: &Square) -> Square {
    let n = a.n;
    // Scale to norm at most 1/2 by a power of two.
    let norm = a.norm_up();
    if !norm.is_finite() {
        // `L t` overflowed: no finite bound.
        return Square {
            n,
            entries: vec![f64::INFINITY; n * n],
        };
    }
    let mut squarings = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 1100 {
        scale *= 0.5;
        squarings += 1;
    }
    let scaled = a.scaled_up(scale);
    // At most 1/2 but for the rounding up of the scaled entries; the tail bound below
    // holds for any norm below TERMS + 2.
    let x = scaled.norm_up();
    let mut term = Square::identity(n);
    let mut sum = Square::identity(n);
    for k in 1..=TERMS {
        let next = term.product_up(&scaled);
        term = Square {
            n,
            entries: next
                .entries
                .iter()
                .map(|&v| div_up(v, f64::from(k)))
                .collect(),
        };
        for (s, &t) in sum.entries.iter_mut().zip(&term.entries) {
            *s = add_up(*s, t);
        }
    }
    // The tail: every entry of the sum over k > TERMS of scaled^k / k! is at most
    // x^(TERMS + 1) / (TERMS + 1)! / (1 - x / (TERMS + 2)).
    let mut tail = 1.0f64;
    for k in 1..=TERMS + 1 {
        tail = div_up(mul_up(tail, x), f64::from(k));
    }
    let ratio = div_up(x, f64::from(TERMS + 2));
    let denominator = (1.0 - ratio).next_down();
    let tail = div_up(tail, denominator);
    for s in sum.entries.iter_mut() {
        *s = add_up(*s, tail);
    }
    for _ in 0..squarings {
        sum = sum.product_up(&sum);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_negative_off_diagonal_and_a_bad_time_are_refused() {
        let l = GrowthMatrix::<2>::new(0.0, -1.0, 0.0, 0.0);
        assert!(matches!(
            RadiusEnclosure::new(&l, 0.1),
            Err(RadiusError::NotMetzler { row: 0, col: 1, .. })
        ));
        let l = GrowthMatrix::<2>::zeros();
        assert!(RadiusEnclosure::new(&l, -0.1).is_err());
        assert!(RadiusEnclosure::new(&l, f64::NAN).is_err());
    }

    #[test]
    fn the_zero_matrix_gives_the_identity_and_t() {
        let e = RadiusEnclosure::new(&GrowthMatrix::<2>::zeros(), 0.3).unwrap();
        for i in 0..2 {
            for j in 0..2 {
                let (phi, gamma) = (e.phi[(i, j)], e.gamma[(i, j)]);
                let (want_phi, want_gamma) = if i == j { (1.0, 0.3) } else { (0.0, 0.0) };
                assert!(phi >= want_phi && phi <= want_phi + 1e-15, "{phi}");
                assert!(
                    gamma >= want_gamma && gamma <= want_gamma + 1e-15,
                    "{gamma}"
                );
            }
        }
    }

    #[test]
    fn an_infinite_entry_claims_nothing() {
        let l = GrowthMatrix::<2>::new(f64::INFINITY, 0.0, 0.0, 0.0);
        let e = RadiusEnclosure::new(&l, 0.1).unwrap();
        assert!(e.radius(&[1.0, 1.0], &[0.0, 0.0])[0].is_infinite());
    }
}
