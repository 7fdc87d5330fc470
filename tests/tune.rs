//! The timestep search: on a small problem its greedy best equals the best of an exhaustive
//! search over every subset of the candidates within the budget; bad settings are refused;
//! an experiment's `[tune]` section runs the best set as a row of its own.

mod common;

use std::path::Path;
use tempo::plan::Experiment;
use tempo::plan::schema::TuneConfig;
use tempo::plan::search::Search;
use tempo::run::{RunOptions, run_experiment, tune_experiment};

fn small(search: Search) -> TuneConfig {
    TuneConfig {
        row: "0.1, 0.15, 0.2, 0.25, 0.3".into(),
        budget: 12,
        candidates: vec![0.1, 0.2, 0.3, 0.4],
        search,
    }
}

#[test]
fn greedy_finds_the_exhaustive_best_on_a_small_pendulum() {
    let exp = Experiment::load(Path::new("experiments/tune_pendulum.toml")).unwrap();
    let out = common::scratch("tune-small");
    let greedy = tune_experiment(&exp, &small(Search::Greedy), true, &out, false).unwrap();
    let exhaustive = tune_experiment(&exp, &small(Search::Exhaustive), true, &out, false).unwrap();
    // Every non-empty subset of four candidates fits 12 actions (3 inputs at four timesteps).
    assert_eq!(exhaustive.evaluations.len(), 15);
    assert!(greedy.evaluations.len() < exhaustive.evaluations.len());
    let (g, e) = (greedy.best(), exhaustive.best());
    assert!(
        e.guarantee.is_some(),
        "the small problem is feasible: {e:?}"
    );
    assert_eq!(
        g.guarantee, e.guarantee,
        "greedy {g:?} against exhaustive {e:?}"
    );
    // Each exhaustive evaluation of a set the greedy search also saw agrees with it.
    for ge in &greedy.evaluations {
        let same = exhaustive
            .evaluations
            .iter()
            .find(|x| x.timesteps == ge.timesteps)
            .unwrap();
        assert_eq!((same.guarantee, same.actions), (ge.guarantee, ge.actions));
    }
    for e in &exhaustive.evaluations {
        assert!(e.actions <= 12 && e.inputs_per_dim >= 1);
    }
    // The files a search writes.
    let csv = std::fs::read_to_string(out.join(&exp.name).join("tune.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        16,
        "a header and one line per evaluated set"
    );
}

#[test]
fn impossible_searches_are_refused_with_the_reason() {
    let exp = Experiment::load(Path::new("experiments/tune_pendulum.toml")).unwrap();
    let out = common::scratch("tune-refused");
    let run = |c: TuneConfig| {
        let e = tune_experiment(&exp, &c, true, &out, false).unwrap_err();
        common::chain(&e)
    };
    let mut c = small(Search::Greedy);
    c.candidates = vec![0.1, -0.2];
    assert!(run(c).contains("candidate timestep -0.2 is not positive"));
    let mut c = small(Search::Greedy);
    c.candidates = vec![0.1, 0.1];
    assert!(run(c).contains("listed twice"));
    let mut c = small(Search::Greedy);
    c.budget = 0;
    assert!(run(c).contains("budget of 0 actions"));
    let mut c = small(Search::Greedy);
    c.row = "no such row".into();
    let e = run(c);
    assert!(e.contains("tune.row") && e.contains("no such row"), "{e}");
}

#[test]
fn a_tune_section_runs_its_best_set_as_a_row() {
    let exp = Experiment::load(Path::new("experiments/tune_pendulum.toml")).unwrap();
    let out = common::scratch("tune-section");
    let options = RunOptions {
        quick: true,
        out_dir: out.clone(),
        show_progress: false,
        rows: None,
        resume: false,
        shard: None,
        share_builds: true,
        controller_format: Default::default(),
    };
    let output = run_experiment(&exp, &options).unwrap_or_else(|e| panic!("{e}"));
    let tune = output.tune.expect("the search's outcome");
    let best = tune.best();
    let label = format!("tuned: {}", best.label());
    let row = output
        .rows
        .iter()
        .find(|r| r.row == label)
        .expect("the tuned row");
    assert_eq!(row.timesteps, best.timesteps);
    assert_eq!(output.rows.len(), exp.config.rows.len() + 1);
    assert!(out.join(&exp.name).join("tune.json").exists());
    let figure = output
        .figures
        .iter()
        .find(|f| f.kind.name() == "timestep_search")
        .unwrap();
    assert_eq!(figure.skipped, None);
    assert!(out.join(&exp.name).join(&figure.file).exists());
}

#[test]
fn a_malformed_tune_section_is_refused_before_any_work() {
    use tempo::plan::Override;
    let file = Path::new("experiments/tune_pendulum.toml");
    let cases = [
        ("tune.budget=0", "tune.budget", "budget of 0 actions"),
        (
            "tune.candidates=[0.1, 0.0]",
            "tune.candidates",
            "0 is not positive",
        ),
        ("tune.candidates=[]", "tune.candidates", "empty"),
        ("tune.row=\"nope\"", "tune.row", "no row is labelled `nope`"),
        ("tune.search=\"sideways\"", "tune.search", "sideways"),
        (
            "tune.candidates=[0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0,1.1,1.2,1.3,1.4,1.5,1.6,1.7]",
            "tune.search",
            "",
        ),
    ];
    for (set, key, what) in cases {
        let mut overrides = vec![Override::parse(set).unwrap()];
        if key == "tune.search" && what.is_empty() {
            overrides.push(Override::parse("tune.search=\"exhaustive\"").unwrap());
        }
        let error = match Experiment::load_with(file, &overrides) {
            Err(e) => e.to_string(),
            Ok(exp) => tempo::plan::validate(&exp, false, true)
                .expect_err(set)
                .to_string(),
        };
        assert!(error.contains("tune_pendulum.toml"), "{set}: {error}");
        assert!(
            error.contains(key) && error.contains(what),
            "{set}: {error}"
        );
    }
}
