//! The vector field compiled to machine code computes what the tape interpreter computes, bit
//! for bit, on random expressions and their derivatives (which bring in `sign` and the
//! choices of `min` and `max`), at random points in and outside the functions' domains; and
//! so does the compiled RK4 step.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use tempo::equations::compiled::CompiledTape;
use tempo::equations::expr::Expr;
use tempo::equations::tape::{MAX_TERMS, Tape};
use tempo::equations::{Equations, Model};
use tempo::geometry::Hyperbox;
use tempo::system::{ControlSystem, GrowthMatrix, Input, Ode, State, classical_rk4_increment};

/// The field through the tape interpreter, for the RK4 step through it.
struct Interpreted(Tape);

impl ControlSystem<3, 2> for Interpreted {
    type InputTerms = (Input<2>, [f64; MAX_TERMS]);
    type ExactPass = ();

    fn name(&self) -> &'static str {
        "interpreted"
    }

    fn input_terms(&self, u: &Input<2>) -> Self::InputTerms {
        (*u, self.0.terms(u))
    }

    fn vector_field_with(&self, x: &State<3>, (u, terms): &Self::InputTerms) -> State<3> {
        let mut out = [0.0; 3];
        self.0.eval(x, u, terms, &mut out);
        out
    }

    fn growth_bound(&self, _: &Input<2>, _: &Hyperbox<3>) -> GrowthMatrix<3> {
        unreachable!("only the field is compared")
    }

    fn field_enclosure(&self, _: &Input<2>, _: &Hyperbox<3>) -> Hyperbox<3> {
        unreachable!("only the field is compared")
    }
}

/// A random expression over the states `x0`, `x1`, `x2` and the inputs `u0`, `u1`: every
/// operation of the grammar.
fn random_expr(rng: &mut Xoshiro256PlusPlus, depth: u32) -> String {
    let leaf = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..6) {
        0 => "x0".to_string(),
        1 => "x1".to_string(),
        2 => "x2".to_string(),
        3 => "u0".to_string(),
        4 => "u1".to_string(),
        _ => format!("{:.3}", rng.random_range(-3.0..3.0)),
    };
    if depth == 0 || rng.random_range(0.0..1.0) < 0.15 {
        return leaf(rng);
    }
    let sub = |rng: &mut Xoshiro256PlusPlus| random_expr(rng, depth - 1);
    match rng.random_range(0..12) {
        0..=3 => {
            let (a, b) = (sub(rng), sub(rng));
            let op = ["+", "-", "*", "/"][rng.random_range(0..4)];
            format!("({a} {op} {b})")
        }
        4..=7 => {
            let a = sub(rng);
            let f = [
                "sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs", "sinh",
                "cosh", "tanh", "sinc", "dsinc",
            ][rng.random_range(0..15)];
            format!("{f}({a})")
        }
        8 => {
            let (a, b) = (sub(rng), sub(rng));
            format!("{}({a}, {b})", ["min", "max"][rng.random_range(0..2)])
        }
        9 => {
            let a = sub(rng);
            format!("({a})^{}", rng.random_range(-3..5))
        }
        10 => {
            let a = sub(rng);
            format!("({a})^{:.2}", rng.random_range(0.1..3.0))
        }
        _ => format!("-({})", sub(rng)),
    }
}

fn model(f: &[String]) -> Option<Model> {
    let names = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    let (states, inputs) = (names("x", 3), names("u", 2));
    let (parameters, definitions) = (BTreeMap::new(), BTreeMap::new());
    Model::new(&Equations {
        states: &states,
        inputs: &inputs,
        parameters: &parameters,
        definitions: &definitions,
        f,
    })
    .ok()
}

/// Equal bits, or both NaN (the payload of a NaN is not a value).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Compares the two evaluations of `exprs` at `points` random points; the number of finite
/// values compared.
fn compare(exprs: &[Expr], rng: &mut Xoshiro256PlusPlus, points: usize, what: &str) -> usize {
    let tape = Tape::new(exprs);
    let code = CompiledTape::new(&tape, 3, 2).expect("this host compiles");
    let mut finite = 0;
    let (mut a, mut b) = (vec![0.0; exprs.len()], vec![0.0; exprs.len()]);
    for _ in 0..points {
        let x: Vec<f64> = (0..3).map(|_| rng.random_range(-4.0..4.0)).collect();
        let u: Vec<f64> = (0..2).map(|_| rng.random_range(-2.0..2.0)).collect();
        let terms: [f64; MAX_TERMS] = tape.terms(&u);
        tape.eval(&x, &u, &terms, &mut a);
        code.eval(&x, &u, &terms, &mut b);
        for (k, (&p, &q)) in a.iter().zip(&b).enumerate() {
            assert!(
                same(p, q),
                "{what} output {k} at x = {x:?}, u = {u:?}: interpreted {p:e} ({:#x}), \
                 compiled {q:e} ({:#x})",
                p.to_bits(),
                q.to_bits()
            );
            finite += usize::from(p.is_finite());
        }
    }
    finite
}

