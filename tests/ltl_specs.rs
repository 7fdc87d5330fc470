//! Co-safe temporal logic through the row pipeline, on Dionysos's integrator example
//! (experiments/integrator_ltl.toml): the closed loop on the real dynamics satisfies the
//! formula as its automaton reads the true states, never meets a `G !` region between
//! samples under `avoid`, and a labelling that counts ambiguous cells as inside is caught.

mod common;

use std::path::Path;
use tempo::abstraction::Abstraction;
use tempo::cost::Time;
use tempo::ltl::CellLetters;
use tempo::plan::{Experiment, Problem, ode_system};
use tempo::run::row_setup::{RowSetup, Solved};
use tempo::simulate::{ClosedLoop, Outcome, Starts};
use tempo::synthesis::product::{MemoryController, Product};
use tempo::system::Ode;

const FILE: &str = "experiments/integrator_ltl.toml";

struct Row {
    problem: Problem<2, 2>,
    system: Ode<2, 2>,
    index: usize,
}

fn row(label: &str) -> Row {
    let exp = Experiment::load(Path::new(FILE)).unwrap();
    let problem = Problem::<2, 2>::new(&exp, true).unwrap();
    let index = problem
        .rows
        .iter()
        .position(|r| r.label == label)
        .unwrap_or_else(|| panic!("no row {label}"));
    Row {
        system: ode_system(&exp.config.system).unwrap(),
        problem,
        index,
    }
}

impl Row {
    fn setup(&self) -> RowSetup<2, 2> {
        RowSetup::new(&self.problem.rows[self.index])
    }

    fn build(&self, setup: &RowSetup<2, 2>) -> (Abstraction, Solved) {
        let plan = &self.problem.rows[self.index];
        let abs = setup
            .growth_bound(&self.system, plan, &|_| {})
            .unwrap()
            .abstraction;
        let solved = setup.solve_spec(&abs, &Time, &|_| {});
        (abs, solved)
    }

    fn closed_loop<'a>(
        &'a self,
        setup: &'a RowSetup<2, 2>,
        abs: &'a Abstraction,
        solution: &'a tempo::synthesis::Solution,
        memory: &'a MemoryController,
    ) -> ClosedLoop<'a, Ode<2, 2>, 2, 2> {
        setup.closed_loop(
            &self.system,
            &self.problem.rows[self.index],
            &self.problem.simulation,
            &Time,
            solution,
            Some(memory),
            Some(abs),
        )
    }
}

/// Every run from I and over the domain satisfies the formula within its bound, and each
/// recorded run's word, read at its sampling instants from the true states, is one the
/// automaton accepts; under `avoid` no fine state between samples lies in `obs`.
#[test]
fn closed_loops_satisfy_the_formula_and_keep_out_of_g_regions_between_samples() {
    for label in ["0.3 (Dionysos)", "0.3, 0.6, 0.9", "0.3, 0.6, 0.9 (avoid)"] {
        let row = row(label);
        let setup = row.setup();
        let (abs, solved) = row.build(&setup);
        let memory = solved
            .memory
            .as_ref()
            .expect("a temporal-logic row has memory");
        let closed = row.closed_loop(&setup, &abs, &solved.solution, memory);
        for starts in [Starts::Initial, Starts::Domain] {
            let mc = closed.monte_carlo(starts, 400, 7);
            assert_eq!(mc.reached, mc.runs, "{label} {starts:?}: {mc:?}");
        }
        let ltl = setup.ltl.as_ref().unwrap();
        let obs = ltl.regions.iter().find(|r| r.name == "obs").unwrap();
        let avoid = label.ends_with("(avoid)");
        let mut crossings = 0;
        for k in 0..100 {
            let run = closed.recorded_run(Starts::Domain, 400, k, 7).unwrap();
            assert_eq!(run.outcome, Outcome::Reached, "{label} run {k}");
            let word: Vec<_> = run
                .trajectory
                .iter()
                .map(|s| ltl.letter_at(&[s.state[0], s.state[1]]))
                .collect();
            assert!(ltl.dfa.accepts(&word), "{label} run {k}: {word:?}");
            // Only the last instant is accepted: the run stops at the first.
            assert!(!ltl.dfa.accepts(&word[..word.len() - 1]), "{label} run {k}");
            let between = run
                .trajectory
                .iter()
                .flat_map(|s| s.path.iter())
                .filter(|p| obs.contains(&[p[0], p[1]]))
                .count();
            crossings += between;
        }
        if avoid {
            assert_eq!(crossings, 0, "{label}: fine states in obs under avoid");
        }
    }
}

