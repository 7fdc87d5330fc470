//! The interval arithmetic is rounded outward: every enclosure contains the exact value of
//! its function, computed in 256-bit precision, at the interval's ends and at random points
//! inside, for random intervals and for intervals whose ends lie next to the extrema of
//! `sin` and `cos` and next to the poles of `tan`.

use astro_float::{BigFloat, Consts, RoundingMode};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::f64::consts::{FRAC_PI_2, PI};
use tempo::interval::Interval;

const P: usize = 256;
const RM: RoundingMode = RoundingMode::ToEven;

type Exact = fn(&BigFloat, &mut Consts) -> BigFloat;

fn big(x: f64) -> BigFloat {
    BigFloat::from_f64(x, P)
}

/// `enclosure` contains the exact `f(x)`.
fn holds(enclosure: Interval, exact: &BigFloat) -> bool {
    big(enclosure.lo) <= *exact && *exact <= big(enclosure.hi)
}

/// Checks `enclose` against `exact` on `a` at its ends and at `inside` random points.
fn check(
    name: &str,
    a: Interval,
    enclose: impl Fn(Interval) -> Option<Interval>,
    exact: Exact,
    cc: &mut Consts,
    rng: &mut Xoshiro256PlusPlus,
) -> bool {
    let Some(e) = enclose(a) else {
        return false; // outside the domain: refused, nothing to check
    };
    let mut points = vec![a.lo, a.hi];
    points.extend((0..4).map(|_| a.lo + (a.hi - a.lo) * rng.random::<f64>()));
    for x in points.into_iter().filter(|x| a.contains(*x)) {
        let v = exact(&big(x), cc);
        assert!(holds(e, &v), "{name}({a}) = {e} misses {name}({x}) = {v}");
    }
    true
}

fn random_interval(rng: &mut Xoshiro256PlusPlus, scale: f64) -> Interval {
    let a = scale * (2.0 * rng.random::<f64>() - 1.0);
    let w = scale * rng.random::<f64>().powi(3);
    Interval::new(a, a + w)
}

