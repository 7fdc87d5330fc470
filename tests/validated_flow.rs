//! Validated integration contains the exact flow: at every step, the end box contains a
//! 256-bit reference solution (closed forms where the system has one, a 256-bit RK4 at a
//! step far below the enclosure's width for the pendulum), and the boxes stay narrow (below
//! 1e-10, or 1e-9 over 30 steps of the logistic flow and toward the blow-up of `x^2`, where
//! the boxes' own width is carried from step to step; eight orders of magnitude below a cell
//! of the paper's grids), so that they do not hold by being wide. A non-smooth expression at its kink is refused,
//! naming it.

mod common;

use astro_float::{BigFloat, Consts, RoundingMode};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::equations::taylor::{TaylorError, TaylorTape};
use tempo::interval::Interval;
use tempo::validated::{ValidationError, trajectory};

const P: usize = 256;
const RM: RoundingMode = RoundingMode::ToEven;

fn big(x: f64) -> BigFloat {
    BigFloat::from_f64(x, P)
}

fn points(x: &[f64]) -> Vec<Interval> {
    x.iter().map(|&v| Interval::point(v)).collect()
}

/// Every end box of the trajectory contains `exact(t)` at its time, and is narrower than
/// `width`.
fn check_against(
    tape: &TaylorTape,
    x0: &[f64],
    u: &[f64],
    h: f64,
    steps: u32,
    width: f64,
    mut exact: impl FnMut(&BigFloat) -> Vec<BigFloat>,
) {
    let lengths = vec![Interval::point(h); steps as usize];
    let boxes = trajectory(tape, &points(x0), &points(u), &lengths).expect("enclosed");
    for (k, s) in boxes.iter().enumerate() {
        let t = big(h).mul(&big((k + 1) as f64), P, RM);
        let want = exact(&t);
        for (i, (b, w)) in s.end.iter().zip(&want).enumerate() {
            assert!(
                big(b.lo) <= *w && *w <= big(b.hi),
                "step {k}, state {i} from {x0:?}: {b} misses the exact {w}"
            );
            assert!(
                b.width() < width,
                "step {k}, state {i}: {b} is wider than {width:e}"
            );
            let over = s.over_step[i];
            assert!(
                big(over.lo) <= *w && *w <= big(over.hi),
                "step {k}, state {i}: the enclosure over the step {over} misses its end {w}"
            );
        }
    }
}

#[test]
fn the_logistic_flow_is_enclosed() {
    let tape = common::model_of(&["x"], &["u"], &["x * (1 - x)"]).taylor_tape();
    let mut cc = Consts::new().unwrap();
    for x0 in [0.1, 0.5, 0.9, 1.7] {
        check_against(&tape, &[x0], &[0.0], 0.1, 30, 1e-9, |t| {
            // x(t) = 1 / (1 + (1 / x0 - 1) e^-t)
            let e = t.neg().exp(P, RM, &mut cc);
            let a = big(1.0).div(&big(x0), P, RM).sub(&big(1.0), P, RM);
            vec![big(1.0).div(&big(1.0).add(&a.mul(&e, P, RM), P, RM), P, RM)]
        });
    }
}

#[test]
fn a_rotation_is_enclosed() {
    let tape = common::model_of(&["x", "y"], &["u"], &["y", "-x + 0 * u"]).taylor_tape();
    let mut cc = Consts::new().unwrap();
    check_against(&tape, &[1.0, 0.0], &[0.0], 0.3, 20, 1e-10, |t| {
        vec![t.cos(P, RM, &mut cc), t.sin(P, RM, &mut cc).neg()]
    });
}

/// The vehicle of the paper's files, against its closed form at random starts and inputs:
/// the heading turns at `turn = speed tan(steer)`, the position moves on a circle.
#[test]
fn the_vehicle_is_enclosed_at_random_starts_and_inputs() {
    let ode = common::vehicle();
    let tape = ode.model().taylor_tape();
    let mut cc = Consts::new().unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(36);
    for _ in 0..40 {
        let x0 = [
            rng.random_range(0.0..10.0),
            rng.random_range(0.0..10.0),
            rng.random_range(-3.4..3.4),
        ];
        let steer = rng.random_range(0.1..1.0) * if rng.random() { 1.0 } else { -1.0 };
        let u = [rng.random_range(-1.0..1.0), steer];
        let (v, s) = (big(u[0]), big(u[1]));
        let alpha = s
            .tan(P, RM, &mut cc)
            .div(&big(2.0), P, RM)
            .atan(P, RM, &mut cc);
        let turn = v.mul(&s.tan(P, RM, &mut cc), P, RM);
        let radius = v.div(&alpha.cos(P, RM, &mut cc), P, RM).div(&turn, P, RM);
        let phase0 = alpha.add(&big(x0[2]), P, RM);
        check_against(&tape, &x0, &u, 0.03, 10, 1e-10, |t| {
            let phase = phase0.add(&turn.mul(t, P, RM), P, RM);
            let dx = phase
                .sin(P, RM, &mut cc)
                .sub(&phase0.sin(P, RM, &mut cc), P, RM);
            let dy = phase
                .cos(P, RM, &mut cc)
                .sub(&phase0.cos(P, RM, &mut cc), P, RM);
            vec![
                big(x0[0]).add(&radius.mul(&dx, P, RM), P, RM),
                big(x0[1]).sub(&radius.mul(&dy, P, RM), P, RM),
                big(x0[2]).add(&turn.mul(t, P, RM), P, RM),
            ]
        });
    }
}

