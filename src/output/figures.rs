//! The figures of an experiment, drawn from the finished rows and their controller files.

use super::controller_file::load_controller;
use super::error::OutputError;
use super::finished::{FinishedRow, load_finished};
use super::results::ExperimentOutput;
use super::tune::read_tune;
use crate::figures::{
    ControllerData, DrawnFigure, FigureConfig, FigureInput, FigureKind, FigureRow, Rect, Scene,
    ValueGrid, draw_all,
};
use crate::geometry::Hyperbox;
use crate::ltl::LtlSpec;
use crate::plan::schema::CostConfig;
use crate::plan::{Experiment, Problem, SystemTask, with_system};
use crate::row_result::RowResult;
use crate::spec::ReachAvoid;
use crate::system::ControlSystem;
use std::path::Path;

/// Redraws an experiment's figures from the rows a previous run left in `rows.jsonl` and
/// its controller files (under `out_dir`), without running anything.
pub fn redraw_figures(
    exp: &Experiment,
    out_dir: &Path,
    quick: bool,
) -> Result<ExperimentOutput, OutputError> {
    struct Redraw<'a> {
        exp: &'a Experiment,
        dir: &'a Path,
        finished: &'a [FinishedRow],
        quick: bool,
    }
    impl SystemTask for Redraw<'_> {
        type Output = Result<Vec<DrawnFigure>, OutputError>;
        fn run<S, const N: usize, const M: usize>(self, _: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.exp, self.quick)?;
            draw_figures(self.exp, &problem, self.dir, self.finished, self.quick)
        }
    }
    let dir = out_dir.join(&exp.name);
    let jsonl = dir.join("rows.jsonl");
    if !jsonl.exists() {
        return Err(OutputError::NotRun { path: jsonl });
    }
    let finished = load_finished(&jsonl)?;
    let figures = with_system(
        &exp.config.system,
        Redraw {
            exp,
            dir: &dir,
            finished: &finished,
            quick,
        },
    )?;
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune: exp.config.tune.as_ref().and_then(|_| read_tune(&dir)),
    })
}

/// The plane (state dimensions 0 and 1) of a box.
fn plane<const N: usize>(b: &Hyperbox<N>) -> Rect {
    Rect {
        lower: [b.lower[0], b.lower[N.min(2) - 1]],
        upper: [b.upper[0], b.upper[N.min(2) - 1]],
    }
}

/// What the figures need of a state box and specification: the sets in the plane, axis
/// names, the cost unit.
fn scene<const N: usize>(
    exp: &Experiment,
    domain: &Hyperbox<N>,
    spec: &ReachAvoid<N>,
    ltl: Option<&LtlSpec<N>>,
    periodic: &[bool; N],
) -> Scene {
    let (axes, effort_unit) = exp.config.system.plane_axes();
    let cost = match exp.config.cost {
        CostConfig::Effort { .. } => format!("effort Σ u²τ [{effort_unit}]"),
        CostConfig::Time {} => "time [s]".to_string(),
    };
    Scene {
        domain: plane(domain),
        initial: plane(&spec.initial),
        targets: spec.targets.iter().map(plane).collect(),
        obstacles: spec.obstacles.iter().map(plane).collect(),
        regions: ltl.map_or_else(Vec::new, |l| {
            l.regions
                .iter()
                .map(|r| (r.name.clone(), r.boxes.iter().map(plane).collect()))
                .collect()
        }),
        axes,
        cost,
        // The period of each plane axis whose state wraps.
        periods: std::array::from_fn(|k| {
            (k < N && periodic[k]).then(|| domain.upper[k] - domain.lower[k])
        }),
    }
}

