//! `--controller-format scots`: the `.scs` file read back by a small reader written here
//! from SCOTS v0.2's own reading rules (its `UniformGrid` rebuilt from the file with the
//! same rounding, its `WinningDomain` matrix), checked against tempo's own controller table.

mod common;
use common::{scratch, tempo};
use std::path::Path;

/// x' = u on a square whose cell centres are multiples of 0.2 (the box starts half a cell
/// below 0), two timesteps.
const INTEGRATOR: &str = r#"
title = "integrator"
[system]
kind = "ode"
states = ["x", "y"]
inputs = ["ux", "uy"]
f = ["ux", "uy"]
[state]
lower = [-1.1, -1.1]
upper = [1.1, 1.1]
cell_size = [0.2, 0.2]
[input]
lower = [-1.0, -1.0]
upper = [1.0, 1.0]
[integration]
max_substep = 0.05
[spec]
between_samples = "ignore"
initial = { lower = [-0.9, -0.9], upper = [-0.5, -0.5] }
targets = [{ lower = [0.3, 0.3], upper = [0.9, 0.9] }]
[cost]
kind = "time"
[simulation]
runs = 10
stress_runs = 10
[[rows]]
timesteps = [0.3, 0.6]
input_step = [0.5, 0.5]
"#;

/// One `UniformGrid` as SCOTS's `read_from_file` rebuilds it.
struct ScotsGrid {
    eta: Vec<f64>,
    first: Vec<f64>,
    points: Vec<u64>,
}

