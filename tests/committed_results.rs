//! Checks on the committed results (`results/*/rows.csv`), not on a fresh run: what the
//! report states must hold in the files it is generated from.

use std::collections::HashMap;
use std::path::Path;

/// One CSV line split into fields (double-quoted fields may hold commas and `""`).
fn split(line: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// Every row of every committed `rows.csv`, as column -> value.
fn committed_rows() -> Vec<HashMap<String, String>> {
    let mut rows = Vec::new();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    for entry in std::fs::read_dir(&dir).expect("results/ is committed") {
        let csv = entry.unwrap().path().join("rows.csv");
        let Ok(text) = std::fs::read_to_string(&csv) else {
            continue;
        };
        let mut lines = text.lines();
        let header = split(lines.next().expect("a header"));
        for line in lines {
            let fields = split(line);
            assert_eq!(
                fields.len(),
                header.len(),
                "{}: ragged line {line}",
                csv.display()
            );
            rows.push(header.iter().cloned().zip(fields).collect());
        }
    }
    rows
}

fn count(row: &HashMap<String, String>, column: &str) -> u64 {
    row.get(column).filter(|v| !v.is_empty()).map_or(0, |v| {
        v.parse().unwrap_or_else(|_| panic!("{column} = {v}"))
    })
}

/// Whether a row is reach-avoid (results written before specification kinds all are): the
/// certificate follows values that fall to the target, so only those rows have one.
fn reaches(row: &HashMap<String, String>) -> bool {
    row.get("spec")
        .is_none_or(|k| k.is_empty() || k == "reach_avoid")
}

/// The Monte Carlo runs (from I, over the domain) an experiment file asks for.
fn configured_runs(experiment: &str) -> (u64, u64) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(format!("{experiment}.toml"));
    let exp = tempo::plan::Experiment::load(&file).unwrap();
    let sim = &exp.config.simulation;
    (sim.runs, sim.stress_runs)
}

/// Every feasible growth-bound row under `avoid`: all the runs its file asks for (at least
/// 10,000 from I and 10,000 stress runs in the Table II files; the sensitivity sweep runs
/// fewer per row, over 224 rows), none failing in any class, none crossing an obstacle
/// between samples.
#[test]
fn feasible_avoid_growth_bound_rows_never_fail_in_closed_loop() {
    let rows = committed_rows();
    let avoid: Vec<_> = rows
        .iter()
        .filter(|r| {
            r["method"] == "growth_bound"
                && r.get("between_samples").map(String::as_str) == Some("avoid")
                && !r["guarantee"].is_empty()
                && r["quick"] == "false"
        })
        .collect();
    assert!(
        !avoid.is_empty(),
        "the committed results have feasible avoid rows"
    );
    // Each experiment file read once (the sensitivity sweep has 224 rows).
    let mut configured: HashMap<String, (u64, u64)> = HashMap::new();
    for r in avoid {
        let label = format!("{} [{}]", r["experiment"], r["row"]);
        let (from_initial, stress) = *configured
            .entry(r["experiment"].clone())
            .or_insert_with(|| configured_runs(&r["experiment"]));
        if r["experiment"] != "path_planning_sensitivity" {
            assert!(
                from_initial >= 10_000 && stress >= 10_000,
                "{label}: few runs"
            );
        }
        for (batch, asked) in [("mc", from_initial), ("stress", stress)] {
            let runs = count(r, &format!("{batch}_runs"));
            assert_eq!(runs, asked, "{label}: {runs} {batch} runs of {asked}");
            let failures: u64 = [
                "obstacle",
                "left_domain",
                "undefined",
                "unpredicted",
                "over_bound",
                "step_limit",
                "between_samples",
                "intersample",
                "left_set",
            ]
            .iter()
            .map(|c| count(r, &format!("{batch}_{c}")))
            .sum();
            assert_eq!(failures, 0, "{label}: {failures} failed {batch} runs");
        }
        assert_eq!(count(r, "escaping_pairs"), 0, "{label}: escaping pairs");
        // The in-run check of the reach tube: sampled fine paths of available pairs.
        assert!(
            !r["escape_unsafe_samples"].is_empty(),
            "{label}: the fine paths were not checked"
        );
        assert_eq!(
            count(r, "escape_unsafe_samples"),
            0,
            "{label}: fine paths left the safe set"
        );
    }
}

