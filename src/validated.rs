//! Validated integration of a trajectory under a held input: boxes that provably contain
//! the exact flow, the chain CAPD and VNODE-LP use.
//!
//! Each step of length `h` from a box `X`:
//! 1. **An a-priori enclosure.** A box `B` with `X + [0, h] f(B) ⊆ B`: then every solution
//!    from `X` exists on `[0, h]` and stays in `X + [0, h] f(B)` (the Picard operator maps
//!    `B` into itself). `B` is guessed from `f(X)`, widened, and checked; a step whose check
//!    fails is split in two.
//! 2. **A Taylor expansion with its remainder over the enclosure.** Component by component,
//!    `x_i(h) = sum_{k<K} x_ik(x(0)) h^k + x_iK(x(xi_i)) h^K` for some `xi_i` in `[0, h]`
//!    (Lagrange's remainder); the coefficients at `x(0)` lie in their enclosures over `X`,
//!    and those at `x(xi_i)` in their enclosures over the a-priori box. The sum is
//!    evaluated by Horner's rule in outward interval arithmetic.
//!
//! The coefficients come from [`crate::equations::taylor`]. Nothing here is rounded to
//! nearest: every enclosure holds in exact arithmetic.

use crate::equations::taylor::{TaylorError, TaylorTape};
use crate::interval::{Interval, IntervalError};

/// Taylor order of a step: the remainder is `h^ORDER` times the order's coefficient over
/// the a-priori box. Lower orders left boxes of 1e-9 and more on the paper's plants (whose
/// coefficients grow like `(L h)^k`); 12 keeps them near 1e-12.
pub const ORDER: usize = 12;

/// Halvings of a step whose a-priori enclosure cannot be verified, before giving up.
const MAX_SPLITS: u32 = 12;

/// Why a trajectory could not be enclosed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValidationError {
    #[error(transparent)]
    Taylor(#[from] TaylorError),
    #[error(
        "no a-priori enclosure over a step of {step} s from {from:?}: the field grows too fast there"
    )]
    NoEnclosure { step: Interval, from: Vec<Interval> },
}

impl From<IntervalError> for ValidationError {
    fn from(e: IntervalError) -> Self {
        ValidationError::Taylor(e.into())
    }
}

/// The enclosures of one step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepEnclosure {
    /// Contains `x(h)` for every start in the step's box.
    pub end: Vec<Interval>,
    /// Contains `x(t)` for every `t` in `[0, h]` and every start in the box.
    pub over_step: Vec<Interval>,
}

/// A box around `b`: each side moved out by a tenth of its width and a little more.
fn widened(b: &[Interval]) -> Vec<Interval> {
    b.iter()
        .map(|v| {
            let d = 0.1 * v.width() + 1e-14 * (1.0 + v.mag()) + f64::MIN_POSITIVE;
            Interval::new(v.lo - d, v.hi + d)
        })
        .collect()
}

/// An additive disturbance `xdot = f(x, u) + d`, `d_i` in `[-w_i, w_i]` at every instant:
/// `None` for the undisturbed system. It has no Taylor series (a measurable signal), so it
/// enters only the a-priori enclosures, which hold every solution of the differential
/// inclusion: a Picard step `x + [0, h] (f(B) + D)` inside `B` proves it as for `f` alone.
pub type Disturbance<'a> = Option<&'a [Interval]>;

/// `x + [0, h] (f(b) + d)`, component by component (`h` the step's longest length).
fn picard(
    tape: &TaylorTape,
    x: &[Interval],
    b: &[Interval],
    u: &[Interval],
    d: Disturbance<'_>,
    h: Interval,
) -> Result<Vec<Interval>, ValidationError> {
    let field = tape.solution(b, u, 1)?;
    let span = Interval::new(0.0, h.hi);
    x.iter()
        .zip(&field)
        .enumerate()
        .map(|(i, (xi, fi))| {
            let rate = match d {
                Some(d) => fi[1].add(d[i])?,
                None => fi[1],
            };
            Ok(xi.add(span.mul(rate)?)?)
        })
        .collect()
}

/// The box that holds the boxes `a` and `b`, component by component.
pub fn hull(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    a.iter().zip(b).map(|(p, q)| p.hull(*q)).collect()
}

fn inside(a: &[Interval], b: &[Interval]) -> bool {
    a.iter().zip(b).all(|(p, q)| q.lo <= p.lo && p.hi <= q.hi)
}

/// The a-priori enclosure of a step of `h` from `x` (under the disturbance `d`), or `None`
/// where ten widenings do not verify one.
fn a_priori(
    tape: &TaylorTape,
    x: &[Interval],
    u: &[Interval],
    d: Disturbance<'_>,
    h: Interval,
) -> Result<Option<Vec<Interval>>, ValidationError> {
    let mut guess = widened(&picard(tape, x, x, u, d, h)?);
    for _ in 0..10 {
        let image = match picard(tape, x, &guess, u, d, h) {
            Ok(image) => image,
            // The field is not defined over the guess (a pole, a log's domain): a shorter
            // step may keep inside its domain.
            Err(ValidationError::Taylor(TaylorError::Interval(_))) => return Ok(None),
            Err(e) => return Err(e),
        };
        if inside(&image, &guess) {
            return Ok(Some(image));
        }
        guess = widened(&hull(&image, &guess));
    }
    Ok(None)
}

