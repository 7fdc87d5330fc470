//! Systems written as equations: the errors of a malformed system name the file, the key,
//! the expression and the column; the derived bounds are checked like the hand-written
//! ones (sampled Jacobians over random boxes, sampled vector fields), and a deliberately
//! wrong derivation is caught by the same checks.

mod common;

use std::path::Path;
use tempo::audit::jacobian_violation;
use tempo::equations::Model;
use tempo::equations::expr::Expr;
use tempo::geometry::Hyperbox;
use tempo::interval::Interval;
use tempo::plan::{Experiment, experiment_files, validate};
use tempo::system::{ControlSystem, GrowthMatrix, Input, Ode, State};

const PENDULUM: &str = concat!(
    r#"
title = "test"
[system]
kind = "ode"
states = ["theta", "omega"]
inputs = ["u"]
parameters = { g = 9.81, l = 1.0 }
f = ["omega", "-(g / l) * sin(theta) + u"]
"#,
    crate::pendulum_problem!()
);

/// The message for `PENDULUM` with `from` replaced by `to`, from the library and from
/// `tempo run` and `tempo check`.
fn error_for(from: &str, to: &str) -> String {
    common::edited_refusal(PENDULUM, "broken_ode.toml", from, to)
}

fn assert_names(message: &str, words: &[&str]) {
    common::assert_names(message, "broken_ode.toml", words)
}

#[test]
fn the_pendulum_as_equations_is_accepted() {
    let exp = Experiment::parse(Path::new("ode.toml"), PENDULUM).unwrap();
    validate(&exp, false, false).unwrap();
    assert_eq!(exp.dimensions(), (2, 1));
}

#[test]
fn malformed_equations_are_refused_with_file_key_expression_and_column() {
    let m = error_for("sin(theta) + u", "sin(thetta) + u");
    assert_names(
        &m,
        &[
            "system.f[1]",
            "-(g / l) * sin(thetta) + u",
            "column 16",
            "unknown name `thetta`",
            "states theta, omega",
        ],
    );
    let m = error_for(
        r#"f = ["omega", "-(g / l) * sin(theta) + u"]"#,
        r#"f = ["omega"]"#,
    );
    assert_names(&m, &["system.f", "1 expressions for 2 states"]);
    let m = error_for("sin(theta) + u", "sin(theta) + * u");
    assert_names(&m, &["system.f[1]", "column 25", "expected a number"]);
    let m = error_for("sin(theta) + u", "sin(theta, omega) + u");
    assert_names(&m, &["system.f[1]", "`sin` takes 1 argument, found 2"]);
    let m = error_for("sin(theta) + u", "sine(theta) + u");
    assert_names(&m, &["system.f[1]", "unknown function `sine`"]);
    let m = error_for("sin(theta) + u", "sin(theta) + u^omega");
    assert_names(&m, &["system.f[1]", "exponent of `^` must be a number"]);
    let m = error_for(r#"inputs = ["u"]"#, r#"inputs = ["u", "theta"]"#);
    assert_names(
        &m,
        &["system.inputs", "`theta` is also named in system.states"],
    );
    let m = error_for(
        r#"inputs = ["u"]"#,
        r#"inputs = ["u"]
definitions = { a = "b + 1", b = "a * 2" }"#,
    );
    assert_names(
        &m,
        &["system.definitions", "refer to each other in a circle"],
    );
}

#[test]
fn an_enclosure_over_x_that_is_undefined_or_unbounded_is_refused_before_any_work() {
    // omega spans [-10, 10]: 1 / omega divides by an interval containing 0.
    let m = error_for("sin(theta) + u", "sin(theta) + u / omega");
    assert_names(&m, &["system.f[1]", "division by", "contains 0"]);
    let m = error_for("sin(theta) + u", "sin(theta) + log(omega)");
    assert_names(&m, &["system.f[1]", "log", "(0, inf)"]);
    let m = error_for("sin(theta) + u", "sin(theta) + sqrt(theta)");
    assert_names(&m, &["system.f[1]", "sqrt"]);
    // Defined itself, but its derivative is not: sqrt(omega^2) = |omega| has
    // omega / sqrt(omega^2), a division by an interval containing 0.
    let m = error_for("sin(theta) + u", "sin(theta) + sqrt(omega^2)");
    assert_names(&m, &["system.f[1]", "derivative in omega"]);
    let m = error_for("sin(theta) + u", "sin(theta) + exp(omega * 100)");
    assert_names(&m, &["system.f[1]", "unbounded"]);
}

/// A model from equations given inline.
fn model(states: &[&str], inputs: &[&str], definitions: &[(&str, &str)], f: &[&str]) -> Model {
    let s: Vec<String> = states.iter().map(|x| x.to_string()).collect();
    let i: Vec<String> = inputs.iter().map(|x| x.to_string()).collect();
    let d = definitions
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let f: Vec<String> = f.iter().map(|x| x.to_string()).collect();
    Model::new(&tempo::equations::Equations {
        states: &s,
        inputs: &i,
        parameters: &Default::default(),
        definitions: &d,
        f: &f,
    })
    .unwrap()
}

fn vehicle_model() -> Model {
    model(
        &["x", "y", "theta"],
        &["speed", "steer"],
        &[("alpha", "atan(tan(steer) / 2)")],
        &[
            "speed / cos(alpha) * cos(alpha + theta)",
            "speed / cos(alpha) * sin(alpha + theta)",
            "speed * tan(steer)",
        ],
    )
}

/// Random sub-boxes of `states`, from tiny to the whole box.
fn random_boxes<const N: usize>(states: &Hyperbox<N>, count: usize, seed: u64) -> Vec<Hyperbox<N>> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..count)
        .map(|k| {
            let share = if k == 0 {
                1.0
            } else {
                rng.random::<f64>().powi(2)
            };
            let mut b = *states;
            for d in 0..N {
                let w = share * states.width(d);
                let lo = states.lower[d] + (states.width(d) - w) * rng.random::<f64>();
                b.lower[d] = lo;
                b.upper[d] = lo + w;
            }
            b
        })
        .collect()
}

