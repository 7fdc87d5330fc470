//! A closed-form flow given with the equations is checked before any work: a wrong one (a
//! sign flipped, a wrong start) is refused with the key and a point that refutes it; a right
//! one is accepted, symbolically where the identities fold and else at sample points. The
//! vehicle's flow is the textbook closed form of its motion, to rounding, and sampled builds
//! integrate with it.

mod common;
use std::path::Path;
use tempo::abstraction::{AbstractionBuilder, OutOfDomain, Sampled};
use tempo::integrate::rk4_step;
use tempo::plan::{Experiment, Problem};
use tempo::system::{ControlSystem, State, Uncertainty};

const FILE: &str = "experiments/path_planning.toml";

fn text() -> String {
    std::fs::read_to_string(FILE).unwrap()
}

/// The file with `from` replaced by `to` (which must occur), checked as a run would.
fn problem(from: &str, to: &str) -> Result<Problem<3, 2>, String> {
    let original = text();
    assert!(original.contains(from), "{from}");
    let exp = Experiment::parse(Path::new(FILE), &original.replace(from, to))
        .map_err(|e| e.to_string())?;
    Problem::<3, 2>::new(&exp, true).map_err(|e| e.to_string())
}

/// The vehicle's motion under a held input, written the textbook way: a circular arc of
/// turn rate `w = speed tan(steer)` of the reference point (speed `speed / cos(alpha)`,
/// heading `alpha + theta`), a straight line where `w = 0`.
fn circular_arc(x0: &State<3>, u: &[f64; 2], t: f64) -> State<3> {
    let alpha = (u[1].tan() / 2.0).atan();
    let (v, w, phi) = (u[0] / alpha.cos(), u[0] * u[1].tan(), alpha + x0[2]);
    if w == 0.0 {
        return [x0[0] + v * t * phi.cos(), x0[1] + v * t * phi.sin(), x0[2]];
    }
    [
        x0[0] + v / w * ((phi + w * t).sin() - phi.sin()),
        x0[1] - v / w * ((phi + w * t).cos() - phi.cos()),
        x0[2] + w * t,
    ]
}

const THETA: &str = "\"theta + turn * t\"";

#[test]
fn the_files_flow_is_accepted_and_says_how_it_was_checked() {
    let p = problem(THETA, THETA).unwrap();
    let check = p.flow_check.expect("the file gives a flow");
    // The heading's identities fold; the position's need the sample.
    assert_eq!(check.solves_at[2], None);
    assert_eq!(check.solves_at[0], Some(check.points));
    assert_eq!(check.starts_symbolically, vec![true, true, true]);
    let names = ["x", "y", "theta"].map(String::from);
    let line = check.summary(&names);
    assert!(line.contains("theta: symbolic"), "{line}");
}

#[test]
fn a_flipped_sign_is_refused_before_any_work() {
    let heading = problem(THETA, "\"theta - turn * t\"").unwrap_err();
    assert!(
        heading.contains("system.flow[2] `theta - turn * t`"),
        "{heading}"
    );
    assert!(heading.contains("excludes 0"), "{heading}");
    let half_turn = problem(
        "cos(alpha + theta) * cos(turn * t / 2) - sin",
        "cos(alpha + theta) * cos(turn * t / 2) + sin",
    )
    .unwrap_err();
    assert!(half_turn.contains("key `system.flow[0]`"), "{half_turn}");
    // Only the position's x is wrong: the others are not blamed.
    assert!(!half_turn.contains("system.flow[2]"), "{half_turn}");
}

#[test]
fn a_flow_that_does_not_start_at_the_state_is_refused() {
    let e = problem(THETA, "\"theta + turn * t + 0.001\"").unwrap_err();
    assert!(e.contains("at t = 0 is not the start"), "{e}");
}

#[test]
fn an_undefined_flow_a_name_t_and_a_wrong_count_are_refused() {
    // What folding drops (`log(theta)` of `0 * log(theta)`) must be defined all the same,
    // and it is not where the heading is negative.
    let e = problem(THETA, "\"theta + turn * t + 0 * log(theta)\"").unwrap_err();
    assert!(
        e.contains("key `system.flow[2]`") && e.contains("undefined") && e.contains("log"),
        "{e}"
    );
    let e = problem("turn = \"speed", "t = \"speed").unwrap_err();
    assert!(e.contains("`t` is the time of `system.flow`"), "{e}");
    let e = problem(&format!(",\n  {THETA},"), ",").unwrap_err();
    assert!(
        e.contains("system.flow") && e.contains("2 expressions for 3 states"),
        "{e}"
    );
}

