//! Interval arithmetic rounded outward: every operation returns an interval that contains
//! the exact range of the real function over its arguments, so enclosures computed with it
//! are never narrower than the truth.
//!
//! Rust has no directed rounding modes, so each result is computed rounded to nearest and
//! then widened:
//! - `+ - * /` and `sqrt` are correctly rounded (IEEE 754): one ulp outward covers them;
//! - the library's transcendental functions (`sin`, `exp`, `atan`, ...) are not; glibc
//!   documents at most 1 to 2 ulps of error for each on x86-64, and [`LIBM_ULPS`] = 4 ulps
//!   outward covers that with a margin (`tests/interval_rounding.rs` checks every function
//!   against 128-bit references);
//! - integer powers are products, rounded outward at each step.
//!
//! Ranges of non-monotone functions (`sin`, `cos`, even powers, `abs`, `cosh`) include the
//! extrema an interval contains; where an end lies within rounding distance of an extremum
//! of `sin` or `cos`, the extremum is included too (a wider interval, never a narrower one).
//! Partial functions (a quotient by an interval containing 0, `log` or `sqrt` of a range
//! reaching below 0, `tan` across a pole, ...) return an [`IntervalError`] instead of a
//! number: the caller names the expression.

use crate::special;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;

/// Ulps by which a result of the platform's `libm` is widened on each side.
pub const LIBM_ULPS: u32 = 4;

/// A closed interval `[lo, hi]` of reals, `lo <= hi`, both finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

/// Why an operation has no interval result.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntervalError {
    #[error("division by {0}, which contains 0")]
    DivisionByZero(Interval),
    #[error("{function} of {argument}, which leaves its domain {domain}")]
    Domain {
        function: &'static str,
        argument: Interval,
        domain: &'static str,
    },
    #[error("{function} of {argument} is unbounded")]
    Unbounded {
        function: &'static str,
        argument: Interval,
    },
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Shortest round-trip forms: `5e-324`, not 324 digits.
        write!(f, "[{:?}, {:?}]", self.lo, self.hi)
    }
}

/// `x` lowered by `n` ulps (toward -inf).
fn down_by(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_down();
    }
    x
}

/// `x` raised by `n` ulps (toward +inf).
fn up_by(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_up();
    }
    x
}

type Result<T> = std::result::Result<T, IntervalError>;

impl std::ops::Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval::exact(-self.hi, -self.lo)
    }
}

/// The intervals `[lower_i, upper_i]` of a box given by its corners.
pub fn intervals(lower: &[f64], upper: &[f64]) -> Vec<Interval> {
    lower
        .iter()
        .zip(upper)
        .map(|(&lo, &hi)| Interval::new(lo, hi))
        .collect()
}

// `add`, `sub`, `mul` and `div` can fail (overflow, a divisor holding 0), so they return a
// Result, which the operator traits cannot.
#[allow(clippy::should_implement_trait)]
impl Interval {
    /// `[lo, hi]`; the caller guarantees `lo <= hi`.
    pub fn new(lo: f64, hi: f64) -> Self {
        debug_assert!(lo <= hi, "[{lo}, {hi}] is empty");
        Self { lo, hi }
    }

