//! Every figure kind, drawn from made-up rows: the file is valid SVG (it parses as XML with an
//! `<svg>` root) and holds what the figure promises: one arrow head per trajectory step, a
//! bar per timestep, a point per row, the legend entries.

use tempo::abstraction::{AbstractionStats, TimestepStats};
use tempo::audit::{PacCertificate, SampledAudit};
use tempo::figures::{
    ControllerData, FigureError, FigureInput, FigureRow, Rect, Scene, ValueGrid, render,
};
use tempo::plan::schema::{FigureConfig, FigureKind};
use tempo::row_result::{RowResult, SampledSummary};
use tempo::simulate::{MonteCarlo, Outcome, RecordedRun, RunOrigin, Step};

fn scene() -> Scene {
    Scene {
        domain: Rect {
            lower: [0.0, 0.0],
            upper: [10.0, 8.0],
        },
        initial: Rect {
            lower: [1.0, 1.0],
            upper: [1.0, 1.0],
        },
        targets: vec![Rect {
            lower: [8.0, 6.0],
            upper: [9.0, 7.0],
        }],
        obstacles: vec![Rect {
            lower: [4.0, 0.0],
            upper: [4.5, 5.0],
        }],
        regions: Vec::new(),
        axes: ["x [m]".into(), "y [m]".into()],
        cost: "time [s]".into(),
        periods: [None, None],
    }
}

fn stats(timesteps: usize, self_loops: u64) -> AbstractionStats {
    AbstractionStats {
        cells: 80,
        actions: 4 * timesteps as u64,
        available_pairs: 100 * timesteps as u64,
        transitions: 400 * timesteps as u64,
        self_loop_pairs: self_loops * timesteps as u64,
        max_successors: 9,
        per_timestep: (0..timesteps)
            .map(|k| TimestepStats {
                available_pairs: 100,
                transitions: 300 + 100 * k as u64,
                self_loop_pairs: self_loops,
            })
            .collect(),
    }
}

fn row(label: &str, timesteps: &[f64], guarantee: Option<f64>) -> RowResult {
    let mc = MonteCarlo {
        runs: 100,
        reached: 90,
        success_interval: (0.82, 0.95),
        steps_per_timestep: (1..=timesteps.len() as u64).collect(),
        ..MonteCarlo::default()
    };
    RowResult {
        experiment: "figures".into(),
        row: label.into(),
        method: "growth_bound".into(),
        between_samples: "ignore".into(),
        timesteps: timesteps.to_vec(),
        inputs: 4,
        actions: 4 * timesteps.len(),
        cell_size: vec![1.0, 1.0],
        stats: stats(timesteps.len(), 10),
        build_s: 0.0,
        synth_s: 0.0,
        domain_cells: if guarantee.is_some() { 40 } else { 3 },
        initial_cells: 1,
        target_cells: 1,
        obstacle_cells: 5,
        guarantee,
        paper: None,
        quick: false,
        sampled: None,
        escapes: None,
        mc: guarantee.map(|_| mc.clone()),
        stress: Some(mc),
        sim_s: 0.0,
        controller_file: None,
        group: label.into(),
        setting: Vec::new(),
        max_substep: 0.01,
        growth_bound: "global".into(),
        integration: "rk4".into(),
        unproved_pairs: None,
        build_shared_with: None,
        ..RowResult::default()
    }
}

/// A run of `steps` steps along a diagonal, alternating between the row's timesteps.
fn run(
    origin: RunOrigin,
    steps: usize,
    timesteps: &[f64],
    crossing_at: Option<usize>,
) -> RecordedRun {
    let at = |k: usize| vec![1.0 + 0.8 * k as f64, 1.0 + 0.6 * k as f64];
    let trajectory = (0..=steps)
        .map(|k| Step {
            state: at(k),
            input: if k < steps { vec![0.5] } else { Vec::new() },
            timestep: if k < steps {
                timesteps[k % timesteps.len()]
            } else {
                0.0
            },
            cost: k as f64,
            path: if k < steps {
                vec![at(k).iter().map(|v| v + 0.3).collect(), at(k + 1)]
            } else {
                Vec::new()
            },
            crossing: (crossing_at == Some(k)).then(|| at(k)),
        })
        .collect();
    RecordedRun {
        origin,
        index: 0,
        outcome: Outcome::Reached,
        bound: Some(20.0),
        cost: steps as f64,
        intersample: crossing_at.is_some(),
        trajectory,
    }
}

fn figure(kind: FigureKind, row: Option<&str>) -> FigureConfig {
    FigureConfig {
        kind,
        row: row.map(String::from),
        name: None,
        title: format!("test {}", kind.name()),
    }
}

/// Parses the SVG and counts elements by tag name.
fn count(svg: &str, tag: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).expect("the figure is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.tag_name().name() == tag)
        .count()
}

fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