#[test]
fn every_feasible_sampled_row_has_its_certificate_and_closed_loop_check() {
    let rows = committed_rows();
    let sampled: Vec<_> = rows
        .iter()
        .filter(|r| {
            r["method"] == "sampled"
                && r["quick"] == "false"
                && !r["guarantee"].is_empty()
                && reaches(r)
        })
        .collect();
    assert!(sampled.len() >= 10, "the sweep of N is committed");
    for r in sampled {
        let label = format!("{} [{}]", r["experiment"], r["row"]);
        let bound: f64 = r["pac_violation_upper"]
            .parse()
            .unwrap_or_else(|_| panic!("{label}"));
        assert!((0.0..=1.0).contains(&bound), "{label}: bound {bound}");
        assert!(
            count(r, "pac_pairs") > 0 && count(r, "pac_steps") > 0,
            "{label}"
        );
        assert!(
            r["pac_check"].starts_with("holds") || r["pac_check"].starts_with("below failures"),
            "{label}: no closed-loop check"
        );
    }
}

/// What a sampled row reports of the runs from I never lies below what those runs did: an
/// exact outcome (a one-point I) says "stays" only where no run from the point fails, and a
/// bound is at least the observed failure share of the runs from I.
#[test]
fn no_outcome_or_bound_from_i_lies_below_the_failures_of_its_runs() {
    let rows = committed_rows();
    let (mut exact, mut bounds) = (0, 0);
    for r in rows
        .iter()
        .filter(|r| r["method"] == "sampled" && count(r, "mc_runs") > 0 && reaches(r))
    {
        let label = format!("{} [{}]", r["experiment"], r["row"]);
        let failures = 1.0 - r["mc_success"].parse::<f64>().unwrap();
        match r["pac_from_initial"].as_str() {
            "exact" => {
                let outcome = &r["pac_initial_outcome"];
                assert!(
                    outcome.starts_with("leaves at step") || failures == 0.0,
                    "{label}: `{outcome}` with {failures} of the runs failing"
                );
                exact += 1;
            }
            "" => panic!("{label}: runs from I but nothing reported from I"),
            _ => {
                let bound: f64 = r["pac_violation_upper"].parse().unwrap();
                assert!(bound >= failures, "{label}: bound {bound} below {failures}");
                bounds += 1;
            }
        }
    }
    assert!(
        exact > 0 && bounds > 0,
        "{exact} exact outcomes, {bounds} bounds"
    );
}

/// `results/bench.json` and `results/bench.md` come from the same `tempo bench` run: the
/// JSON's start time and commit are the ones bench.md names, and every measurement of the
/// JSON is a row of bench.md with the same value (as the table rounds it),
/// limit and verdict.
#[test]
fn bench_json_and_bench_md_are_one_run() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let md = std::fs::read_to_string(dir.join("bench.md")).expect("bench.md is committed");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("bench.json")).expect("bench.json is committed"),
    )
    .expect("bench.json parses");
    for key in ["generated", "commit"] {
        let value = json[key]
            .as_str()
            .unwrap_or_else(|| panic!("bench.json: no {key}"));
        assert!(
            md.contains(value),
            "bench.md does not name the {key} {value}"
        );
    }
    let measurements = json["measurements"].as_array().expect("measurements");
    assert!(!measurements.is_empty());
    // The value as the table rounds it: within half a unit of its last digit shown.
    let close = |table: &str, value: f64| {
        let shown: f64 = table.parse().unwrap_or_else(|_| panic!("{table}"));
        let (mantissa, exponent) = table.split_once('e').unwrap_or((table, "0"));
        let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
        let exponent: i32 = exponent.parse().unwrap_or_else(|_| panic!("{table}"));
        (shown - value).abs() <= 0.5 * 10f64.powi(exponent - decimals) * (1.0 + 1e-9)
    };
    for m in measurements {
        let target = m["target"].as_str().expect("a target");
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {target} |")))
            .unwrap_or_else(|| panic!("bench.md has no row for {target}"));
        let cells: Vec<&str> = row.split(" | ").collect();
        let (measured, limit) = (
            m["measured"].as_f64().unwrap(),
            m["limit"].as_f64().unwrap(),
        );
        assert!(
            close(cells[1], measured),
            "{target}: {} vs {measured}",
            cells[1]
        );
        assert!(
            close(cells[2], limit),
            "{target}: limit {} vs {limit}",
            cells[2]
        );
        let met = if m["met"].as_bool().unwrap() {
            "yes"
        } else {
            "**no**"
        };
        assert_eq!(cells[4], met, "{target}");
    }
}