/// One RK4 step of the compiled system against the classical step through the interpreter,
/// bit for bit, at random states and steps.
fn compare_steps(m: Model, rng: &mut Xoshiro256PlusPlus, points: usize, what: &str) {
    let interpreted = Interpreted(Tape::new(&m.f));
    let ode = Ode::<3, 2>::new(m);
    for _ in 0..points {
        let x: State<3> = std::array::from_fn(|_| rng.random_range(-4.0..4.0));
        let u: Input<2> = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
        let h = rng.random_range(1e-3..0.5);
        let want = classical_rk4_increment(&interpreted, &interpreted.input_terms(&u), &x, h);
        let got = ode.rk4_increment(&x, &ode.input_terms(&u), h);
        for i in 0..3 {
            assert!(
                same(want[i], got[i]),
                "{what}: RK4 increment {i} at x = {x:?}, u = {u:?}, h = {h}: interpreted \
                 {:e}, compiled {:e}",
                want[i],
                got[i]
            );
        }
        // Consecutive steps in one compiled call: each step `x + increment` of the
        // interpreter, none fused (0 steps leave the state).
        let steps = rng.random_range(0..7);
        let mut want = x;
        for _ in 0..steps {
            let d = classical_rk4_increment(&interpreted, &interpreted.input_terms(&u), &want, h);
            want = std::array::from_fn(|i| want[i] + d[i]);
        }
        let got = ode.rk4_steps(&x, &ode.input_terms(&u), h, steps);
        for i in 0..3 {
            assert!(
                same(want[i], got[i]),
                "{what}: {steps} RK4 steps, state {i} from x = {x:?}, u = {u:?}, h = {h}: \
                 interpreted {:e}, compiled {:e}",
                want[i],
                got[i]
            );
        }
    }
}

#[test]
fn compiled_fields_and_jacobians_equal_the_interpreter_bit_for_bit() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(35);
    let (mut systems, mut finite) = (0, 0);
    while systems < 300 {
        let depth = rng.random_range(1..6);
        let f: Vec<String> = (0..3).map(|_| random_expr(&mut rng, depth)).collect();
        let Some(m) = model(&f) else { continue };
        systems += 1;
        finite += compare(&m.f, &mut rng, 200, &format!("f = {f:?}"));
        compare_steps(m.clone(), &mut rng, 50, &format!("f = {f:?}"));
        let entries: Vec<Expr> = m.jacobian.iter().flatten().cloned().collect();
        finite += compare(
            &entries,
            &mut rng,
            50,
            &format!("the Jacobian of f = {f:?}"),
        );
    }
    // Most values are finite: the comparison is not one of NaNs.
    assert!(finite > 150_000, "{finite} finite values compared");
}

/// A tape longer than the interpreter's stack slots, and one whose outputs share slots.
#[test]
fn long_and_shared_tapes_compile_to_the_same_values() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(36);
    let long = (1..=120)
        .map(|k| format!("sin(x0 * {k}) * cos(x1 - {k}) / {k}"))
        .collect::<Vec<_>>()
        .join(" + ");
    let f = [long.clone(), long, "x1 * u0".to_string()];
    let m = model(&f).expect("a valid field");
    assert!(Tape::new(&m.f).len().0 > 64);
    assert!(compare(&m.f, &mut rng, 1000, "the long tape") > 2900);
}

/// A sine and a cosine of one argument are one fused call in the compiled code: the same
/// values as the interpreter's two calls, at moderate and large arguments (where the
/// argument reduction takes its slow path), in the field and in the RK4 step.
#[test]
fn a_sine_and_cosine_of_one_argument_keep_their_values() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(37);
    let f = [
        "sin(x0 * u0) + cos(x0 * u0)".to_string(),
        "cos(1e6 * x1) * sin(1e6 * x1) - sin(x2)".to_string(),
        "sin(x2 + u1) / (2 + cos(x2 + u1))".to_string(),
    ];
    let m = model(&f).expect("a valid field");
    assert!(compare(&m.f, &mut rng, 20_000, "sine and cosine pairs") > 59_000);
    compare_steps(m, &mut rng, 5_000, "sine and cosine pairs");
}
