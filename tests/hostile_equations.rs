//! Equations a hostile or careless file can give: nesting without end, expressions whose
//! tree is far larger than their text, constants that are not numbers, boxes where a
//! difference step is wider than the box. Each is refused with a message that names what
//! is wrong, or handled in time linear in the text, never a crash.

mod common;

use std::collections::BTreeMap;
use tempo::audit::jacobian_violation;
use tempo::equations::{Equations, Model, ModelError};
use tempo::geometry::Hyperbox;
use tempo::interval::Interval;
use tempo::system::Ode;

fn model_with(f: &str, definitions: &[(&str, String)]) -> Result<Model, ModelError> {
    let states = vec!["x".to_string()];
    let inputs = vec!["u".to_string()];
    let parameters = BTreeMap::new();
    let definitions: BTreeMap<String, String> = definitions
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    Model::new(&Equations {
        states: &states,
        inputs: &inputs,
        parameters: &parameters,
        definitions: &definitions,
        f: &[f.to_string()],
    })
}

fn model(f: &str) -> Result<Model, ModelError> {
    model_with(f, &[])
}

/// Over x in [lo, hi], u in [-1, 1].
fn check_over(m: &Model, lo: f64, hi: f64) -> Result<(), ModelError> {
    m.check_over(&[Interval::new(lo, hi)], &[Interval::new(-1.0, 1.0)])
}

#[test]
fn nesting_beyond_the_limit_is_refused_by_name_not_by_a_stack_overflow() {
    let n = 10_000;
    let cases = [
        format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "sin(".repeat(n), ")".repeat(n)),
        format!("{}x", "-".repeat(n)),
        vec!["x"; n].join(" + "),
        vec!["(1 + 0.001*x)"; 3000].join(" * "),
        format!("x{}", "^1".repeat(n)),
    ];
    for text in &cases {
        let e = model(text).expect_err("refused");
        let message = e.to_string();
        assert!(
            message.contains("nests deeper than 300 levels"),
            "{message}"
        );
        assert_eq!(e.key, "system.f[0]");
        // The message quotes a piece of the expression, not all of it.
        assert!(message.len() < 400, "{} characters", message.len());
    }
    // Just inside the limit is accepted.
    let inside = format!("{}x{}", "sin(".repeat(250), ")".repeat(250));
    assert!(model(&inside).is_ok());
}

#[test]
fn definitions_nest_as_deep_as_they_are_where_they_are_used() {
    // Each definition nests 100 levels; the fourth, using the third, nests beyond 300.
    let deep = |inner: &str| format!("{}{inner}{}", "sin(".repeat(99), ")".repeat(99));
    let defs = [
        ("a", deep("x")),
        ("b", deep("a")),
        ("c", deep("b")),
        ("d", deep("c")),
    ];
    let e = model_with("d", &defs).expect_err("refused");
    assert_eq!(e.key, "system.definitions.d", "{e}");
    assert!(e.to_string().contains("nests deeper"), "{e}");
}