/// The first random box over which `system`'s bound fails a sampled Jacobian, if any.
fn first_violation<S: ControlSystem<N, M>, const N: usize, const M: usize>(
    system: &S,
    states: &Hyperbox<N>,
    inputs: &Hyperbox<M>,
) -> Option<String> {
    random_boxes(states, 60, 5)
        .iter()
        .enumerate()
        .find_map(|(k, b)| {
            jacobian_violation(system, b, inputs, 400, k as u64).map(|v| format!("over {b}: {v:?}"))
        })
}

#[test]
fn derived_bounds_dominate_sampled_jacobians_over_random_boxes_for_every_system_file() {
    let mut checked = 0;
    for file in experiment_files(Path::new("experiments")).unwrap() {
        let exp = Experiment::load(&file).unwrap();
        let model = exp.config.system.equations().unwrap();
        let c = &exp.config;
        macro_rules! check {
            ($n:literal, $m:literal) => {{
                let states = Hyperbox::<$n>::new(
                    c.state.lower[..].try_into().unwrap(),
                    c.state.upper[..].try_into().unwrap(),
                )
                .unwrap();
                let inputs = Hyperbox::<$m>::new(
                    c.input.lower[..].try_into().unwrap(),
                    c.input.upper[..].try_into().unwrap(),
                )
                .unwrap();
                let system = Ode::<$n, $m>::new(model);
                assert_eq!(
                    first_violation(&system, &states, &inputs),
                    None,
                    "{}",
                    file.display()
                );
                assert_eq!(
                    field_violation(&system, &states, &inputs),
                    None,
                    "{}",
                    file.display()
                );
            }};
        }
        match exp.dimensions() {
            (2, 1) => check!(2, 1),
            (2, 2) => check!(2, 2),
            (3, 2) => check!(3, 2),
            (4, 2) => check!(4, 2),
            other => panic!("{}: add {other:?} to this test", file.display()),
        }
        checked += 1;
    }
    assert!(checked >= 2, "{checked} system files of equations");
}

/// The first (box, input, state) whose vector field leaves the derived enclosure.
fn field_violation<S: ControlSystem<N, M>, const N: usize, const M: usize>(
    system: &S,
    states: &Hyperbox<N>,
    inputs: &Hyperbox<M>,
) -> Option<String> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
    for b in random_boxes(states, 60, 6) {
        for _ in 0..200 {
            let u: Input<M> =
                std::array::from_fn(|d| inputs.lower[d] + inputs.width(d) * rng.random::<f64>());
            let x: State<N> =
                std::array::from_fn(|d| b.lower[d] + b.width(d) * rng.random::<f64>());
            let e = system.field_enclosure(&u, &b);
            let f = system.vector_field(&x, &u);
            if !e.contains_point(&f) {
                return Some(format!("f({x:?}, {u:?}) = {f:?} outside {e} over {b}"));
            }
        }
    }
    None
}

/// A system whose growth bound is some other derivation's: the check must catch it.
struct WrongBound<S> {
    inner: S,
    bound: fn(&S, &Input<2>, &Hyperbox<3>) -> GrowthMatrix<3>,
}

