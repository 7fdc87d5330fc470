//! Runs of part of a file: `--rows` merges into the earlier results, `--resume` after it has
//! nothing left to do, and a signal leaves a run.json that says the run was stopped.

mod common;
use common::{scratch, tempo};
use std::path::Path;
use std::process::Command;

/// A small pendulum with three rows (the first infeasible from I), a second or so each.
const THREE_ROWS: &str = r#"
title = "three rows"
[system]
kind = "ode"
states = ["theta", "omega"]
inputs = ["u"]
parameters = { g = 9.81, l = 1.0 }
f = ["omega", "-(g / l) * sin(theta) + u"]
[state]
lower = [-3.141592653589793, -10.0]
upper = [6.283185307179586, 10.0]
cell_size = [0.2, 0.2]
[input]
lower = [-6.0]
upper = [6.0]
[integration]
max_substep = 0.02
[spec]
between_samples = "ignore"
initial = { lower = [-0.08726646259971647, -0.5], upper = [0.08726646259971647, 0.5] }
targets = [{ lower = [2.8361600344907854, -1.0], upper = [3.447025272688801, 1.0] }]
[cost]
kind = "effort"
epsilon = 1e-9
[simulation]
runs = 20
stress_runs = 20
[[rows]]
timesteps = [0.2]
input_step = [0.6]
[[rows]]
timesteps = [0.1, 0.2]
input_step = [1.5]
[[rows]]
timesteps = [0.1, 0.3]
input_step = [1.0]
"#;

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::to_string)
        .collect()
}

fn run(file: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let (ok, stdout, stderr) = tempo(&args);
    assert!(ok, "tempo {}: {stderr}", args.join(" "));
    stdout
}

fn controllers(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir.join("controllers"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn rows_merges_into_the_earlier_run_and_resume_then_runs_nothing() {
    let dir = scratch("rows-merge");
    let file = dir.join("three.toml");
    std::fs::write(&file, THREE_ROWS).unwrap();
    let out = dir.join("out");
    let results = out.join("three");
    run(&file, &out, &[]);
    let full = lines(&results.join("rows.jsonl"));
    assert_eq!(full.len(), 3);
    let files = controllers(&results);
    assert_eq!(
        files,
        [
            "row01.csv",
            "row01.json",
            "row02.csv",
            "row02.json",
            "row03.csv",
            "row03.json"
        ],
        "every row with a domain exports its controller, the infeasible one too"
    );

    run(&file, &out, &["--rows", "2"]);
    let merged = lines(&results.join("rows.jsonl"));
    assert_eq!(merged.len(), 3, "rows 1 and 3 stay");
    assert_eq!(
        merged[0], full[0],
        "row 1 is kept as it was, timings and all"
    );
    assert_eq!(merged[2], full[2], "row 3 is kept as it was");
    assert_eq!(controllers(&results), files, "their controller files stay");
    let csv = lines(&results.join("rows.csv"));
    assert_eq!(csv.len(), 4, "rows.csv has the three rows: {csv:?}");
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results.join("run.json")).unwrap()).unwrap();
    assert_eq!(provenance["rows_total"], 3);
    assert_eq!(provenance["rows_finished"], 3);
    assert!(provenance["interrupted"].is_null());

    // Every row is finished with these settings: resuming computes nothing.
    run(&file, &out, &["--resume"]);
    assert_eq!(lines(&results.join("rows.jsonl")), merged);

    // A row whose settings changed since is not kept under another row's --rows.
    let edited = THREE_ROWS.replace("input_step = [1.0]", "input_step = [2.0]");
    std::fs::write(&file, edited).unwrap();
    run(&file, &out, &["--rows", "1"]);
    let after = lines(&results.join("rows.jsonl"));
    assert_eq!(after.len(), 2, "row 3's old result is dropped: {after:?}");
    assert_eq!(after[1], merged[1], "row 2 is kept");
    assert!(
        !controllers(&results).iter().any(|f| f.starts_with("row03")),
        "the dropped row's controller goes with it"
    );
}

#[test]
fn a_signal_is_recorded_in_run_json_with_the_rows_finished() {
    let dir = scratch("sigint");
    let file = dir.join("long.toml");
    let mut text = THREE_ROWS.replace("runs = 20", "runs = 200");
    for k in 0..8 {
        text += &format!(
            "[[rows]]\nlabel = \"extra {k}\"\ntimesteps = [0.1, 0.3]\ninput_step = [0.{}]\n",
            k + 2
        );
    }
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let run_json = out.join("long/run.json");
    let finished = || -> u64 {
        std::fs::read_to_string(&run_json)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["rows_finished"].as_u64())
            .unwrap_or(0)
    };
    let started = std::time::Instant::now();
    while finished() < 1 && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(
        output.status.code(),
        Some(130),
        "exits as SIGINT would have it"
    );
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&run_json).unwrap()).unwrap();
    assert_eq!(provenance["interrupted"], "SIGINT");
    assert_eq!(provenance["rows_total"], 11);
    let done = provenance["rows_finished"].as_u64().unwrap();
    assert!((1..11).contains(&done), "{done} rows finished");
    assert_eq!(
        lines(&out.join("long/rows.jsonl")).len() as u64,
        done,
        "run.json counts the rows on disk"
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("SIGINT: stopped after"), "{stderr}");
}