#[test]
fn a_linear_flow_is_decided_symbolically() {
    let exp = Experiment::parse(
        Path::new("linear.toml"),
        &text()
            .replace(
                "f = [\n  \"speed / cos(alpha) * cos(alpha + theta)\",\n  \
                 \"speed / cos(alpha) * sin(alpha + theta)\",",
                "f = [\n  \"speed\",\n  \"steer - 0.5 * y\",",
            )
            .replace(
                "flow = [\n  \"x + speed / cos(alpha) * t * sinc(turn * t / 2) * (cos(alpha + \
                 theta) * cos(turn * t / 2) - sin(alpha + theta) * sin(turn * t / 2))\",\n  \
                 \"y + speed / cos(alpha) * t * sinc(turn * t / 2) * (sin(alpha + theta) * \
                 cos(turn * t / 2) + cos(alpha + theta) * sin(turn * t / 2))\",",
                "flow = [\n  \"x + speed * t\",\n  \"2 * steer + (y - 2 * steer) * exp(-0.5 * \
                 t)\",",
            ),
    )
    .unwrap();
    let check = Problem::<3, 2>::new(&exp, true)
        .unwrap()
        .flow_check
        .unwrap();
    assert_eq!(check.solves_at[0], None, "x + speed t folds");
    assert_eq!(check.solves_at[2], None);
    // The exponential's derivative does not fold to the field: sampled.
    assert_eq!(check.solves_at[1], Some(check.points));
}

#[test]
fn the_vehicles_flow_is_the_closed_form_of_its_motion() {
    let ode = common::vehicle();
    let values: Vec<f64> = (-4..=4).map(|k| f64::from(k) * 0.25).collect();
    let mut worst: f64 = 0.0;
    for &u1 in &values {
        for &u2 in &values {
            let u = [u1, u2];
            for &tau in &[0.2, 0.5, 1.1, 1.9] {
                for x0 in [[0.4, 0.4, 0.0], [5.0, 3.0, -2.5], [9.0, 9.0, 3.0]] {
                    let ours = ode.exact_flow(&x0, &ode.input_terms(&u), tau).unwrap();
                    let theirs = circular_arc(&x0, &u, tau);
                    for i in 0..3 {
                        worst = worst.max((ours[i] - theirs[i]).abs());
                    }
                }
            }
        }
    }
    assert!(worst < 1e-13, "{worst}");
    // And RK4 at a fine step agrees with it (the flow is the system's).
    let terms = ode.input_terms(&[0.8, -0.6]);
    let steps = 20_000;
    let fine: State<3> = (0..steps).fold([1.0, 2.0, 0.3], |x, _| {
        rk4_step(&ode, &terms, &x, 1.9 / f64::from(steps))
    });
    let exact = ode.exact_flow(&[1.0, 2.0, 0.3], &terms, 1.9).unwrap();
    assert!(
        (0..3).all(|i| (fine[i] - exact[i]).abs() < 1e-10),
        "{fine:?} {exact:?}"
    );
}

/// The system evaluates what the flow computes of the start once per start, and the rest at
/// each time: the values are those of the whole flow's tape, bit for bit, at every time of
/// a pass.
#[test]
fn the_flow_split_at_its_start_terms_is_the_whole_flow_bit_for_bit() {
    use rand::{RngExt, SeedableRng};
    let ode = common::vehicle();
    let flow = ode.model().flow.as_ref().unwrap();
    let whole = tempo::equations::tape::Tape::new(&flow.exprs);
    let times = [0.0, 0.1, 0.3, 0.7, 1.1, 1.5, 1.9, 2.4];
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
    for _ in 0..300 {
        let u = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let terms = ode.input_terms(&u);
        let pass = ode.exact_pass(&terms, &times).unwrap();
        let x0: State<3> = [
            rng.random_range(-0.1..10.1),
            rng.random_range(-0.1..10.1),
            rng.random_range(-3.5..3.5),
        ];
        let mut out = [[0.0; 3]; 8];
        ode.exact_states(&pass, &x0, &mut out);
        for (k, &t) in times.iter().enumerate() {
            let ut = [u[0], u[1], t];
            let mut want = [0.0; 3];
            whole.eval(&x0, &ut, &whole.terms(&ut), &mut want);
            assert_eq!(
                out[k].map(f64::to_bits),
                want.map(f64::to_bits),
                "{x0:?} {u:?} t = {t}"
            );
        }
    }
}