#[test]
fn every_function_encloses_its_exact_values() {
    let mut cc = Consts::new().unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    type Case = (&'static str, fn(Interval) -> Option<Interval>, Exact, f64);
    let cases: [Case; 18] = [
        ("sin", |a| a.sin().ok(), |x, cc| x.sin(P, RM, cc), 10.0),
        ("cos", |a| a.cos().ok(), |x, cc| x.cos(P, RM, cc), 10.0),
        ("tan", |a| a.tan().ok(), |x, cc| x.tan(P, RM, cc), 3.0),
        ("exp", |a| a.exp().ok(), |x, cc| x.exp(P, RM, cc), 20.0),
        ("log", |a| a.log().ok(), |x, cc| x.ln(P, RM, cc), 50.0),
        ("sqrt", |a| a.sqrt().ok(), |x, _| x.sqrt(P, RM), 50.0),
        ("asin", |a| a.asin().ok(), |x, cc| x.asin(P, RM, cc), 1.0),
        ("acos", |a| a.acos().ok(), |x, cc| x.acos(P, RM, cc), 1.0),
        ("atan", |a| a.atan().ok(), |x, cc| x.atan(P, RM, cc), 30.0),
        ("sinh", |a| a.sinh().ok(), |x, cc| x.sinh(P, RM, cc), 10.0),
        ("cosh", |a| a.cosh().ok(), |x, cc| x.cosh(P, RM, cc), 10.0),
        ("tanh", |a| a.tanh().ok(), |x, cc| x.tanh(P, RM, cc), 5.0),
        ("sinc", |a| a.sinc().ok(), exact_sinc, 12.0),
        ("sinc near 0", |a| a.sinc().ok(), exact_sinc, 3e-4),
        ("dsinc", |a| a.dsinc().ok(), exact_dsinc, 12.0),
        ("dsinc near 0", |a| a.dsinc().ok(), exact_dsinc, 0.3),
        ("x^3", |a| a.powi(3).ok(), |x, _| x.powi(3, P, RM), 5.0),
        ("x^2", |a| a.powi(2).ok(), |x, _| x.powi(2, P, RM), 5.0),
    ];
    for (name, enclose, exact, scale) in cases {
        let mut checked = 0;
        for _ in 0..400 {
            let a = random_interval(&mut rng, scale);
            checked += usize::from(check(name, a, enclose, exact, &mut cc, &mut rng));
        }
        assert!(
            checked > 100,
            "{name}: only {checked} intervals in its domain"
        );
    }
}

fn exact_sinc(x: &BigFloat, cc: &mut Consts) -> BigFloat {
    x.sin(P, RM, cc).div(x, P, RM)
}

fn exact_dsinc(x: &BigFloat, cc: &mut Consts) -> BigFloat {
    // Below 1e-10 the quotient's numerator cancels past 256 bits: the series, whose first
    // dropped term is below 2^-256 of the value there.
    if x.abs() < big(1e-10) {
        let x2 = x.mul(x, P, RM);
        let mut sum = big(0.0);
        let mut power = x.clone();
        for (k, factorial) in [(1, 6.0), (2, 120.0), (3, 5040.0), (4, 362_880.0)] {
            let sign = if k % 2 == 1 { -1.0 } else { 1.0 };
            let term =
                power
                    .mul(&big(sign * 2.0 * f64::from(k)), P, RM)
                    .div(&big(factorial), P, RM);
            sum = sum.add(&term, P, RM);
            power = power.mul(&x2, P, RM);
        }
        return sum;
    }
    let num = x
        .mul(&x.cos(P, RM, cc), P, RM)
        .sub(&x.sin(P, RM, cc), P, RM);
    num.div(&x.mul(x, P, RM), P, RM)
}

#[test]
fn sinc_and_its_derivative_enclose_their_values_at_and_around_0() {
    let mut cc = Consts::new().unwrap();
    // At 0 itself the quotients are 0/0: the values are the limits 1 and 0, held tightly.
    let (s0, d0) = (
        Interval::point(0.0).sinc().unwrap(),
        Interval::point(0.0).dsinc().unwrap(),
    );
    assert!(s0.contains(1.0) && s0.width() < 1e-15, "{s0}");
    assert!(d0.contains(0.0) && d0.width() < 1e-300, "{d0}");
    for &(lo, hi) in &[
        (0.0, 1e-9),
        (-1e-5, 2e-5),
        (-0.05, 0.0),
        (-0.2, 0.3),
        (-4.0, 5.0),
        (4.4, 4.6),
        (1e-300, 1e-299),
    ] {
        let a = Interval::new(lo, hi);
        let (s, d) = (a.sinc().unwrap(), a.dsinc().unwrap());
        for k in 0..=64 {
            let x = lo + (hi - lo) * f64::from(k) / 64.0;
            if x == 0.0 {
                assert!(s.contains(1.0) && d.contains(0.0), "{a}: {s} {d}");
                continue;
            }
            let x = big(x);
            assert!(
                holds(s, &exact_sinc(&x, &mut cc)),
                "sinc({a}) = {s} misses {x}"
            );
            assert!(
                holds(d, &exact_dsinc(&x, &mut cc)),
                "dsinc({a}) = {d} misses {x}"
            );
        }
        // Tight where the interval is narrow: the mean-value spread is its radius's share.
        if hi - lo < 1e-4 {
            assert!(s.width() < 1e-4 && d.width() < 1e-4, "{a}: {s} {d}");
        }
    }
}

#[test]
fn real_powers_enclose_their_exact_values() {
    let mut cc = Consts::new().unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    for e in [0.5, 1.5, -0.5, 2.7, -1.3] {
        for _ in 0..200 {
            let lo = 10.0 * rng.random::<f64>() + 1e-3;
            let a = Interval::new(lo, lo + 5.0 * rng.random::<f64>());
            let enclosure = a.powf(e).unwrap();
            for x in [a.lo, a.hi, 0.5 * (a.lo + a.hi)] {
                let v = big(x).pow(&big(e), P, RM, &mut cc);
                assert!(holds(enclosure, &v), "{a}^{e} = {enclosure} misses {x}^{e}");
            }
        }
    }
}

#[test]
fn products_and_quotients_enclose_every_exact_combination() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    for _ in 0..2_000 {
        let (a, b) = (
            random_interval(&mut rng, 1e3),
            random_interval(&mut rng, 1e3),
        );
        let xs = [a.lo, a.hi, a.lo + (a.hi - a.lo) * rng.random::<f64>()];
        let ys = [b.lo, b.hi, b.lo + (b.hi - b.lo) * rng.random::<f64>()];
        let (sum, diff, product) = (a.add(b).unwrap(), a.sub(b).unwrap(), a.mul(b).unwrap());
        let quotient = a.div(b).ok();
        for x in xs {
            for y in ys {
                let (bx, by) = (big(x), big(y));
                assert!(holds(sum, &bx.add(&by, P, RM)), "{a} + {b}");
                assert!(holds(diff, &bx.sub(&by, P, RM)), "{a} - {b}");
                assert!(holds(product, &bx.mul(&by, P, RM)), "{a} * {b}");
                if let Some(q) = quotient {
                    assert!(holds(q, &bx.div(&by, P, RM)), "{a} / {b}");
                }
            }
        }
    }
}

#[test]
fn intervals_next_to_the_extrema_of_sin_and_cos_and_the_poles_of_tan() {
    let mut cc = Consts::new().unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(10);
    let sin: Exact = |x, cc| x.sin(P, RM, cc);
    let cos: Exact = |x, cc| x.cos(P, RM, cc);
    let tan: Exact = |x, cc| x.tan(P, RM, cc);
    for k in -20i32..=20 {
        // The f64 nearest each extremum and its neighbours, as ends from either side.
        for (at, f, name) in [
            (FRAC_PI_2 + f64::from(k) * PI, sin, "sin"),
            (f64::from(k) * PI, cos, "cos"),
        ] {
            let mut near = at;
            for _ in 0..3 {
                near = near.next_down();
            }
            for _ in 0..7 {
                for w in [0.0, 1e-12, 1e-6, 0.3] {
                    for a in [Interval::new(near, near + w), Interval::new(near - w, near)] {
                        let enclose = |a: Interval| {
                            Some(if name == "sin" {
                                a.sin().unwrap()
                            } else {
                                a.cos().unwrap()
                            })
                        };
                        check(name, a, enclose, f, &mut cc, &mut rng);
                    }
                }
                near = near.next_up();
            }
        }
        // Next to a pole of tan: refused, or an enclosure that holds.
        let pole = FRAC_PI_2 + f64::from(k) * PI;
        for w in [1e-9, 1e-3, 0.5] {
            for a in [
                Interval::new(pole - w, pole.next_down().next_down()),
                Interval::new(pole.next_up().next_up(), pole + w),
            ] {
                check("tan", a, |a| a.tan().ok(), tan, &mut cc, &mut rng);
            }
        }
    }
}