    pub fn point(x: f64) -> Self {
        Self { lo: x, hi: x }
    }

    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// The largest absolute value in the interval.
    pub fn mag(&self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// An interval from bounds rounded to nearest by correctly rounded operations: one ulp
    /// outward, and refused when it is not finite.
    fn rounded(function: &'static str, argument: Interval, lo: f64, hi: f64) -> Result<Self> {
        Self::widened(function, argument, lo, hi, 1)
    }

    /// An interval from bounds computed by `libm`: [`LIBM_ULPS`] outward.
    fn libm(function: &'static str, argument: Interval, lo: f64, hi: f64) -> Result<Self> {
        Self::widened(function, argument, lo, hi, LIBM_ULPS)
    }

    fn widened(
        function: &'static str,
        argument: Interval,
        lo: f64,
        hi: f64,
        ulps: u32,
    ) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(IntervalError::Unbounded { function, argument });
        }
        Ok(Self {
            lo: down_by(lo, ulps),
            hi: up_by(hi, ulps),
        })
    }

    /// An exact result (negation, `abs`, `min`, `max` of exact bounds).
    fn exact(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    pub fn add(self, o: Self) -> Result<Self> {
        Self::rounded("+", self, self.lo + o.lo, self.hi + o.hi)
    }

    pub fn sub(self, o: Self) -> Result<Self> {
        Self::rounded("-", self, self.lo - o.hi, self.hi - o.lo)
    }

    pub fn mul(self, o: Self) -> Result<Self> {
        // 0 x anything is 0 exactly: no ulp to add where a factor is the point 0.
        if self == Self::point(0.0) || o == Self::point(0.0) {
            return Ok(Self::point(0.0));
        }
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self::rounded("*", self, lo, hi)
    }

    pub fn div(self, o: Self) -> Result<Self> {
        if o.contains(0.0) {
            return Err(IntervalError::DivisionByZero(o));
        }
        let q = [
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ];
        let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self::rounded("/", self, lo, hi)
    }

    /// `x^n` for an integer `n` (negative: `1 / x^-n`).
    pub fn powi(self, n: i32) -> Result<Self> {
        if n == 0 {
            return Ok(Self::point(1.0));
        }
        if n < 0 {
            return Self::point(1.0).div(self.powi(-n)?);
        }
        let n = n.unsigned_abs();
        // |x|^n with each product rounded outward: below and above.
        let pow = |a: f64, up: bool| -> f64 {
            let (mut base, mut e, mut acc) = (a, n, 1.0f64);
            while e > 0 {
                if e & 1 == 1 {
                    acc = if up {
                        (acc * base).next_up()
                    } else {
                        (acc * base).next_down()
                    };
                }
                e >>= 1;
                if e > 0 {
                    base = if up {
                        (base * base).next_up()
                    } else {
                        (base * base).next_down()
                    };
                }
            }
            if up { acc } else { acc.max(0.0) }
        };
        let (lo, hi) = if n % 2 == 1 {
            // Odd: increasing. A negative end is -(|x|^n).
            let at = |x: f64, up: bool| {
                if x >= 0.0 { pow(x, up) } else { -pow(-x, !up) }
            };
            (at(self.lo, false), at(self.hi, true))
        } else if self.lo >= 0.0 {
            (pow(self.lo, false), pow(self.hi, true))
        } else if self.hi <= 0.0 {
            (pow(-self.hi, false), pow(-self.lo, true))
        } else {
            (0.0, pow(self.mag(), true))
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(IntervalError::Unbounded {
                function: "^",
                argument: self,
            });
        }
        Ok(Self::exact(lo, hi))
    }

    /// `x^e` for a real exponent: `x >= 0` (`x > 0` for `e < 0`); integer exponents go to
    /// [`Interval::powi`], which allows negative bases.
    pub fn powf(self, e: f64) -> Result<Self> {
        if e.fract() == 0.0 && e.abs() <= f64::from(i32::MAX) {
            return self.powi(e as i32);
        }
        if self.lo < 0.0 || (e < 0.0 && self.lo <= 0.0) {
            return Err(IntervalError::Domain {
                function: "^",
                argument: self,
                domain: if e < 0.0 {
                    "(0, inf) for a negative real exponent"
                } else {
                    "[0, inf) for a real exponent"
                },
            });
        }
        let (a, b) = (self.lo.powf(e), self.hi.powf(e));
        // Monotone: increasing for e > 0, decreasing for e < 0. 0^e = 0 exactly.
        let (lo, hi) = if e > 0.0 { (a, b) } else { (b, a) };
        let r = Self::libm("^", self, lo, hi)?;
        Ok(Self::exact(r.lo.max(0.0), r.hi))
    }

    pub fn sqrt(self) -> Result<Self> {
        if self.lo < 0.0 {
            return Err(IntervalError::Domain {
                function: "sqrt",
                argument: self,
                domain: "[0, inf)",
            });
        }
        let r = Self::rounded("sqrt", self, self.lo.sqrt(), self.hi.sqrt())?;
        Ok(Self::exact(r.lo.max(0.0), r.hi))
    }

    pub fn exp(self) -> Result<Self> {
        let r = Self::libm("exp", self, self.lo.exp(), self.hi.exp())?;
        Ok(Self::exact(r.lo.max(0.0), r.hi))
    }

    pub fn log(self) -> Result<Self> {
        if self.lo <= 0.0 {
            return Err(IntervalError::Domain {
                function: "log",
                argument: self,
                domain: "(0, inf)",
            });
        }
        Self::libm("log", self, self.lo.ln(), self.hi.ln())
    }

    pub fn sin(self) -> Result<Self> {
        self.trig("sin", f64::sin, FRAC_PI_2)
    }

    pub fn cos(self) -> Result<Self> {
        self.trig("cos", f64::cos, 0.0)
    }

    /// A 2 pi-periodic `f` with maxima 1 at `peak + 2 k pi` and minima -1 at
    /// `peak + (2 k + 1) pi`, monotone in between.
    fn trig(self, function: &'static str, f: fn(f64) -> f64, peak: f64) -> Result<Self> {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            return Err(IntervalError::Unbounded {
                function,
                argument: self,
            });
        }
        if self.width() >= 2.0 * PI {
            return Ok(Self::exact(-1.0, 1.0));
        }
        // Whether an extremum at `at + 2 k pi` lies in the interval. The quotients carry
        // rounding errors of a few ulps of the arguments (and pi itself is rounded), so the
        // interval is widened by far more than that for the test: an extremum near an end
        // is included, never missed.
        let slack = 1e-9 * (1.0 + self.mag());
        let contains = |at: f64| {
            let k = ((self.hi + slack - at) / (2.0 * PI)).floor();
            let j = ((self.lo - slack - at) / (2.0 * PI)).ceil();
            k >= j
        };
        let (a, b) = (f(self.lo), f(self.hi));
        let lo = if contains(peak + PI) {
            -1.0
        } else {
            down_by(a.min(b), LIBM_ULPS)
        };
        let hi = if contains(peak) {
            1.0
        } else {
            up_by(a.max(b), LIBM_ULPS)
        };
        Ok(Self::exact(lo.max(-1.0), hi.min(1.0)))
    }

    pub fn tan(self) -> Result<Self> {
        // Poles at pi/2 + k pi: the interval must lie strictly between two of them (with the
        // same slack as sin and cos, so a pole near an end refuses rather than slips by).
        let slack = 1e-9 * (1.0 + self.mag());
        let k = ((self.hi + slack - FRAC_PI_2) / PI).floor();
        let j = ((self.lo - slack - FRAC_PI_2) / PI).ceil();
        if k >= j || !(self.lo.is_finite() && self.hi.is_finite()) {
            return Err(IntervalError::Domain {
                function: "tan",
                argument: self,
                domain: "an interval between two poles pi/2 + k pi",
            });
        }
        Self::libm("tan", self, self.lo.tan(), self.hi.tan())
    }

    pub fn asin(self) -> Result<Self> {
        self.unit_domain("asin")?;
        Self::libm("asin", self, self.lo.asin(), self.hi.asin())
    }

    pub fn acos(self) -> Result<Self> {
        self.unit_domain("acos")?;
        // Decreasing.
        let r = Self::libm("acos", self, self.hi.acos(), self.lo.acos())?;
        Ok(Self::exact(r.lo.max(0.0), r.hi))
    }

    fn unit_domain(self, function: &'static str) -> Result<()> {
        if self.lo < -1.0 || self.hi > 1.0 {
            return Err(IntervalError::Domain {
                function,
                argument: self,
                domain: "[-1, 1]",
            });
        }
        Ok(())
    }

    pub fn atan(self) -> Result<Self> {
        Self::libm("atan", self, self.lo.atan(), self.hi.atan())
    }

    pub fn sinh(self) -> Result<Self> {
        Self::libm("sinh", self, self.lo.sinh(), self.hi.sinh())
    }

    pub fn cosh(self) -> Result<Self> {
        let (a, b) = (self.lo.cosh(), self.hi.cosh());
        let r = if self.contains(0.0) {
            Self::libm("cosh", self, 1.0, a.max(b))?
        } else {
            Self::libm("cosh", self, a.min(b), a.max(b))?
        };
        Ok(Self::exact(r.lo.max(1.0), r.hi))
    }

    pub fn tanh(self) -> Result<Self> {
        let r = Self::libm("tanh", self, self.lo.tanh(), self.hi.tanh())?;
        Ok(Self::exact(r.lo.max(-1.0), r.hi.min(1.0)))
    }

    /// `sin(z) / z` (1 at 0). Its derivative `-int_0^1 s sin(z s) ds` is at most 1/2 in
    /// magnitude, so the value at the midpoint +- half the radius holds the range; and
    /// `1 - z^2 / 6 <= sinc(z) <= 1` everywhere, with `sinc >= -0.2173` (its minimum is
    /// -0.217234 near 4.4934).
    pub fn sinc(self) -> Result<Self> {
        let (m, r) = self.midpoint_radius("sinc")?;
        let at = sinc_at(m)?;
        let spread = up_by(0.5 * r, 1);
        let floor = Interval::point(self.mag())
            .powi(2)?
            .div(Interval::point(6.0))?;
        let floor = down_by(1.0 - floor.hi, 1);
        let lo = down_by(at.lo - spread, 1).max(floor).max(-0.2173);
        let hi = up_by(at.hi + spread, 1).min(1.0);
        Ok(Self::exact(lo, hi))
    }

    /// `sinc'(z) = (z cos z - sin z) / z^2` (0 at 0). `sinc''(z) = -int_0^1 s^2 cos(z s) ds`
    /// is at most 1/3 in magnitude, so the value at the midpoint +- a third of the radius
    /// holds the range; and `|sinc'(z)| <= min(|z| / 3, 1/2)` everywhere.
    pub fn dsinc(self) -> Result<Self> {
        let (m, r) = self.midpoint_radius("dsinc")?;
        let at = dsinc_at(m)?;
        let spread = up_by(r / 3.0, 1);
        let cap = up_by(self.mag() / 3.0, 1).min(0.5);
        let lo = down_by(at.lo - spread, 1).max(-cap);
        let hi = up_by(at.hi + spread, 1).min(cap);
        Ok(Self::exact(lo, hi))
    }

    /// The midpoint and a radius rounded up, of a finite interval.
    fn midpoint_radius(self, function: &'static str) -> Result<(f64, f64)> {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            return Err(IntervalError::Unbounded {
                function,
                argument: self,
            });
        }
        let m = 0.5 * self.lo + 0.5 * self.hi;
        Ok((m, up_by((m - self.lo).max(self.hi - m), 1)))
    }

    pub fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Self::exact(0.0, self.mag())
        }
    }

    pub fn min(self, o: Self) -> Self {
        Self::exact(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    pub fn max(self, o: Self) -> Self {
        Self::exact(self.lo.max(o.lo), self.hi.max(o.hi))
    }

    /// The smallest interval containing both.
    pub fn hull(self, o: Self) -> Self {
        Self::exact(self.lo.min(o.lo), self.hi.max(o.hi))
    }
}

/// An enclosure of `sinc(z)` at the point `z`: the series of [`special::sinc`] near 0 (its
/// remainder below `z^6 / 5040 < 1e-27` there, far inside the widening), the quotient of
/// outward-rounded operations elsewhere.
fn sinc_at(z: f64) -> Result<Interval> {
    if z == 0.0 {
        return Ok(Interval::point(1.0));
    }
    if z.abs() < 1e-4 {
        let v = special::sinc(z);
        return Ok(Interval::exact(down_by(v, 8), up_by(v, 8).min(1.0)));
    }
    Interval::point(z).sin()?.div(Interval::point(z))
}

/// An enclosure of `sinc'(z)` at the point `z`: the five terms of [`special::dsinc`] below
/// [`special::DSINC_SERIES_BELOW`], widened by the next term's bound (`12 |z|^11 / 13!`,
/// the series alternating with falling terms there) and 16 ulps of rounding; the quotient
/// of outward-rounded operations elsewhere.
fn dsinc_at(z: f64) -> Result<Interval> {
    if z == 0.0 {
        return Ok(Interval::point(0.0));
    }
    if z.abs() < special::DSINC_SERIES_BELOW {
        let v = special::dsinc(z);
        let pad = 16.0 * f64::EPSILON * v.abs() + 2e-9 * z.abs().powi(11) + f64::MIN_POSITIVE;
        return Ok(Interval::exact(v - pad, v + pad));
    }
    let x = Interval::point(z);
    x.mul(x.cos()?)?.sub(x.sin()?)?.div(x.mul(x)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_functions_are_refused_with_the_argument() {
        let a = Interval::new(-1.0, 2.0);
        assert_eq!(
            Interval::point(1.0).div(a),
            Err(IntervalError::DivisionByZero(a))
        );
        assert!(a.log().is_err() && a.sqrt().is_err() && a.powf(0.5).is_err());
        assert!(Interval::new(0.5, 1.5).asin().is_err());
        assert!(Interval::new(1.0, 2.0).tan().is_err(), "pi/2 is a pole");
        assert!(Interval::new(600.0, 800.0).exp().is_err(), "overflow");
        assert!(Interval::new(-1.0, 1.0).powi(-2).is_err());
    }

    #[test]
    fn even_powers_and_abs_include_zero_inside() {
        let a = Interval::new(-2.0, 3.0);
        let sq = a.powi(2).unwrap();
        assert!(sq.lo == 0.0 && sq.hi >= 9.0 && sq.hi < 9.0 + 1e-12);
        assert_eq!(a.abs(), Interval::new(0.0, 3.0));
        let cube = a.powi(3).unwrap();
        assert!(cube.lo <= -8.0 && cube.hi >= 27.0);
    }

    #[test]
    fn trig_includes_the_extrema_inside() {
        let s = Interval::new(1.0, 2.0).sin().unwrap();
        assert_eq!(s.hi, 1.0);
        assert!(s.lo <= 1.0f64.sin() && s.lo > 0.84);
        let c = Interval::new(3.0, 3.3).cos().unwrap();
        assert_eq!(c.lo, -1.0);
        assert_eq!(
            Interval::new(-10.0, 10.0).cos().unwrap(),
            Interval::new(-1.0, 1.0)
        );
    }
}
