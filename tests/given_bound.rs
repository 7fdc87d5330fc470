//! A growth-bound matrix the file gives is checked against the derived bound and sampled
//! Jacobians: a matrix below a sampled Jacobian entry (the transposed pendulum bound) marks
//! its rows unsound, a sound one passes, one below the derived bound only is not proved;
//! and the report's comparison marks exactly the entries below the sampled Jacobian.

use std::path::Path;
use tempo::abstraction::BoundScope;
use tempo::output::given_bound::given_bound_section;
use tempo::plan::given_bound::Verdict;
use tempo::plan::{Experiment, Problem};

fn section(text: &str) -> String {
    let exp = Experiment::parse(Path::new("experiments/aircraft.toml"), text).unwrap();
    given_bound_section(&exp.config, &[]).expect("the file gives a matrix")
}

#[test]
fn an_entry_below_the_sampled_jacobian_is_marked_and_the_derived_bound_never_is() {
    let text = std::fs::read_to_string("experiments/aircraft.toml").unwrap();
    let as_written = section(&text);
    assert!(
        as_written.contains("Entries below the sampled Jacobian: 0 of tempo's"),
        "{as_written}"
    );
    // SCOTS's dh/dgamma bound (83.22, about the largest v) divided by ten.
    let low = section(&text.replace("\"83.22\"", "\"8.322\""));
    assert!(low.contains("8.322000e0 **!**"), "{low}");
    let marked = |s: &str| s.matches("**!**").count();
    assert!(
        marked(&low) >= marked(&as_written) + 4,
        "one mark per input"
    );
    // A malformed entry is refused when the file is read, naming the key.
    let bad = Experiment::parse(
        Path::new("experiments/aircraft.toml"),
        &text.replace("\"9.81\"", "\"9.81 +\""),
    )
    .unwrap_err()
    .to_string();
    assert!(bad.contains("system.growth_bound.matrix[0][1]"), "{bad}");
}

/// The aircraft only compares SCOTS's matrix: its rows keep the derived bound.
#[test]
fn a_matrix_with_a_derived_scope_is_only_compared() {
    let text = std::fs::read_to_string("experiments/aircraft.toml").unwrap();
    let exp = Experiment::parse(Path::new("experiments/aircraft.toml"), &text).unwrap();
    let problem = Problem::<3, 2>::new(&exp, true).unwrap();
    assert!(
        problem
            .rows
            .iter()
            .all(|r| r.growth_bound == BoundScope::Global)
    );
    assert!(problem.rows.iter().all(|r| r.given_check.is_none()));
}

fn published(matrix: &str) -> Result<Experiment, String> {
    let text = std::fs::read_to_string("experiments/pendulum_published.toml").unwrap();
    let written = "matrix = [[\"0\", \"g / l\"], [\"1\", \"0\"]]";
    assert!(
        text.contains(written),
        "the file states the transposed bound"
    );
    Experiment::parse(
        Path::new("experiments/pendulum_published.toml"),
        &text.replace(written, &format!("matrix = {matrix}")),
    )
    .map_err(|e| e.to_string())
}

fn verdicts(exp: &Experiment) -> Vec<Verdict> {
    let problem = Problem::<2, 1>::new(exp, true).unwrap();
    problem
        .rows
        .iter()
        .map(|r| {
            assert_eq!(r.growth_bound, BoundScope::Given, "{}", r.label);
            r.given_check.as_ref().expect("checked").verdict()
        })
        .collect()
}

#[test]
fn the_transposed_pendulum_bound_is_unsound_and_a_true_one_passes() {
    let transposed = published(r#"[["0", "g / l"], ["1", "0"]]"#).unwrap();
    let v = verdicts(&transposed);
    assert!(
        !v.is_empty() && v.iter().all(|&v| v == Verdict::Unsound),
        "{v:?}"
    );
    let problem = Problem::<2, 1>::new(&transposed, true).unwrap();
    let (u, entry) = problem.rows[0]
        .given_check
        .as_ref()
        .unwrap()
        .first_below_sampled()
        .expect("an entry below the sampled Jacobian");
    // d(omega')/d(theta) = -(g/l) cos(theta) reaches 9.81 in size; the transpose allows 1.
    assert_eq!(
        (entry.row, entry.column, entry.given),
        (1, 0, 1.0),
        "at {u:?}"
    );
    assert!(entry.sampled > 9.8, "{entry:?}");
    assert_eq!(Verdict::Unsound.row_label(), "given (unsound)");

    let above = published(r#"[["0", "1"], ["g / l * 1.000001", "0"]]"#).unwrap();
    assert!(verdicts(&above).iter().all(|&v| v == Verdict::Proved));
    // The supremum itself: the derived enclosure, rounded outward, lies one ulp above it,
    // so the proof by the derived bound falls short; no sampled value is above it.
    let exact = published(r#"[["0", "1"], ["g / l", "0"]]"#).unwrap();
    assert!(verdicts(&exact).iter().all(|&v| v == Verdict::NotProved));
    // A millionth below the supremum: 20,000 samples per input come closer to it.
    let close = published(r#"[["0", "1"], ["g / l * 0.999999", "0"]]"#).unwrap();
    assert!(verdicts(&close).iter().all(|&v| v == Verdict::Unsound));
}

#[test]
fn a_given_matrix_that_cannot_be_used_is_refused_with_its_key() {
    let wrong_shape = published(r#"[["0", "1"]]"#).unwrap_err();
    assert!(
        wrong_shape.contains("system.growth_bound.matrix"),
        "{wrong_shape}"
    );
    assert!(wrong_shape.contains("2 rows of 2 entries"), "{wrong_shape}");
    // 1 / u is infinite at the input u = 0 of every row.
    let infinite = published(r#"[["0", "1"], ["1 / u", "0"]]"#).unwrap();
    let e = Problem::<2, 1>::new(&infinite, true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("system.growth_bound.matrix[1][0]"), "{e}");
    assert!(e.contains("finite"), "{e}");
    // "given" without a matrix, at the system and at a row.
    let pendulum = std::fs::read_to_string("experiments/pendulum.toml").unwrap();
    let with = |extra: &str, row: &str| {
        let t = pendulum.replacen("kind = \"ode\"\n", &format!("kind = \"ode\"\n{extra}"), 1);
        let t = t.replacen("[[rows]]\n", &format!("[[rows]]\n{row}"), 1);
        Experiment::parse(Path::new("experiments/pendulum.toml"), &t)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let system = with("growth_bound = \"given\"\n", "");
    assert!(system.contains("system.growth_bound"), "{system}");
    assert!(system.contains("needs the matrix"), "{system}");
    let row = with("", "growth_bound = \"given\"\n");
    assert!(row.contains("rows[0].growth_bound"), "{row}");
    assert!(row.contains("needs a matrix"), "{row}");
}