/// Work is counted in distinct operations, not seconds: the derivative of a product of n
/// factors, written out as a tree, has n^2 factors, and a chain of definitions that each
/// use the last one twice stands for a tree of 2^k nodes. Both must stay linear.
#[test]
fn long_products_and_shared_definitions_cost_operations_linear_in_the_text() {
    let product = |n: usize| model(&vec!["(1 + 0.001*x)"; n].join(" * ")).unwrap();
    let (small, large) = (product(100), product(200));
    let size = |m: &Model| m.f[0].node_count() + m.jacobian[0][0].node_count();
    assert!(
        size(&large) <= 2 * size(&small) + 16,
        "{} then {}",
        size(&small),
        size(&large)
    );
    assert!(size(&large) < 4000, "{}", size(&large));
    check_over(&large, -1.0, 1.0).unwrap();
    let b = large
        .growth_bound(&[Interval::new(-1.0, 1.0)], &[Interval::point(0.0)])
        .unwrap();
    // d/dx (1 + 0.001 x)^200 = 0.2 (1 + 0.001 x)^199 <= 0.2 * 1.001^199 = 0.244012...
    assert!(b[0][0] >= 0.244012 && b[0][0] < 0.3, "{b:?}");

    // d_k = (d_{k-1} + 0.01 x) (d_{k-1} - 0.01 x) / (2 + d_{k-1}^2): d_k's tree has more
    // than 2^k nodes.
    let chain = |k: usize| {
        let mut defs = vec![("d0".to_string(), "x".to_string())];
        for j in 1..k {
            let p = format!("d{}", j - 1);
            defs.push((
                format!("d{j}"),
                format!("({p} + 0.01 * x) * ({p} - 0.01 * x) / (2 + {p} * {p})"),
            ));
        }
        let d: Vec<(&str, String)> = defs.iter().map(|(a, b)| (a.as_str(), b.clone())).collect();
        model_with(&format!("d{} + u", k - 1), &d).unwrap()
    };
    let (half, m) = (chain(45), chain(90));
    assert!(
        10 * size(&m) <= 21 * size(&half),
        "{} then {}",
        size(&half),
        size(&m)
    );
    check_over(&m, -0.5, 0.5).unwrap();
    // Printing a graph of 2^89 tree nodes stops and says so.
    let shown = m.show(&m.jacobian[0][0]).to_string();
    assert!(
        shown.len() < 2300 && shown.contains("distinct operations"),
        "{shown}"
    );
}

#[test]
fn constants_that_are_not_numbers_are_refused_wherever_they_stand() {
    for (text, column) in [
        ("min(x, log(-1))", 8),
        ("x + max(0, sqrt(-1))", 12),
        ("x + 0/0", 6),
        ("x + 1/0", 6),
        ("x * exp(1000)", 5),
        ("x + (-8)^0.5", 9),
    ] {
        let e = model(text).expect_err(text);
        assert_eq!(e.column, Some(column), "{text}: {e}");
        assert!(e.to_string().contains("fold to"), "{e}");
    }
    let e = model("x + 1e999").expect_err("a literal beyond a float");
    assert!(e.to_string().contains("too large"), "{e}");
}

#[test]
fn what_folding_drops_must_still_be_defined_over_x() {
    // `0 * log(x)` folds to 0, but log(x) is undefined for x <= 0.
    for text in [
        "x + 0 * log(x)",
        "x + log(x) * 0",
        "x + 0 / x",
        "x + sqrt(x)^0",
    ] {
        let m = model(text).unwrap();
        assert!(
            check_over(&m, 0.5, 1.0).is_ok(),
            "{text} is defined on [0.5, 1]"
        );
        let e = check_over(&m, -1.0, 1.0).expect_err(text);
        assert!(e.to_string().contains("folding drops"), "{e}");
    }
}

/// `sin(x)` far from 0 on a box narrower than `1e-6 (1 + |x|)`: a difference step of that
/// size would leave the box and find a slope the bound need not cover.
#[test]
fn the_sampled_check_steps_inside_a_narrow_box_far_from_zero() {
    let m = model("sin(x) + u").unwrap();
    let ode = Ode::<1, 1>::new(m);
    let states = Hyperbox::new([1e8], [1e8 + 0.5]).unwrap();
    let inputs = Hyperbox::new([-1.0], [1.0]).unwrap();
    assert_eq!(jacobian_violation(&ode, &states, &inputs, 5000, 1), None);
    // It still catches a wrong bound there: the derivative, cos, is about -0.36 to 0.11
    // over this box, so a bound of -1 is wrong.
    let wrong =
        model("sin(x) + u")
            .unwrap()
            .with_derivative(0, 0, tempo::equations::expr::Expr::Num(-1.0));
    let v = jacobian_violation(&Ode::<1, 1>::new(wrong), &states, &inputs, 5000, 1);
    assert!(v.is_some());
}

fn one_state_file(f: &str, lower: &str, upper: &str, extra: &str) -> String {
    format!(
        r#"title = "one state"
[system]
kind = "ode"
states = ["x"]
inputs = ["u"]
f = [{f}]
{extra}
[state]
lower = [{lower}]
upper = [{upper}]
cell_size = [0.1]
[input]
lower = [-1.0]
upper = [1.0]
[integration]
max_substep = 0.02
[spec]
initial = {{ lower = [0.05], upper = [0.15] }}
targets = [{{ lower = [0.5], upper = [0.9], where = ["x >= 0.6"] }}]
[cost]
kind = "time"
[[rows]]
timesteps = [0.2]
input_step = [0.5]
"#
    )
}