impl<S: ControlSystem<3, 2>> ControlSystem<3, 2> for WrongBound<S> {
    type InputTerms = S::InputTerms;
    type ExactPass = ();
    fn name(&self) -> &'static str {
        "a wrong derivation"
    }
    fn input_terms(&self, u: &Input<2>) -> S::InputTerms {
        self.inner.input_terms(u)
    }
    fn vector_field_with(&self, x: &State<3>, t: &S::InputTerms) -> State<3> {
        self.inner.vector_field_with(x, t)
    }
    fn growth_bound(&self, u: &Input<2>, states: &Hyperbox<3>) -> GrowthMatrix<3> {
        (self.bound)(&self.inner, u, states)
    }
    fn field_enclosure(&self, u: &Input<2>, region: &Hyperbox<3>) -> Hyperbox<3> {
        self.inner.field_enclosure(u, region)
    }
}

#[test]
fn a_wrong_derivation_is_caught_by_the_same_check() {
    let states = Hyperbox::new([-0.1, -0.1, -3.6], [10.1, 10.1, 3.6]).unwrap();
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    // The right one passes.
    assert_eq!(
        first_violation(&Ode::<3, 2>::new(vehicle_model()), &states, &inputs),
        None
    );
    // A dropped term: d(x')/d(theta) taken as 0.
    let dropped = vehicle_model().with_derivative(0, 2, Expr::Num(0.0));
    let v = first_violation(&Ode::<3, 2>::new(dropped), &states, &inputs).expect("caught");
    assert!(v.contains("row: 0, col: 2"), "{v}");
    // The bound taken at the box's centre instead of over the box.
    let at_centre = WrongBound {
        inner: Ode::<3, 2>::new(vehicle_model()),
        bound: |s, u, b| {
            let c = b.centre();
            let point = Hyperbox { lower: c, upper: c };
            s.growth_bound(u, &point)
        },
    };
    assert!(
        first_violation(&at_centre, &states, &inputs).is_some(),
        "a centre bound is caught"
    );
}

#[test]
fn the_derived_vehicle_has_the_invariant_dimensions_and_jacobian_derived_by_hand() {
    let m = vehicle_model();
    assert_eq!(m.invariant_dims(), vec![true, true, false]);
    let show = |i: usize, j: usize| m.show(&m.jacobian[i][j]).to_string();
    // Only theta is read: d/dx and d/dy vanish, d(theta')/d(anything) too.
    for i in 0..3 {
        assert_eq!(show(i, 0), "0");
        assert_eq!(show(i, 1), "0");
    }
    assert_eq!(show(2, 2), "0");
    assert_eq!(
        show(0, 2),
        "speed / cos(atan(tan(steer) / 2)) * -sin(atan(tan(steer) / 2) + theta)"
    );
    // The Metzler bound over X at a corner input is the one derived by hand, to rounding:
    // theta spans more than a period, so |d(x')/d(theta)| and |d(y')/d(theta)| reach the
    // reference point's speed 1 / cos(alpha); every other entry is 0.
    let x = [
        Interval::new(-0.1, 10.1),
        Interval::new(-0.1, 10.1),
        Interval::new(-3.6, 3.6),
    ];
    let u = [Interval::point(1.0), Interval::point(1.0)];
    let l = m.growth_bound(&x, &u).unwrap();
    let speed = 1.0 / (1f64.tan() / 2.0).atan().cos();
    let by_hand = |i: usize, j: usize| if j == 2 && i < 2 { speed } else { 0.0 };
    for (i, row) in l.iter().enumerate() {
        for (j, &a) in row.iter().enumerate() {
            let b = by_hand(i, j);
            assert!(
                a >= b && a <= b + 1e-12 * (1.0 + b.abs()),
                "L[{i}][{j}]: {a} against {b}"
            );
        }
    }
}

#[test]
fn trajectories_of_a_system_of_equations_stay_in_their_successors_and_tube() {
    // Table I as equations at its quick settings: the soundness check (sampled trajectories
    // integrated 10x finer, inside the successors; under `avoid` inside the safe set at every
    // fine step) and the closed loop from I and over the domain, on every row.
    let exp = Experiment::load(Path::new("experiments/pendulum.toml")).unwrap();
    let options = tempo::run::RunOptions {
        quick: true,
        out_dir: common::scratch("ode-soundness"),
        show_progress: false,
        rows: None,
        resume: false,
        shard: None,
        share_builds: true,
        controller_format: Default::default(),
    };
    let output = tempo::run::run_experiment(&exp, &options).unwrap();
    let mut avoid = 0;
    for r in &output.rows {
        let escapes = r.escapes.as_ref().expect("growth-bound rows are checked");
        assert!(escapes.pairs_checked > 0, "{}: no pair checked", r.row);
        assert_eq!(escapes.escaping_pairs, 0, "{}: {escapes:?}", r.row);
        assert_eq!(escapes.unsafe_samples.unwrap_or(0), 0, "{}", r.row);
        for m in r.mc.iter().chain(r.stress.iter()) {
            assert_eq!(m.failures(), 0, "{}: {m:?}", r.row);
        }
        avoid += usize::from(r.between_samples == "avoid");
    }
    assert_eq!(avoid, 1, "the file's avoid row");
}
