//! Helpers shared by the integration tests.

#![allow(dead_code)] // each test crate uses its own subset

use std::path::PathBuf;

/// The rows.csv columns that are measured seconds: the only ones two runs of the same rows
/// may differ in.
pub const TIMINGS: [&str; 7] = [
    "build_s",
    "synth_s",
    "gb_build_s",
    "audit_s",
    "sim_s",
    "check_s",
    "certificate_s",
];

/// A fresh folder under the system's temporary folder, unique to this process.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tempo-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `f` run in a thread pool of its own with `threads` threads (for the checks that results
/// do not depend on the thread count).
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Splits one CSV line, honouring quotes.
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                out.last_mut().unwrap().push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            _ => out.last_mut().unwrap().push(c),
        }
    }
    out
}

use tempo::abstraction::{ActionSet, InputSpacing};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::spec::ReachAvoid;

/// A small vehicle problem: the paper's state box at cell 0.4, 9 inputs x 3 timesteps, one
/// wall between the start and the target.
pub fn small_vehicle_maze() -> (Grid<3>, ActionSet<2>, ReachAvoid<3>) {
    let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
    let grid = Grid::new(domain, [0.4, 0.4, 0.4]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        &[InputSpacing::Step(0.9), InputSpacing::Step(0.9)],
        vec![0.3, 1.1, 1.9],
    )
    .unwrap();
    let spec = ReachAvoid {
        initial: Hyperbox::new([0.5, 0.5, 0.0], [0.5, 0.5, 0.0]).unwrap(),
        targets: vec![Hyperbox::new([7.0, 7.0, -3.5], [9.5, 9.5, 3.5]).unwrap()],
        obstacles: vec![Hyperbox::new([4.0, 0.0, -3.5], [4.4, 6.0, 3.5]).unwrap()],
        safe: Vec::new(),
        conditions: Default::default(),
    };
    (grid, actions, spec)
}

/// The pendulum's state box of Table I: theta in [-pi, 2 pi], omega in [-10, 10].
pub fn pendulum_box() -> tempo::geometry::Hyperbox<2> {
    tempo::geometry::Hyperbox::new(
        [-std::f64::consts::PI, -10.0],
        [2.0 * std::f64::consts::PI, 10.0],
    )
    .unwrap()
}

/// The vehicle's state box of Table II: [-0.1, 10.1]^2 x [-pi - 0.4, pi + 0.4].
pub fn vehicle_box() -> tempo::geometry::Hyperbox<3> {
    tempo::geometry::Hyperbox::new(
        [-0.1, -0.1, -std::f64::consts::PI - 0.4],
        [10.1, 10.1, std::f64::consts::PI + 0.4],
    )
    .unwrap()
}

/// Table I's pendulum grid (cells of 0.1) and its five-timestep action set (9 inputs).
pub fn pendulum_temporal() -> (tempo::grid::Grid<2>, tempo::abstraction::ActionSet<1>) {
    use tempo::abstraction::{ActionSet, InputSpacing};
    let grid = tempo::grid::Grid::new(pendulum_box(), [0.1, 0.1]).unwrap();
    let inputs = tempo::geometry::Hyperbox::new([-6.0], [6.0]).unwrap();
    let actions = ActionSet::grid(
        &inputs,
        &[InputSpacing::Step(1.5)],
        vec![0.1, 0.15, 0.2, 0.25, 0.3],
    )
    .unwrap();
    (grid, actions)
}

/// Table II's vehicle grid (cells of 0.2) with 16 inputs at four timesteps, the longest
/// (1.9 s) the data-driven row's.
pub fn vehicle_temporal() -> (tempo::grid::Grid<3>, tempo::abstraction::ActionSet<2>) {
    use tempo::abstraction::{ActionSet, InputSpacing};
    let grid = tempo::grid::Grid::new(vehicle_box(), [0.2, 0.2, 0.2]).unwrap();
    let inputs = tempo::geometry::Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let actions = ActionSet::grid(
        &inputs,
        &[InputSpacing::Count(4), InputSpacing::Count(4)],
        vec![0.2, 0.5, 0.8, 1.9],
    )
    .unwrap();
    (grid, actions)
}

/// An error and its sources on one line, as the command line prints them: `a: b: c`.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out += &format!(": {s}");
        source = s.source();
    }
    out
}

/// The clauses of an error line (its parts between `: `) that appear more than once.
pub fn repeated_clauses(line: &str) -> Vec<String> {
    let clauses: Vec<&str> = line.split(": ").map(str::trim).collect();
    let mut repeated: Vec<String> = Vec::new();
    for (i, c) in clauses.iter().enumerate() {
        if clauses[..i].contains(c) && !repeated.iter().any(|r| r == c) {
            repeated.push(c.to_string());
        }
    }
    repeated
}