fn value_grid() -> ValueGrid {
    let value = (0..80)
        .map(|k| {
            if k % 10 < 7 {
                f64::from(k % 10)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    ValueGrid {
        counts: [10, 8],
        lower: [0.0, 0.0],
        cell_size: [1.0, 1.0],
        value,
    }
}

#[test]
fn a_value_map_has_one_arrow_per_step_a_colour_bar_and_a_legend_entry_per_timestep() {
    let timesteps = [0.1, 0.3];
    let result = row("two", &timesteps, Some(12.0));
    let runs = [run(RunOrigin::Initial, 7, &timesteps, None)];
    let input = FigureInput {
        scene: scene(),
        rows: vec![FigureRow {
            result: &result,
            scene: scene(),
            runs: &runs,
            controller: Some(ControllerData {
                cells_per_timestep: vec![30, 10],
                value: Some(value_grid()),
            }),
        }],
        quick: true,
        tune: None,
    };
    let svg = render(&input, &figure(FigureKind::ValueMap, Some("two"))).unwrap();
    assert_eq!(count(&svg, "polygon"), 7, "one arrow head per step");
    // 64 colour-bar levels, 8 grid rows of at least two runs each, the outlines.
    assert!(count(&svg, "rect") >= 64 + 16, "{}", count(&svg, "rect"));
    let t = texts(&svg);
    assert!(t.iter().any(|s| s == "step with τ = 0.1 s"), "{t:?}");
    assert!(t.iter().any(|s| s == "step with τ = 0.3 s"));
    assert!(
        t.iter().any(|s| s.contains("(quick settings)")),
        "quick runs say so"
    );
    assert!(t.iter().any(|s| s == "x [m]") && t.iter().any(|s| s == "y [m]"));
}

#[test]
fn a_value_map_without_a_controller_is_refused_with_the_reason() {
    let result = row("none", &[0.1], None);
    let input = FigureInput {
        scene: scene(),
        rows: vec![FigureRow {
            result: &result,
            scene: scene(),
            runs: &[],
            controller: None,
        }],
        quick: false,
        tune: None,
    };
    let err = render(&input, &figure(FigureKind::ValueMap, Some("none"))).unwrap_err();
    assert!(matches!(err, FigureError::Nothing { .. }), "{err}");
    let err = render(&input, &figure(FigureKind::ValueMap, Some("other"))).unwrap_err();
    assert!(
        err.to_string().contains("`other` has not been run"),
        "{err}"
    );
}

#[test]
fn a_maze_draws_obstacles_arrows_crossings_and_failed_runs() {
    let timesteps = [0.2, 0.5, 0.8];
    let result = row("multi", &timesteps, Some(30.0));
    let mut failed = run(RunOrigin::FailedFromDomain, 4, &timesteps, None);
    failed.outcome = Outcome::Unpredicted;
    let runs = [run(RunOrigin::Initial, 9, &timesteps, Some(3)), failed];
    let input = FigureInput {
        scene: scene(),
        rows: vec![FigureRow {
            result: &result,
            scene: scene(),
            runs: &runs,
            controller: None,
        }],
        quick: false,
        tune: None,
    };
    let svg = render(&input, &figure(FigureKind::Maze, Some("multi"))).unwrap();
    assert_eq!(count(&svg, "polygon"), 9, "arrows on the run from I only");
    let t = texts(&svg);
    for tau in timesteps {
        assert!(
            t.iter().any(|s| *s == format!("step with τ = {tau} s")),
            "{t:?}"
        );
    }
    assert!(
        t.iter()
            .any(|s| s.contains("inside an obstacle between samples (1 steps)"))
    );
    assert!(t.iter().any(|s| s.contains("failed run from the domain")));
    assert!(t.iter().any(|s| s.contains("unpredicted transition")));
    // Initial state, the failed run's end, the legend dots, the crossing.
    assert!(count(&svg, "circle") >= 3);
}

fn range_rows() -> Vec<RowResult> {
    vec![
        row("0.1", &[0.1], None),
        row("0.2", &[0.2], Some(50.0)),
        row("0.3", &[0.3], Some(45.0)),
        row("0.4", &[0.4], None),
        row("0.1, 0.3", &[0.1, 0.3], Some(40.0)),
    ]
}

fn inputs(results: &[RowResult]) -> FigureInput<'_> {
    FigureInput {
        scene: scene(),
        rows: results
            .iter()
            .map(|r| FigureRow {
                result: r,
                scene: scene(),
                runs: &[],
                controller: None,
            })
            .collect(),
        quick: false,
        tune: None,
    }
}

#[test]
fn the_timestep_range_plots_every_single_timestep_and_marks_the_infeasible_ones() {
    let results = range_rows();
    let svg = render(&inputs(&results), &figure(FigureKind::TimestepRange, None)).unwrap();
    // Domain panel: 4 dots; guarantee panel: 2 feasible dots; the legend has no dots.
    assert_eq!(count(&svg, "circle"), 6);
    let t = texts(&svg);
    assert!(t.iter().any(|s| s.contains("infeasible")));
    assert!(
        t.iter()
            .any(|s| s.starts_with("0.1, 0.3 (4 inputs, 8 actions)")),
        "{t:?}"
    );
    assert!(t.iter().any(|s| s == "timestep τ [s]"));
}

#[test]
fn the_stutter_figure_has_a_point_per_timestep_of_every_row() {
    let results = range_rows();
    let svg = render(&inputs(&results), &figure(FigureKind::Stutter, None)).unwrap();
    // 4 single rows + 2 timesteps of the multi row, in both panels, and one legend dot.
    assert_eq!(count(&svg, "circle"), 2 * 6 + 1);
    assert!(
        texts(&svg)
            .iter()
            .any(|s| s == "pairs with a self-loop [%]")
    );
}

#[test]
fn the_sweep_plots_claims_misses_and_failures_against_n_for_each_seed() {
    let mut results = Vec::new();
    for seed in [1, 2] {
        for (k, n) in [1u32, 10, 100].into_iter().enumerate() {
            let mut r = row(
                &format!("N = {n}, seed {seed}"),
                &[0.3],
                Some(10.0 + k as f64),
            );
            let audit = SampledAudit {
                validated_pairs: 1000,
                validated_pairs_missed: 500 / (k as u64 + 1),
                miss_share_interval: (0.1, 0.6),
                pac: Some(PacCertificate {
                    confidence: 0.95,
                    steps: 20,
                    pairs: 100,
                    samples: 100_000,
                    misses: 10,
                    violation_upper: 0.5 / (k as f64 + 1.0),
                    first_step_pairs: 0,
                    first_step_samples: 0,
                    first_step_misses: 0,
                    observed: 0.1 / (k as f64 + 1.0),
                }),
                ..SampledAudit::default()
            };
            r.method = "sampled".into();
            r.sampled = Some(SampledSummary {
                samples: n,
                seed,
                policy: "conservative".into(),
                corners: false,
                validation_samples_per_pair: 100,
                crossed_samples: 0,
                audit,
                gb_build_s: 0.0,
                gb_transitions: 0,
                gb_guarantee: None,
                audit_s: 0.0,
            });
            results.push(r);
        }
    }
    let svg = render(&inputs(&results), &figure(FigureKind::Sweep, None)).unwrap();
    // Seed 1 has dots (claims, misses, failures from the domain and from I, the bound from
    // I: 3 points each), seed 2 crosses; no row has a bound over the domain.
    assert_eq!(count(&svg, "circle"), 15);
    // One band per quantity with an interval (misses, both failures) for seed 1.
    assert_eq!(count(&svg, "polygon"), 3);
    let t = texts(&svg);
    assert!(
        t.iter().any(|s| s.contains("certified bound: none")),
        "{t:?}"
    );
    assert!(t.iter().any(|s| s == "samples per (cell, input) N"));
    assert!(
        t.iter()
            .any(|s| s.contains("probabilistic bound on leaving")),
        "{t:?}"
    );
}

#[test]
fn the_timestep_usage_has_two_bars_per_timestep_with_its_label() {
    let timesteps = [0.1, 0.2, 0.3];
    let result = row("three", &timesteps, Some(9.0));
    let input = FigureInput {
        scene: scene(),
        rows: vec![FigureRow {
            result: &result,
            scene: scene(),
            runs: &[],
            controller: Some(ControllerData {
                cells_per_timestep: vec![5, 3, 2],
                value: None,
            }),
        }],
        quick: false,
        tune: None,
    };
    let svg = render(&input, &figure(FigureKind::TimestepUsage, Some("three"))).unwrap();
    // The background, two bars per timestep, two legend patches.
    assert_eq!(count(&svg, "rect"), 1 + 2 * 3 + 2);
    let t = texts(&svg);
    for tau in ["0.1", "0.2", "0.3"] {
        assert!(t.iter().any(|s| s == tau), "{t:?}");
    }
    assert!(t.iter().any(|s| s.contains("(10 cells)")));
    // 100 runs from I and 100 from the domain, 1 + 2 + 3 steps in each batch.
    assert!(
        t.iter()
            .any(|s| s.contains("steps of 200 closed-loop runs (12 steps)"))
    );
}

#[test]
fn a_sensitivity_figure_has_one_column_per_group_with_its_infeasible_count() {
    let mut results = Vec::new();
    for (k, guarantee) in [Some(50.0), None, Some(60.0), None].into_iter().enumerate() {
        let mut r = row(&format!("single {k}"), &[0.2], guarantee);
        r.group = "0.2 x 49".into();
        r.between_samples = if k % 2 == 0 { "ignore" } else { "avoid" }.into();
        results.push(r);
    }
    for (k, guarantee) in [None, None, Some(40.0)].into_iter().enumerate() {
        let mut r = row(&format!("temporal {k}"), &[0.2, 0.5], guarantee);
        r.group = "{0.2, 0.5} x 16".into();
        results.push(r);
    }
    let svg = render(&inputs(&results), &figure(FigureKind::Sensitivity, None)).unwrap();
    let t = texts(&svg);
    for words in [
        "0.2 x 49",
        "infeasible: 2 of 4",
        "{0.2, 0.5} x 16",
        "infeasible: 2 of 3",
    ] {
        assert!(t.iter().any(|s| s == words), "`{words}` missing from {t:?}");
    }
    // One dot per feasible row and the two legend dots.
    assert_eq!(count(&svg, "circle"), 3 + 2);
}