/// Reads back what a row's controller file says for the figures; `None` when the row has
/// no controller or its file is gone (then the figures that need it say so).
fn controller_data<const N: usize, const M: usize>(
    dir: &Path,
    result: &RowResult,
) -> Option<ControllerData> {
    let file = result.controller_file.as_ref()?;
    let loaded = load_controller::<N, M>(&dir.join(file)).ok()?;
    let mut cells_per_timestep = vec![0u64; loaded.actions.timesteps().len()];
    for a in loaded.controller.iter().flatten() {
        cells_per_timestep[loaded.actions.split(*a).1] += 1;
    }
    let value = (N == 2).then(|| {
        let counts = loaded.grid.counts();
        let lower = loaded.grid.domain().lower;
        let size = loaded.grid.cell_size();
        ValueGrid {
            counts: [counts[0] as usize, counts[N - 1] as usize],
            lower: [lower[0], lower[N - 1]],
            cell_size: [size[0], size[N - 1]],
            value: loaded.value.clone(),
        }
    });
    Some(ControllerData {
        cells_per_timestep,
        value,
    })
}

/// Draws the figures the experiment file declares from its finished rows (in `dir`).
pub fn draw_figures<const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &Problem<N, M>,
    dir: &Path,
    finished: &[FinishedRow],
    quick: bool,
) -> Result<Vec<DrawnFigure>, OutputError> {
    // Every infeasible row gets the figure of its uncovered initial cells, asked for or not.
    let mut figures = exp.config.figures.clone();
    for f in finished
        .iter()
        .filter(|f| !f.result.uncovered_initial.is_empty())
    {
        let label = &f.result.row;
        let declared = figures.iter().any(|d| {
            d.kind == FigureKind::UncoveredInitial && d.row.as_deref() == Some(label.as_str())
        });
        let index = problem.rows.iter().position(|p| &p.label == label);
        if let (false, Some(index)) = (declared, index) {
            figures.push(FigureConfig {
                kind: FigureKind::UncoveredInitial,
                row: Some(label.clone()),
                name: Some(format!("uncovered_row{:02}", index + 1)),
                title: format!("Initial cells without a value: {label}"),
            });
        }
    }
    remove_stale_uncovered(dir, &figures);
    if figures.is_empty() {
        return Ok(Vec::new());
    }
    // Controller files are read only for the rows a figure reads them of: a sweep of 17
    // rows draws from rows.jsonl alone.
    let reads_controller = |label: &str| {
        exp.config
            .figures
            .iter()
            .any(|f| f.kind.reads_controller() && f.row.as_deref() == Some(label))
    };
    // The regions are the file's, the same in every row.
    let file_ltl = problem.rows.first().and_then(|r| r.ltl.as_deref());
    let row_scene = |label: &str| match problem.rows.iter().find(|p| p.label == label) {
        Some(plan) => scene(
            exp,
            &plan.domain,
            &plan.spec,
            plan.ltl.as_deref(),
            &plan.periodic,
        ),
        None => scene(
            exp,
            &problem.domain,
            &problem.spec,
            file_ltl,
            &problem.periodic,
        ),
    };
    let input = FigureInput {
        scene: scene(
            exp,
            &problem.domain,
            &problem.spec,
            file_ltl,
            &problem.periodic,
        ),
        rows: finished
            .iter()
            .map(|f| FigureRow {
                result: &f.result,
                scene: row_scene(&f.result.row),
                runs: &f.runs,
                controller: reads_controller(&f.result.row)
                    .then(|| controller_data::<N, M>(dir, &f.result))
                    .flatten(),
            })
            .collect(),
        quick,
        tune: read_tune(dir),
    };
    draw_all(&input, &figures, dir).map_err(|e| OutputError::Figure {
        experiment: exp.name.clone(),
        source: e,
    })
}

/// Removes the `uncovered_rowNN.svg` of rows that are no longer infeasible, so that the
/// folder shows no uncovered cells a run did not find.
fn remove_stale_uncovered(dir: &Path, figures: &[FigureConfig]) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".svg") else {
            continue;
        };
        let automatic = stem
            .strip_prefix("uncovered_row")
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        if automatic && !figures.iter().any(|f| f.stem() == stem) {
            // A file that cannot be removed is only stale, not wrong: no error.
            let _ = std::fs::remove_file(entry.path());
        }
    }
}