impl ScotsGrid {
    /// SCOTS widens the stored bounds by eta/4, then counts the multiples of eta between
    /// them with `llround(|b| / eta +- sign (0.5 - eta / 1e10))`.
    fn from_bounds(eta: Vec<f64>, lower: &[f64], upper: &[f64]) -> Self {
        let sign = |v: f64| {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        let mut first = Vec::new();
        let mut points = Vec::new();
        for i in 0..eta.len() {
            let (lb, ub) = (lower[i] - eta[i] / 4.0, upper[i] + eta[i] / 4.0);
            let delta = eta[i] / 1e10;
            let (sl, su) = (sign(lb), sign(ub));
            let no_l = (lb.abs() / eta[i] + sl * (0.5 - delta)).round();
            let no_u = (ub.abs() / eta[i] - su * (0.5 - delta)).round();
            points.push((su * no_u - sl * no_l + 1.0) as u64);
            first.push(sl * no_l * eta[i]);
        }
        Self { eta, first, points }
    }

    /// SCOTS's `itox`: dimension 0 varies fastest.
    fn itox(&self, mut id: u64) -> Vec<f64> {
        let mut x = Vec::new();
        for k in 0..self.eta.len() {
            x.push(self.first[k] + (id % self.points[k]) as f64 * self.eta[k]);
            id /= self.points[k];
        }
        x
    }

    fn size(&self) -> u64 {
        self.points.iter().product()
    }
}

/// The lines after the first `#SCOTS:<section>` line (or all of them).
fn section<'a>(lines: &'a [&'a str], name: &str) -> &'a [&'a str] {
    let at = lines
        .iter()
        .position(|l| *l == format!("#SCOTS:{name}"))
        .unwrap_or_else(|| panic!("no section {name}"));
    &lines[at..]
}

fn member(lines: &[&str], name: &str) -> String {
    let at = lines
        .iter()
        .position(|l| *l == format!("#MEMBER:{name}"))
        .unwrap();
    lines[at + 1].to_string()
}

fn vector(lines: &[&str], name: &str) -> Vec<f64> {
    let at = lines
        .iter()
        .position(|l| *l == format!("#VECTOR:{name}"))
        .unwrap();
    let n: usize = lines[at + 1]
        .strip_prefix("#BEGIN:")
        .unwrap()
        .parse()
        .unwrap();
    let values: Vec<f64> = lines[at + 2..at + 2 + n]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(lines[at + 2 + n], "#END");
    values
}

fn grid(lines: &[&str], name: &str) -> ScotsGrid {
    let s = section(lines, name);
    let dim: usize = member(s, "DIM").parse().unwrap();
    let eta = vector(s, "ETA");
    assert_eq!(eta.len(), dim);
    ScotsGrid::from_bounds(eta, &vector(s, "LOWER_LEFT"), &vector(s, "UPPER_RIGHT"))
}

/// The winning domain: (state id, input id) per line of the `#MATRIX:DATA` block.
fn winning_domain(lines: &[&str]) -> (u64, Vec<(u64, u64)>) {
    let at = lines.iter().position(|l| *l == "#MATRIX:DATA").unwrap();
    let size: Vec<u64> = lines[at + 1]
        .strip_prefix("#BEGIN:")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(size[1], 1, "one input per state");
    let mut domain = Vec::new();
    for line in &lines[at + 2..] {
        if *line == "#END" {
            return (size[0], domain);
        }
        let ids: Vec<u64> = line
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(ids.len(), 2, "{line}");
        domain.push((ids[0], ids[1]));
    }
    panic!("no #END");
}

fn run(file: &Path, out: &Path) -> (String, String) {
    let (ok, stdout, stderr) = tempo(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--controller-format",
        "scots",
    ]);
    assert!(ok, "{stderr}");
    (stdout, stderr)
}

#[test]
fn a_scots_controller_file_reads_back_as_tempo_controller() {
    let dir = scratch("scots");
    let file = dir.join("integrator.toml");
    std::fs::write(&file, INTEGRATOR).unwrap();
    run(&file, &dir.join("out"));
    let folder = dir.join("out/integrator/controllers");
    let text = std::fs::read_to_string(folder.join("row01.scs")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(&lines[..2], ["#SCOTS:v0.2", "#TYPE:STATICCONTROLLER"]);
    let states = grid(&lines, "STATE_SPACE");
    let inputs = grid(&lines, "INPUT_SPACE");
    assert_eq!(states.points, [11, 11]);
    assert_eq!(
        inputs.points,
        [5, 5, 2],
        "two input axes and the timestep's index"
    );
    let (rows, domain) = winning_domain(&lines);
    assert_eq!(rows, states.size());

    let header: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("row01.json")).unwrap()).unwrap();
    let timesteps: Vec<f64> = serde_json::from_value(header["timesteps"].clone()).unwrap();
    let table = std::fs::read_to_string(folder.join("row01.csv")).unwrap();
    let mut tempo_rows: Vec<Vec<f64>> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    tempo_rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
    assert!(!tempo_rows.is_empty());
    assert_eq!(domain.len(), tempo_rows.len(), "the same domain");
    for ((state, input), row) in domain.iter().zip(&tempo_rows) {
        // cell, x, y, value, ux, uy, timestep
        assert_eq!(*state as f64, row[0]);
        let x = states.itox(*state);
        assert!((x[0] - row[1]).abs() < 1e-9 && (x[1] - row[2]).abs() < 1e-9);
        let u = inputs.itox(*input);
        assert!((u[0] - row[4]).abs() < 1e-9 && (u[1] - row[5]).abs() < 1e-9);
        assert_eq!(timesteps[u[2] as usize], row[6], "the timestep's index");
    }
}

#[test]
fn a_grid_off_scots_multiples_is_written_in_tempo_format_only_and_says_why() {
    let dir = scratch("scots-off");
    let file = dir.join("integrator.toml");
    // Centres at -0.9, -0.7, ...: not multiples of 0.2.
    let shifted = INTEGRATOR
        .replace("lower = [-1.1, -1.1]", "lower = [-1.0, -1.0]")
        .replace("upper = [1.1, 1.1]", "upper = [1.0, 1.0]");
    std::fs::write(&file, shifted).unwrap();
    let (_, stderr) = run(&file, &dir.join("out"));
    assert!(
        stderr.contains("no SCOTS controller file: state dimension 1"),
        "{stderr}"
    );
    let folder = dir.join("out/integrator/controllers");
    assert!(folder.join("row01.json").exists());
    assert!(!folder.join("row01.scs").exists());
}
