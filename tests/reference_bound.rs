//! The report's comparison of the derived growth bound with SCOTS's hand-written one marks
//! exactly the entries below the sampled Jacobian.

use std::path::Path;
use tempo::output::reference_bound::reference_bound_section;
use tempo::plan::Experiment;

fn section(text: &str) -> String {
    let exp = Experiment::parse(Path::new("experiments/aircraft.toml"), text).unwrap();
    reference_bound_section(&exp.config).expect("the file has a [reference_bound]")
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
    assert!(bad.contains("reference_bound.matrix[0][1]"), "{bad}");
}