/// The unsound reading Dionysos's INNER semantics makes for a negated atom, taken further:
/// a cell across a region's boundary read as inside it. The controller's memory then
/// believes the run has visited a room it may not have, and the closed loop, which
/// monitors the true word, catches it.
#[test]
fn ambiguous_cells_counted_as_inside_are_caught_by_the_closed_loop() {
    let row = row("0.3 (Dionysos)");
    let setup = row.setup();
    let (abs, sound) = row.build(&setup);
    let letters = setup.letters.as_ref().unwrap();
    let ambiguous = letters.iter().filter(|l| l.may != 0).count();
    assert!(
        ambiguous > 0,
        "the example has cells across region boundaries"
    );
    let inside: Vec<CellLetters> = letters
        .iter()
        .map(|l| CellLetters {
            must: l.must | l.may,
            may: 0,
        })
        .collect();
    let ltl = setup.ltl.as_ref().unwrap();
    let product = Product::new(&abs, &ltl.dfa, &inside, &setup.spec.initial).unwrap();
    let solution = product.solve(|_, _| 0.3);
    let unsound = product.into_controller(solution, inside);
    let start = unsound.from_start();
    let closed = row.closed_loop(&setup, &abs, &start, &unsound);
    let mc = closed.monte_carlo(Starts::Domain, 2000, 3);
    assert!(
        mc.unpredicted + mc.violated + mc.obstacle > 0,
        "the unsound labels went unnoticed: {mc:?}"
    );
    // The sound labels on the same abstraction and runs: no failure.
    let memory = sound.memory.as_ref().unwrap();
    let closed = row.closed_loop(&setup, &abs, &sound.solution, memory);
    let mc = closed.monte_carlo(Starts::Domain, 2000, 3);
    assert_eq!(mc.reached, mc.runs, "{mc:?}");
}

/// Through `tempo run`: the rows say what they solved, and a set of timesteps is never worse
/// than its shortest member alone (its actions include that member's).
#[test]
fn the_integrator_rows_report_the_automaton_and_compare_timestep_sets() {
    let dir = common::scratch("ltl-integrator");
    let text = std::fs::read_to_string(FILE).unwrap();
    let rows = common::run_rows(&dir, "integrator_ltl", &text);
    let guarantee = |r: usize| rows.field(r, "guarantee").parse::<f64>().unwrap();
    for r in 0..rows.rows.len() {
        assert_eq!(rows.field(r, "spec"), "ltl");
        assert_eq!(rows.field(r, "automaton_states"), "4");
    }
    // Rows 0, 2, 3: 0.3, {0.3, 0.6}, {0.3, 0.6, 0.9}.
    assert!(guarantee(2) <= guarantee(0) && guarantee(3) <= guarantee(2));
    assert!(guarantee(3) < guarantee(0), "the longer steps help here");
    let share = |r: usize, key: &str| rows.field(r, key).parse::<f64>().unwrap();
    for r in [0, 2, 3, 4, 5] {
        assert_eq!(share(r, "mc_success"), 1.0, "row {r}");
        assert_eq!(share(r, "stress_success"), 1.0, "row {r}");
        assert_eq!(rows.field(r, "mc_violated"), "0", "row {r}");
        assert_eq!(rows.field(r, "stress_violated"), "0", "row {r}");
    }
}

/// A temporal-logic file that asks for what cannot be posed is refused, naming the key and
/// the reason.
#[test]
fn temporal_logic_files_that_cannot_be_posed_are_refused() {
    let base = std::fs::read_to_string(FILE).unwrap();
    let formula = "formula = \"G(!obs) & F(g1 & ((!danger) U g2))\"";
    let cases: [(&str, &str, &[&str]); 6] = [
        (formula, "", &["spec.formula", "needs a formula"]),
        (
            formula,
            "formula = \"G(g1)\"",
            &["spec.formula", "`G` applies to negated"],
        ),
        (formula, "formula = \"F(room)\"", &["spec.formula", "room"]),
        (
            formula,
            "formula = \"F g1\"\ntargets = [{ lower = [1.0, 1.0], upper = [1.7, 1.7] }]",
            &["spec.targets", "labels"],
        ),
        (
            "name = \"g2\"",
            "name = \"g1\"",
            &["spec.labels[1].name", "also the name of label 0"],
        ),
        (
            "name = \"danger\"",
            "name = \"F\"",
            &["spec.labels[3].name", "cannot be an atom"],
        ),
    ];
    for (from, to, words) in cases {
        let message = common::edited_refusal(&base, "integrator_ltl.toml", from, to);
        common::assert_names(&message, "integrator_ltl.toml", words);
    }
    // A formula under another kind.
    let message = common::edited_refusal(
        &base,
        "integrator_ltl.toml",
        "kind = \"ltl\"",
        "kind = \"safety\"",
    );
    common::assert_names(
        &message,
        "integrator_ltl.toml",
        &["spec.formula", "only kind"],
    );
}