/// One validated step from the box `x` under the inputs `u` (points or boxes), of a length
/// in `h` (a point, or an interval where the step's end time is known only to rounding):
/// the end box holds `x(t)` for every length `t` in `h`. `None` where no a-priori
/// enclosure is verified (the caller splits the step).
pub fn try_step(
    tape: &TaylorTape,
    x: &[Interval],
    u: &[Interval],
    h: Interval,
) -> Result<Option<StepEnclosure>, ValidationError> {
    let Some(over_step) = a_priori(tape, x, u, None, h)? else {
        return Ok(None);
    };
    let at_start = tape.solution(x, u, ORDER - 1)?;
    let remainder = tape.solution(&over_step, u, ORDER)?;
    let end = at_start
        .iter()
        .zip(&remainder)
        .map(|(c, r)| {
            // Horner: ((r_K h + c_(K-1)) h + ...) h + c_0.
            let mut v = r[ORDER];
            for k in (0..ORDER).rev() {
                v = v.mul(h)?.add(c[k])?;
            }
            Ok(v)
        })
        .collect::<Result<Vec<_>, ValidationError>>()?;
    Ok(Some(StepEnclosure { end, over_step }))
}

/// A validated step of `h` from `x`, split in halves (up to 2^12 parts) where an a-priori
/// enclosure over the whole step is not verified; the enclosure over the step is the hull
/// of the parts'.
pub fn step(
    tape: &TaylorTape,
    x: &[Interval],
    u: &[Interval],
    h: Interval,
) -> Result<StepEnclosure, ValidationError> {
    split(x, h, 0, &|x, h| try_step(tape, x, u, h))
}

/// What one attempt at a step from a box gives: its enclosures, or `None` where the step
/// must be split.
type Attempt<'a> =
    dyn Fn(&[Interval], Interval) -> Result<Option<StepEnclosure>, ValidationError> + 'a;

/// `attempt` over the step `h` from `x`, or over its two halves (the second from the first's
/// end box) where it fails, down to `MAX_SPLITS` halvings.
fn split(
    x: &[Interval],
    h: Interval,
    depth: u32,
    attempt: &Attempt<'_>,
) -> Result<StepEnclosure, ValidationError> {
    if let Some(s) = attempt(x, h)? {
        return Ok(s);
    }
    if depth == MAX_SPLITS {
        return Err(ValidationError::NoEnclosure {
            step: h,
            from: x.to_vec(),
        });
    }
    // Halving the ends is exact.
    let half = Interval::new(h.lo / 2.0, h.hi / 2.0);
    let first = split(x, half, depth + 1, attempt)?;
    let second = split(&first.end, half, depth + 1, attempt)?;
    Ok(StepEnclosure {
        over_step: hull(&first.over_step, &second.over_step),
        end: second.end,
    })
}

/// Steps of the given lengths from `x0`, each by `attempt` (split where it fails), each
/// from the last one's end box.
fn steps(
    x0: &[Interval],
    lengths: &[Interval],
    attempt: &Attempt<'_>,
) -> Result<Vec<StepEnclosure>, ValidationError> {
    let mut x = x0.to_vec();
    let mut out = Vec::with_capacity(lengths.len());
    for &h in lengths {
        let s = split(&x, h, 0, attempt)?;
        x.clone_from(&s.end);
        out.push(s);
    }
    Ok(out)
}

/// Enclosures of every trajectory from the box `x0` over steps of the given lengths, by the
/// a-priori enclosures alone: each step's box (one per length, the hull of its halves where
/// it was split) holds the trajectories over the whole step, and the next step starts from
/// its last part. Looser than [`trajectory`] (no Taylor expansion), and far cheaper: what
/// a region that must hold every trajectory needs. Under a disturbance `d`, every solution
/// of the disturbed system.
pub fn hull_trajectory(
    tape: &TaylorTape,
    x0: &[Interval],
    u: &[Interval],
    d: Disturbance<'_>,
    lengths: &[Interval],
) -> Result<Vec<Vec<Interval>>, ValidationError> {
    // The a-priori box holds the step's end too: it is the end box here.
    let attempt = |x: &[Interval], h| {
        Ok(a_priori(tape, x, u, d, h)?.map(|b| StepEnclosure {
            end: b.clone(),
            over_step: b,
        }))
    };
    Ok(steps(x0, lengths, &attempt)?
        .into_iter()
        .map(|s| s.over_step)
        .collect())
}

/// The validated trajectory from `x0` over steps of the given lengths: each step's
/// enclosures.
pub fn trajectory(
    tape: &TaylorTape,
    x0: &[Interval],
    u: &[Interval],
    lengths: &[Interval],
) -> Result<Vec<StepEnclosure>, ValidationError> {
    steps(x0, lengths, &|x, h| try_step(tape, x, u, h))
}