/// The pendulum has no closed form: the reference is RK4 in 256 bits at a step of 2e-5 s,
/// whose error (of order 1e-19) is far below the enclosure's width.
#[test]
fn the_pendulum_is_enclosed_against_a_256_bit_integration() {
    let ode = common::pendulum();
    let tape = ode.model().taylor_tape();
    let mut cc = Consts::new().unwrap();
    let (x0, u, h) = ([2.5, -1.0], [0.7], 0.05);
    let field = |x: &[BigFloat; 2], cc: &mut Consts| -> [BigFloat; 2] {
        let gl = big(9.81).div(&big(1.0), P, RM);
        [
            x[1].clone(),
            gl.neg()
                .mul(&x[0].sin(P, RM, cc), P, RM)
                .add(&big(u[0]), P, RM),
        ]
    };
    let fine = 2500u32; // RK4 steps per enclosure step
    let dt = big(h).div(&big(f64::from(fine)), P, RM);
    let mut x = [big(x0[0]), big(x0[1])];
    let mut reference = Vec::new();
    for _ in 0..10 {
        for _ in 0..fine {
            let axpy = |a: &[BigFloat; 2], s: &BigFloat, b: &[BigFloat; 2]| -> [BigFloat; 2] {
                std::array::from_fn(|i| a[i].add(&s.mul(&b[i], P, RM), P, RM))
            };
            let half = dt.div(&big(2.0), P, RM);
            let k1 = field(&x, &mut cc);
            let k2 = field(&axpy(&x, &half, &k1), &mut cc);
            let k3 = field(&axpy(&x, &half, &k2), &mut cc);
            let k4 = field(&axpy(&x, &dt, &k3), &mut cc);
            let sixth = dt.div(&big(6.0), P, RM);
            x = std::array::from_fn(|i| {
                let s = k1[i]
                    .add(&k2[i].mul(&big(2.0), P, RM), P, RM)
                    .add(&k3[i].mul(&big(2.0), P, RM), P, RM)
                    .add(&k4[i], P, RM);
                x[i].add(&sixth.mul(&s, P, RM), P, RM)
            });
        }
        reference.push(x.clone());
    }
    let mut at = reference.into_iter();
    check_against(&tape, &x0, &u, h, 10, 1e-10, |_| {
        at.next().expect("one per step").to_vec()
    });
}

/// `x^2` from a box around 0 (an integer power needs no division by its base) and from 1,
/// toward the blow-up of `1 / (1 - t)`.
#[test]
fn a_square_is_enclosed_from_a_box_around_zero_and_toward_its_blow_up() {
    let tape = common::model_of(&["x"], &["u"], &["x^2"]).taylor_tape();
    let boxes = trajectory(
        &tape,
        &[Interval::new(-0.1, 0.1)],
        &points(&[0.0]),
        &[Interval::point(0.1); 10],
    )
    .expect("enclosed");
    for (k, s) in boxes.iter().enumerate() {
        let t = 0.1 * (k + 1) as f64;
        for x0 in [-0.1, -0.05, 0.0, 0.05, 0.1] {
            let exact = x0 / (1.0 - x0 * t);
            assert!(s.end[0].contains(exact), "{} misses {exact}", s.end[0]);
        }
    }
    check_against(&tape, &[1.0], &[0.0], 0.05, 12, 1e-9, |t| {
        vec![big(1.0).div(&big(1.0).sub(t, P, RM), P, RM)]
    });
}