fn tempo_system(name: &str, text: &str) -> (bool, String, String) {
    let dir = common::scratch(&format!("system-{name}"));
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    common::tempo(&["system", file.to_str().unwrap()])
}

#[test]
fn tempo_system_fails_where_check_refuses() {
    for (name, text) in [
        ("sqrt", one_state_file(r#""sqrt(x)""#, "-1.0", "1.0", "")),
        ("inverted", one_state_file(r#""x""#, "1.0", "-1.0", "")),
        ("nan", one_state_file(r#""x""#, "nan", "1.0", "")),
    ] {
        let (ok, _, stderr) = tempo_system(name, &text);
        assert!(!ok, "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        let (check_ok, _, check_err) = common::tempo(&[
            "check",
            common::scratch(&format!("system-{name}"))
                .join(format!("{name}.toml"))
                .to_str()
                .unwrap(),
        ]);
        assert!(!check_ok, "{check_err}");
    }
}

#[test]
fn tempo_system_prints_small_entries_with_their_digits_and_shows_the_sets() {
    let text = one_state_file(
        r#""6.713e-5 * x + 1.392822678599452e-7 * u""#,
        "0.0",
        "1.0",
        "disturbance = [0.01]\nmeasurement_error = [0.002]",
    );
    let (ok, stdout, stderr) = tempo_system("small", &text);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("1 state (x), 1 input (u)"), "{stdout}");
    assert!(stdout.contains("6.71300e-5"), "{stdout}");
    assert!(
        stdout.contains("x 0.01") && stdout.contains("x 0.002"),
        "{stdout}"
    );
    assert!(stdout.contains("where x >= 0.6"), "{stdout}");
}

#[test]
fn a_wrong_type_inside_system_names_its_key() {
    let base = one_state_file(r#""x""#, "-1.0", "1.0", "");
    let e = common::edited_refusal(&base, "f_text.toml", r#"f = ["x"]"#, r#"f = "x""#);
    assert!(e.contains("`system.f`"), "{e}");
    let e = common::edited_refusal(&base, "f_numbers.toml", r#"f = ["x"]"#, "f = [1, 2]");
    assert!(e.contains("`system.f[0]`"), "{e}");
    let e = common::edited_refusal(
        &base,
        "parameter.toml",
        r#"f = ["x"]"#,
        "f = [\"x\"]\nparameters = { a = \"1\" }",
    );
    assert!(e.contains("`system.parameters.a`"), "{e}");
}

/// Definitions are ordered by their dependencies in one pass: a chain of 2,000, each using
/// the next (so the file's first ready one is its last), is refused for its depth at once,
/// and 1,500 independent ones summed in chunks are accepted.
#[test]
fn long_lists_of_definitions_are_ordered_in_one_pass() {
    let mut chain: Vec<(String, String)> = (0..2000)
        .map(|k| (format!("c{k:04}"), format!("c{:04} + 0.001", k + 1)))
        .collect();
    chain.push(("c2000".into(), "x".into()));
    let defs: Vec<(&str, String)> = chain.iter().map(|(a, b)| (a.as_str(), b.clone())).collect();
    let e = model_with("c0000", &defs).expect_err("too deep");
    assert!(e.to_string().contains("nests deeper"), "{e}");

    let mut wide: Vec<(String, String)> = (0..1500)
        .map(|k| (format!("t{k:04}"), format!("0.0001 * sin(x + {k})")))
        .collect();
    wide.extend((0..150).map(|j| {
        let sum: Vec<String> = (0..10).map(|i| format!("t{:04}", 10 * j + i)).collect();
        (format!("s{j:03}"), sum.join(" + "))
    }));
    let f: Vec<String> = (0..150).map(|j| format!("s{j:03}")).collect();
    let defs: Vec<(&str, String)> = wide.iter().map(|(a, b)| (a.as_str(), b.clone())).collect();
    let m = model_with(&(f.join(" + ") + " + u"), &defs).unwrap();
    check_over(&m, -1.0, 1.0).unwrap();
}