/// A temporal-logic controller file carries its memory: loaded back, its start in each cell
/// is the row's controller, and `tempo simulate` follows the memory to a run the formula
/// accepts.
#[test]
fn a_temporal_logic_controller_file_carries_its_memory() {
    let dir = common::scratch("ltl-controller-file");
    let text = std::fs::read_to_string(FILE).unwrap();
    let out = dir.join("out");
    let file = dir.join("integrator_ltl.toml");
    std::fs::write(&file, &text).unwrap();
    let (ok, _, stderr) = common::tempo(&[
        "run",
        file.to_str().unwrap(),
        "--quick",
        "--rows",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let header = out.join("integrator_ltl/controllers/row04.json");
    let loaded = tempo::output::controller_file::load_controller::<2, 2>(&header).unwrap();
    let (ltl, memory) = loaded.memory.as_ref().expect("the file has its memory");
    assert_eq!(ltl.dfa.states(), 4);
    assert_eq!(ltl.regions.len(), 4);
    // The same row solved here gives the same controller with memory.
    let row = row("0.3, 0.6, 0.9");
    let setup = row.setup();
    let (_, solved) = row.build(&setup);
    let fresh = solved.memory.unwrap();
    assert_eq!(memory.sets, fresh.sets);
    assert_eq!(memory.product.controller, fresh.product.controller);
    // Accepted sets have no action in the table; loading gives them their value 0 back.
    assert_eq!(memory.product.value, fresh.product.value);
    assert_eq!(loaded.controller, solved.solution.controller);
    let (ok, stdout, stderr) = common::tempo(&[
        "simulate",
        "--controller",
        header.to_str().unwrap(),
        "--from=-1.65,-1.65",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("outcome: satisfied the formula"),
        "{stdout}"
    );
    // A header whose memory is gone is refused with the reason.
    let json = std::fs::read_to_string(&header).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value.as_object_mut().unwrap().remove("memory");
    std::fs::write(&header, value.to_string()).unwrap();
    let message = common::cli_error(&[
        "simulate",
        "--controller",
        header.to_str().unwrap(),
        "--from=-1.65,-1.65",
    ]);
    common::assert_says(&message, &["temporal-logic controller needs its memory"]);
}

/// Dionysos's own monitor of the example (its `mon_next`), written as an automaton table,
/// poses the same problem as the formula here: every row gets the same guarantee.
const MONITOR: &str = r#"[spec.automaton]
states = 4
initial = 1
accepting = [3]
never = ["obs"]
transitions = [
  { from = 0, on = "true", to = 0 },
  { from = 3, on = "true", to = 3 },
  { from = 1, on = "obs", to = 0 },
  { from = 1, on = "g1 & g2", to = 3 },
  { from = 1, on = "g1", to = 2 },
  { from = 1, on = "true", to = 1 },
  { from = 2, on = "obs", to = 0 },
  { from = 2, on = "g2", to = 3 },
  { from = 2, on = "danger", to = 0 },
  { from = 2, on = "true", to = 2 },
]

[[spec.labels]]
name = "g1""#;

#[test]
fn an_automaton_table_poses_the_same_problem_as_its_formula() {
    let base = std::fs::read_to_string(FILE).unwrap();
    let formula = "formula = \"G(!obs) & F(g1 & ((!danger) U g2))\"\n";
    let table =
        base.replacen(formula, "", 1)
            .replacen("[[spec.labels]]\nname = \"g1\"", MONITOR, 1);
    assert_ne!(table, base);
    let dir = common::scratch("ltl-automaton-table");
    let quick = |name: &str, text: &str| {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = dir.join(format!("out-{name}"));
        let (ok, _, stderr) = common::tempo(&[
            "run",
            file.to_str().unwrap(),
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{stderr}");
        std::fs::read_to_string(out.join(name).join("rows.csv")).unwrap()
    };
    let column = |csv: &str, key: &str| -> Vec<String> {
        let mut lines = csv.lines();
        let header = common::split_csv(lines.next().unwrap());
        let at = header.iter().position(|h| h == key).unwrap();
        lines.map(|l| common::split_csv(l)[at].clone()).collect()
    };
    let (from_formula, from_table) = (quick("formula", &base), quick("table", &table));
    assert_eq!(
        column(&from_formula, "guarantee"),
        column(&from_table, "guarantee")
    );
    assert_eq!(column(&from_table, "automaton_states"), vec!["4"; 7]);
    // Under `never`, obs is an obstacle between samples: the avoid rows agree too.
    assert_eq!(
        column(&from_formula, "mc_intersample"),
        column(&from_table, "mc_intersample")
    );
    // A table that lets a letter through, or a `never` label the automaton survives, is
    // refused.
    let gap = common::edited_refusal(
        &table,
        "integrator_ltl.toml",
        "  { from = 1, on = \"true\", to = 1 },\n",
        "",
    );
    common::assert_names(
        &gap,
        "integrator_ltl.toml",
        &["state 1 has no transition on the letter"],
    );
    let survives = common::edited_refusal(
        &table,
        "integrator_ltl.toml",
        "{ from = 1, on = \"obs\", to = 0 }",
        "{ from = 1, on = \"obs\", to = 1 }",
    );
    common::assert_names(
        &survives,
        "integrator_ltl.toml",
        &[
            "spec.automaton.never[0]",
            "from state 1",
            "can still accept",
        ],
    );
}

/// `tempo check` names the automaton and each label's cells, and warns about a label that
/// holds no whole cell.
#[test]
fn tempo_check_counts_each_labels_cells() {
    let base = std::fs::read_to_string(FILE).unwrap();
    let dir = common::scratch("ltl-check");
    let check = |text: &str| {
        let file = dir.join("integrator_ltl.toml");
        std::fs::write(&file, text).unwrap();
        let (ok, stdout, stderr) = common::tempo(&["check", file.to_str().unwrap()]);
        assert!(ok, "{stderr}");
        stdout
    };
    let out = check(&base);
    common::assert_says(&out, &["automaton of 4 states", "`g1` 9 inside, 16 across"]);
    assert!(!out.contains("warning"), "{out}");
    let tiny = base.replacen(
        "boxes = [{ lower = [1.0, 1.0], upper = [1.7, 1.7] }]",
        "boxes = [{ lower = [1.0, 1.0], upper = [1.1, 1.1] }]",
        1,
    );
    let out = check(&tiny);
    common::assert_says(&out, &["warning: row 1", "label `g1` holds no whole cell"]);
}

/// `tempo tune` searches timestep sets on the product: its best set's guarantee is the one
/// the tuned row then gets through the whole pipeline, and no worse than the file's 0.3 s.
#[test]
fn a_timestep_search_runs_on_the_product() {
    let base = std::fs::read_to_string(FILE).unwrap();
    let text = format!(
        "{base}\n[tune]\nrow = \"0.3 (Dionysos)\"\nbudget = 75\ncandidates = [0.3, 0.6, 0.9, 1.2]\nsearch = \"exhaustive\"\n"
    );
    let dir = common::scratch("ltl-tune");
    let rows = common::run_rows(&dir, "integrator_ltl", &text);
    let last = rows.rows.len() - 1;
    assert!(rows.field(last, "row").starts_with("tuned:"));
    let tuned: f64 = rows.field(last, "guarantee").parse().unwrap();
    let single: f64 = rows.field(0, "guarantee").parse().unwrap();
    assert!(tuned <= single, "{tuned} > {single}");
    let csv =
        std::fs::read_to_string(dir.join("out-integrator_ltl/integrator_ltl/tune.csv")).unwrap();
    let best = csv
        .lines()
        .find(|l| l.ends_with(",true"))
        .expect("the search marks its best set");
    let fields = common::split_csv(best);
    let searched: f64 = fields[5].parse().unwrap();
    assert!(
        (searched - tuned).abs() < 1e-9,
        "search {searched}, row {tuned}"
    );
}

/// A reach-and-stay file refuses a timestep search: the search compares reach-avoid
/// guarantees, which a reach-and-stay row does not have.
#[test]
fn a_reach_and_stay_file_refuses_a_timestep_search() {
    let base = std::fs::read_to_string("experiments/dcdc_reach_stay.toml").unwrap();
    let text = format!(
        "{base}\n[tune]\nrow = \"0.5\"\nbudget = 4\ncandidates = [0.5, 1.0]\nsearch = \"exhaustive\"\n"
    );
    let message = common::refusal("dcdc_reach_stay.toml", &text);
    common::assert_names(
        &message,
        "dcdc_reach_stay.toml",
        &["`tune`", "reach-and-stay"],
    );
}
