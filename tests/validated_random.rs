//! The validated enclosure of the experiment files' systems and of random equation systems
//! contains a 256-bit reference solution at every substep: random starts in X and random
//! inputs in U, the reference RK4 in 256 bits at a step 1000 times finer than the
//! enclosure's (its error, of order `(h / 1000)^4`, far below the boxes' widths), with `f`
//! evaluated from the model's expressions in 256 bits. The boxes are also checked narrow, so
//! that they do not hold by being wide.

mod common;

use astro_float::{BigFloat, Consts, RoundingMode};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::path::Path;
use tempo::equations::Model;
use tempo::equations::expr::{Expr, Func, Var};
use tempo::interval::Interval;
use tempo::plan::Experiment;
use tempo::plan::schema::SystemConfig;
use tempo::validated::trajectory;

const P: usize = 256;
const RM: RoundingMode = RoundingMode::ToEven;

fn big(x: f64) -> BigFloat {
    BigFloat::from_f64(x, P)
}

/// `e` at the states `x` and inputs `u`, in 256 bits.
fn eval(e: &Expr, x: &[BigFloat], u: &[BigFloat], cc: &mut Consts) -> BigFloat {
    let mut go = |e: &Expr| eval(e, x, u, cc);
    match e {
        Expr::Num(v) => big(*v),
        Expr::Var(Var::State(i)) => x[*i].clone(),
        Expr::Var(Var::Input(j)) => u[*j].clone(),
        Expr::Neg(a) => go(a).neg(),
        Expr::Add(a, b) => go(a).add(&go(b), P, RM),
        Expr::Sub(a, b) => go(a).sub(&go(b), P, RM),
        Expr::Mul(a, b) => go(a).mul(&go(b), P, RM),
        Expr::Div(a, b) => go(a).div(&go(b), P, RM),
        Expr::PowI(a, n) => {
            let base = go(a);
            let mut r = big(1.0);
            for _ in 0..n.unsigned_abs() {
                r = r.mul(&base, P, RM);
            }
            if *n < 0 { big(1.0).div(&r, P, RM) } else { r }
        }
        Expr::PowF(a, p) => {
            let base = go(a);
            base.pow(&big(*p), P, RM, cc)
        }
        Expr::Call(f, a) => {
            let v = go(a);
            match f {
                Func::Sin => v.sin(P, RM, cc),
                Func::Cos => v.cos(P, RM, cc),
                Func::Tan => v.tan(P, RM, cc),
                Func::Asin => v.asin(P, RM, cc),
                Func::Acos => v.acos(P, RM, cc),
                Func::Atan => v.atan(P, RM, cc),
                Func::Exp => v.exp(P, RM, cc),
                Func::Log => v.ln(P, RM, cc),
                Func::Sqrt => v.sqrt(P, RM),
                Func::Abs => v.abs(),
                Func::Sinh => v.sinh(P, RM, cc),
                Func::Cosh => v.cosh(P, RM, cc),
                Func::Tanh => v.tanh(P, RM, cc),
                Func::Sinc | Func::Dsinc => panic!("refused by the validated mode"),
            }
        }
        Expr::Min(a, b) => {
            let (a, b) = (go(a), go(b));
            if a < b { a } else { b }
        }
        Expr::Max(a, b) => {
            let (a, b) = (go(a), go(b));
            if a > b { a } else { b }
        }
        Expr::Sign(a) => {
            let a = go(a);
            big(if a.is_zero() {
                0.0
            } else if a.is_positive() {
                1.0
            } else {
                -1.0
            })
        }
        Expr::Choose {
            a,
            b,
            if_less,
            otherwise,
        } => {
            if go(a) < go(b) {
                go(if_less)
            } else {
                go(otherwise)
            }
        }
    }
}

fn field(model: &Model, x: &[BigFloat], u: &[BigFloat], cc: &mut Consts) -> Vec<BigFloat> {
    model.f.iter().map(|e| eval(e, x, u, cc)).collect()
}

/// 256-bit RK4 from `x0` over `steps` steps of `h`, `fine` RK4 steps each: the state at the
/// end of every step.
fn reference(
    model: &Model,
    x0: &[f64],
    u: &[f64],
    h: f64,
    steps: usize,
    fine: u32,
) -> Vec<Vec<BigFloat>> {
    let mut cc = Consts::new().unwrap();
    let u: Vec<BigFloat> = u.iter().map(|&v| big(v)).collect();
    let dt = big(h).div(&big(f64::from(fine)), P, RM);
    let half = dt.div(&big(2.0), P, RM);
    let sixth = dt.div(&big(6.0), P, RM);
    let axpy = |a: &[BigFloat], s: &BigFloat, b: &[BigFloat]| -> Vec<BigFloat> {
        a.iter()
            .zip(b)
            .map(|(a, b)| a.add(&s.mul(b, P, RM), P, RM))
            .collect()
    };
    let mut x: Vec<BigFloat> = x0.iter().map(|&v| big(v)).collect();
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        for _ in 0..fine {
            let k1 = field(model, &x, &u, &mut cc);
            let k2 = field(model, &axpy(&x, &half, &k1), &u, &mut cc);
            let k3 = field(model, &axpy(&x, &half, &k2), &u, &mut cc);
            let k4 = field(model, &axpy(&x, &dt, &k3), &u, &mut cc);
            x = (0..x.len())
                .map(|i| {
                    let s = k1[i]
                        .add(&k2[i].mul(&big(2.0), P, RM), P, RM)
                        .add(&k3[i].mul(&big(2.0), P, RM), P, RM)
                        .add(&k4[i], P, RM);
                    x[i].add(&sixth.mul(&s, P, RM), P, RM)
                })
                .collect();
        }
        out.push(x.clone());
    }
    out
}