/// Runs the `tempo` binary with `args`; its exit status, stdout and stderr.
pub fn tempo(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(args)
        .output()
        .expect("the tempo binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The one error line a failed `tempo` command printed, checked to say each clause once.
pub fn cli_error(args: &[&str]) -> String {
    let (ok, _, stderr) = tempo(args);
    assert!(!ok, "`tempo {}` succeeded", args.join(" "));
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(
        lines.len(),
        1,
        "one error line from `tempo {}`: {stderr}",
        args.join(" ")
    );
    let line = lines[0].to_string();
    let repeated = repeated_clauses(&line);
    assert!(repeated.is_empty(), "`{line}` repeats {repeated:?}");
    line
}

/// The message with which `text`, read as `experiments/<name>`, is refused (by loading or
/// by the whole check), and the same file given to `tempo run` and `tempo check`: both
/// print that message, once, on one line. Panics if the file is accepted.
pub fn refusal(name: &str, text: &str) -> String {
    use tempo::plan::{Experiment, validate};
    let shown_in_library = format!("experiments/{name}");
    let file = std::path::Path::new(&shown_in_library);
    let message = match Experiment::parse(file, text) {
        Err(e) => chain(&e),
        Ok(exp) => match validate(&exp, false, false) {
            Err(e) => chain(&e),
            Ok(()) => panic!("accepted a bad file:\n{text}"),
        },
    };
    let dir = scratch(&format!(
        "refusal-{:016x}",
        tempo::plan::schema::fnv1a(text.as_bytes())
    ));
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let shown = path.display().to_string();
    let expected = format!("error: {}", message.replace(&shown_in_library, &shown));
    let out = dir.join("results").display().to_string();
    let run = cli_error(&["run", &shown, "--out", &out]);
    let check = cli_error(&["check", &shown]);
    assert_eq!(run, expected, "`tempo run` says what the library says");
    assert_eq!(check, run, "`tempo check` fails with `run`'s message");
    let _ = std::fs::remove_dir_all(&dir);
    message
}

/// A small pendulum problem after its `[system]` section (state box, inputs, integration,
/// specification, cost, one row): the refusal tests write a title and a system before it.
#[macro_export]
macro_rules! pendulum_problem {
    () => {
        r#"[state]
lower = [-3.2, -10.0]
upper = [6.3, 10.0]
cell_size = [0.2, 0.2]
[input]
lower = [-6.0]
upper = [6.0]
[integration]
max_substep = 0.01
[spec]
initial = { lower = [-0.1, -0.5], upper = [0.1, 0.5] }
targets = [{ lower = [2.8, -1.0], upper = [3.4, 1.0] }]
[cost]
kind = "effort"
epsilon = 1e-9
[[rows]]
timesteps = [0.1, 0.2]
input_step = [1.5]
"#
    };
}

/// `base` with `from` replaced by `to`, refused as `experiments/<name>` (see [`refusal`]).
pub fn edited_refusal(base: &str, name: &str, from: &str, to: &str) -> String {
    assert!(
        base.contains(from),
        "the test edits a line that exists: {from}"
    );
    refusal(name, &base.replacen(from, to, 1))
}

/// `message` says every word of `words`.
pub fn assert_says(message: &str, words: &[&str]) {
    for w in words {
        assert!(message.contains(w), "`{w}` missing from: {message}");
    }
}

/// `message` names `experiments/<name>` and every word of `words`.
pub fn assert_names(message: &str, name: &str, words: &[&str]) {
    assert!(
        message.contains(&format!("experiments/{name}")),
        "no file in: {message}"
    );
    for w in words {
        assert!(message.contains(w), "`{w}` missing from: {message}");
    }
}

/// The typed system of an experiment file, with `--set` overrides.
pub fn system_of<const N: usize, const M: usize>(
    file: &str,
    overrides: &[&str],
) -> tempo::system::Ode<N, M> {
    let overrides: Vec<_> = overrides
        .iter()
        .map(|o| tempo::plan::Override::parse(o).unwrap())
        .collect();
    let exp = tempo::plan::Experiment::load_with(std::path::Path::new(file), &overrides).unwrap();
    tempo::plan::ode_system(&exp.config.system).expect("the file's dimensions")
}

/// The paper's vehicle as its experiment files write it, closed-form flow included.
pub fn vehicle() -> tempo::system::Ode<3, 2> {
    system_of("experiments/path_planning.toml", &[])
}

/// The paper's pendulum as its experiment files write it, at gravity `g` and length `l`.
pub fn pendulum_with(g: f64, l: f64) -> tempo::system::Ode<2, 1> {
    system_of(
        "experiments/pendulum.toml",
        &[
            &format!("system.parameters.g={g:?}"),
            &format!("system.parameters.l={l:?}"),
        ],
    )
}

/// The paper's pendulum, `g = 9.81`, `l = 1`.
pub fn pendulum() -> tempo::system::Ode<2, 1> {
    pendulum_with(9.81, 1.0)
}

/// The model of `f` over the named states and inputs, without parameters or definitions.
pub fn model_of(states: &[&str], inputs: &[&str], f: &[&str]) -> tempo::equations::Model {
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    tempo::equations::Model::new(&tempo::equations::Equations {
        states: &names(states),
        inputs: &names(inputs),
        parameters: &std::collections::BTreeMap::new(),
        definitions: &std::collections::BTreeMap::new(),
        f: &names(f),
    })
    .expect("a valid field")
}

/// The rows.csv of a file run by `tempo run` in `dir`, as header and rows.
pub struct Rows {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Rows {
    pub fn field(&self, row: usize, key: &str) -> String {
        let at = self.header.iter().position(|h| h == key);
        self.rows[row][at.unwrap_or_else(|| panic!("no column {key}"))].clone()
    }
}

pub fn run_rows(dir: &std::path::Path, name: &str, text: &str) -> Rows {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(format!("out-{name}"));
    let (ok, _, stderr) = tempo(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join(name).join("rows.csv")).unwrap();
    let mut lines = csv.lines();
    let header = split_csv(lines.next().unwrap());
    Rows {
        header,
        rows: lines.map(split_csv).collect(),
    }
}