/// `abs(x)` at its kink has no series: refused, naming the expression; away from it, the
/// smooth branch: `x' = x - 1` from 5 is `1 + 4 e^t`.
#[test]
fn a_kink_is_refused_by_name_and_its_smooth_side_is_enclosed() {
    let tape = common::model_of(&["x"], &["u"], &["abs(x) - 1"]).taylor_tape();
    let err = trajectory(
        &tape,
        &points(&[0.0]),
        &points(&[0.0]),
        &[Interval::point(0.1); 3],
    )
    .unwrap_err();
    match err {
        ValidationError::Taylor(TaylorError::NotSmooth { expr, .. }) => {
            assert!(expr.contains("abs(x)"), "{expr}");
        }
        other => panic!("{other}"),
    }
    let mut cc = Consts::new().unwrap();
    check_against(&tape, &[5.0], &[0.0], 0.1, 10, 1e-10, |t| {
        vec![big(1.0).add(&big(4.0).mul(&t.exp(P, RM, &mut cc), P, RM), P, RM)]
    });
}

/// Every function's series through the integrator: `x' = 1`, `y' = g(x)` from `(x0, 0)`
/// makes `y(t)` the integral of `g` from `x0` to `x0 + t`, whose antiderivative is known.
/// The end boxes contain the 256-bit integral, at steps where each recurrence reaches its
/// twelfth order, and stay narrow. `asin` and `acos` run over `[-0.25, 0.25]`: nearer their
/// singularities at 1 the series converge too slowly for a step of 0.1 to stay narrow.
#[test]
fn every_function_series_integrates_to_its_antiderivative() {
    let mut cc = Consts::new().unwrap();
    type Anti = fn(&BigFloat, &mut Consts) -> BigFloat;
    let cases: Vec<(&str, f64, Anti)> = vec![
        ("sin(x)", 0.3, |x, cc| x.cos(P, RM, cc).neg()),
        ("cos(x)", 0.3, |x, cc| x.sin(P, RM, cc)),
        ("exp(x)", 0.3, |x, cc| x.exp(P, RM, cc)),
        ("sinh(x)", 0.3, |x, cc| x.cosh(P, RM, cc)),
        ("cosh(x)", 0.3, |x, cc| x.sinh(P, RM, cc)),
        ("tan(x)", 0.3, |x, cc| x.cos(P, RM, cc).ln(P, RM, cc).neg()),
        ("tanh(x)", 0.3, |x, cc| x.cosh(P, RM, cc).ln(P, RM, cc)),
        ("log(x)", 1.5, |x, cc| {
            x.mul(&x.ln(P, RM, cc), P, RM).sub(x, P, RM)
        }),
        ("sqrt(x)", 1.5, |x, cc| {
            x.pow(&big(1.5), P, RM, cc).mul(&big(2.0 / 3.0), P, RM)
        }),
        ("x^2.5", 1.5, |x, cc| {
            x.pow(&big(3.5), P, RM, cc).div(&big(3.5), P, RM)
        }),
        ("x^-2", 1.5, |x, _| big(1.0).div(x, P, RM).neg()),
        ("x^3", -0.4, |x, _| {
            x.mul(x, P, RM)
                .mul(x, P, RM)
                .mul(x, P, RM)
                .div(&big(4.0), P, RM)
        }),
        ("1 / (1 + x)", 0.3, |x, cc| {
            big(1.0).add(x, P, RM).ln(P, RM, cc)
        }),
        ("atan(x)", 0.3, |x, cc| {
            let sq = big(1.0).add(&x.mul(x, P, RM), P, RM);
            x.mul(&x.atan(P, RM, cc), P, RM)
                .sub(&sq.ln(P, RM, cc).mul(&big(0.5), P, RM), P, RM)
        }),
        ("asin(x)", -0.25, |x, cc| {
            let root = big(1.0).sub(&x.mul(x, P, RM), P, RM).sqrt(P, RM);
            x.mul(&x.asin(P, RM, cc), P, RM).add(&root, P, RM)
        }),
        ("acos(x)", -0.25, |x, cc| {
            let root = big(1.0).sub(&x.mul(x, P, RM), P, RM).sqrt(P, RM);
            x.mul(&x.acos(P, RM, cc), P, RM).sub(&root, P, RM)
        }),
    ];
    for (g, x0, anti) in cases {
        let f = ["1 + 0 * u".to_string(), g.to_string()];
        let f: Vec<&str> = f.iter().map(String::as_str).collect();
        let tape = common::model_of(&["x", "y"], &["u"], &f).taylor_tape();
        let base = anti(&big(x0), &mut cc);
        check_against(&tape, &[x0, 0.0], &[0.0], 0.1, 5, 1e-10, |t| {
            let x = big(x0).add(t, P, RM);
            vec![x.clone(), anti(&x, &mut cc).sub(&base, P, RM)]
        });
    }
}