/// The validated trajectory from `x0` under `u` contains the reference at every step, and
/// each box is narrower than `1e-8 (1 + |x|)`. Returns false where the validated mode
/// cannot enclose the trajectory (the caller counts those).
fn enclosed(model: &Model, x0: &[f64], u: &[f64], h: f64, steps: usize) -> bool {
    let tape = model.taylor_tape();
    let points = |v: &[f64]| v.iter().map(|&x| Interval::point(x)).collect::<Vec<_>>();
    let lengths = vec![Interval::point(h); steps];
    let Ok(boxes) = trajectory(&tape, &points(x0), &points(u), &lengths) else {
        return false;
    };
    let want = reference(model, x0, u, h, steps, 1000);
    for (k, (s, w)) in boxes.iter().zip(&want).enumerate() {
        for (i, (b, w)) in s.end.iter().zip(w).enumerate() {
            assert!(
                big(b.lo) <= *w && *w <= big(b.hi),
                "{:?}, step {k}, state {i} from {x0:?} under {u:?}: {b} misses {w}",
                model.f_text
            );
            assert!(
                b.width() < 1e-8 * (1.0 + b.mag()),
                "{:?}, step {k}, state {i}: {b} is wide",
                model.f_text
            );
        }
    }
    true
}

fn model_of_file(file: &Path) -> (Model, Experiment) {
    let exp = Experiment::load(file).unwrap();
    let SystemConfig::Ode(s) = &exp.config.system;
    let model = Model::new(&tempo::equations::Equations {
        states: &s.states,
        inputs: &s.inputs,
        parameters: &s.parameters,
        definitions: &s.definitions,
        f: &s.f,
    })
    .unwrap();
    (model, exp)
}

#[test]
fn the_experiment_files_systems_are_enclosed_at_random_starts_and_inputs() {
    let mut files: Vec<_> = std::fs::read_dir("experiments")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(256);
    let mut seen = std::collections::BTreeSet::new();
    let mut checked = 0;
    for file in &files {
        let (model, exp) = model_of_file(file);
        // One check per distinct system (most files share the paper's two).
        if !seen.insert(model.f_text.clone()) || model.taylor_tape().without_series().is_some() {
            continue;
        }
        let (x, u) = (&exp.config.state, &exp.config.input);
        let h = exp.config.integration.max_substep.min(0.05);
        for _ in 0..2 {
            let x0: Vec<f64> = (0..x.lower.len())
                .map(|i| rng.random_range(x.lower[i]..=x.upper[i]))
                .collect();
            let u0: Vec<f64> = (0..u.lower.len())
                .map(|i| rng.random_range(u.lower[i]..=u.upper[i]))
                .collect();
            assert!(
                enclosed(&model, &x0, &u0, h, 4),
                "{}: no enclosure from {x0:?} under {u0:?}",
                file.display()
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 8,
        "{checked} trajectories of {} systems",
        seen.len()
    );
}

/// A random smooth expression in the states `x`, `y` and the input `u`, of depth `d`.
fn random_expr(rng: &mut Xoshiro256PlusPlus, d: u32) -> String {
    let leaf = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..4) {
        0 => "x".to_string(),
        1 => "y".to_string(),
        2 => "u".to_string(),
        _ => format!("{:.3}", rng.random_range(-2.0..2.0)),
    };
    if d == 0 {
        return leaf(rng);
    }
    let a = random_expr(rng, d - 1);
    match rng.random_range(0..8) {
        0 => format!("({a}) + ({})", random_expr(rng, d - 1)),
        1 => format!("({a}) - ({})", random_expr(rng, d - 1)),
        2 => format!("({a}) * ({})", random_expr(rng, d - 1)),
        3 => format!("sin({a})"),
        4 => format!("cos({a})"),
        5 => format!("atan({a})"),
        6 => format!("tanh({a})"),
        _ => format!("({a}) / (2 + ({})^2)", random_expr(rng, d - 1)),
    }
}

#[test]
fn random_equation_systems_are_enclosed() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(36);
    let mut checked = 0;
    for _ in 0..8 {
        let f = [random_expr(&mut rng, 3), random_expr(&mut rng, 3)];
        let model = common::model_of(&["x", "y"], &["u"], &[&f[0], &f[1]]);
        let x0 = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let u = [rng.random_range(-1.0..1.0)];
        // Random fields may grow fast: a field the mode cannot enclose over a step is
        // skipped, and most must be enclosed.
        if enclosed(&model, &x0, &u, 0.05, 4) {
            checked += 1;
        }
    }
    assert!(checked >= 6, "only {checked} of 8 random systems enclosed");
}