/// The vehicle's flow is written the way the hand-written vehicle tempo had before every
/// plant became equations computed it (the chord by the angle sum, its cosine and sine once
/// per start): its values are those of that code, bit for bit.
#[test]
fn the_vehicles_flow_is_the_former_hand_written_flow_bit_for_bit() {
    use rand::{RngExt, SeedableRng};
    let ode = common::vehicle();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(12);
    for _ in 0..2_000 {
        let u: [f64; 2] = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let x0: State<3> = [
            rng.random_range(-0.1..10.1),
            rng.random_range(-0.1..10.1),
            rng.random_range(-3.5..3.5),
        ];
        let t: f64 = rng.random_range(0.0..2.0);
        // What src/system/vehicle.rs computed, operation for operation.
        let alpha = (u[1].tan() / 2.0).atan();
        let (speed, turn_rate) = (u[0] / alpha.cos(), u[0] * u[1].tan());
        let half_turn = 0.5 * turn_rate * t;
        let (sin, cos) = half_turn.sin_cos();
        let length = speed * t * tempo::system::sinc(half_turn);
        let (s0, c0) = (alpha + x0[2]).sin_cos();
        let by_hand = [
            x0[0] + length * (c0 * cos - s0 * sin),
            x0[1] + length * (s0 * cos + c0 * sin),
            x0[2] + turn_rate * t,
        ];
        let ours = ode.exact_flow(&x0, &ode.input_terms(&u), t).unwrap();
        assert_eq!(
            ours.map(f64::to_bits),
            by_hand.map(f64::to_bits),
            "{x0:?} {u:?} t = {t}"
        );
    }
}

#[test]
fn sampled_builds_integrate_with_the_flow_and_not_with_the_thread_count() {
    let ode = common::vehicle();
    let (grid, actions, _) = common::small_vehicle_maze();
    let builder = Sampled {
        samples: 5,
        seed: 3,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    };
    let build = |threads: usize| {
        common::with_threads(threads, || {
            builder.build(&ode, &grid, &actions, &|_| {}).unwrap()
        })
    };
    let one = build(1);
    assert_eq!(one, build(2));
    assert!(one.num_transitions() > 0);
    // A sample's successor is the cell of the flow's end state, not of an RK4 step.
    let cell = grid.cell_of(&[5.0, 5.0, 0.1]).unwrap();
    let action = actions.action(4, 1);
    let tau = actions.timesteps()[1];
    let terms = ode.input_terms(&actions.inputs()[4]);
    for x0 in builder.start_points(&grid, &Uncertainty::none(), cell, 4) {
        let end = ode.exact_flow(&x0, &terms, tau).unwrap();
        if let Some(c) = grid.cell_of(&end) {
            assert!(one.successors(cell, action).contains(c));
        }
    }
}

#[test]
fn tempo_system_prints_the_flow_with_its_time() {
    let (ok, out, err) = common::tempo(&["system", FILE]);
    assert!(ok, "{err}");
    assert!(out.contains("Closed-form flow"), "{out}");
    assert!(
        out.contains("theta(t) = theta + speed * tan(steer) * t"),
        "{out}"
    );
}

#[test]
fn a_flow_wrong_only_beyond_the_rows_timesteps_is_refused_where_a_search_would_hold_it() {
    // Right up to t = 2 (the longest row holds 1.9 s), wrong after.
    let p = problem(THETA, "\"theta + turn * t + max(0, t - 2)\"").unwrap();
    let check = p.flow_check.unwrap();
    assert_eq!(check.checked_to, 1.9);
    let exp = Experiment::parse(
        Path::new(FILE),
        &text().replace(THETA, "\"theta + turn * t + max(0, t - 2)\""),
    )
    .unwrap();
    let far = tempo::plan::check_flow_to(&exp, &p.domain, &p.input_box, 2.5).unwrap_err();
    assert!(far.to_string().contains("system.flow[2]"), "{far}");
    assert!(tempo::plan::check_flow_to(&exp, &p.domain, &p.input_box, 1.95).is_ok());
}
