//! `tempo check`: the plan of a run, asked alone. Files are read, checked and expanded as
//! `run` does (the same calls, so the same errors), then every row is printed with its
//! settings, estimates and shard; nothing runs.

use anyhow::Result;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use tempo::display::{count, significant};
use tempo::output::console::align_columns;
use tempo::plan::estimate::{RowSummary, experiment_summary, work_units_of};
use tempo::plan::shards::{Shard, assign};
use tempo::plan::{Experiment, Override, validate};

/// `writeln!` into a `String`, which cannot fail.
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {
        writeln!($out, $($arg)*).expect("writing to a String")
    };
}

pub fn check(
    files: &[PathBuf],
    quick: bool,
    overrides: &[Override],
    shards: Option<u32>,
    force: bool,
) -> Result<()> {
    let mut experiments = Vec::new();
    for file in files {
        let exp = Experiment::load_with(file, overrides)?;
        validate(&exp, quick, force)?;
        experiments.push(exp);
    }
    let (summaries, flow_checks): (Vec<Vec<RowSummary>>, Vec<Option<String>>) = experiments
        .iter()
        .map(|exp| experiment_summary(exp, quick))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    // shard_of[e][r]: the shard that runs row r of experiment e; the last entry is the
    // shard of the timestep search (and its tuned row) where there is one. The same
    // assignment every shard of a run computes.
    let shard_of: Option<Vec<Vec<u32>>> = match shards {
        Some(count) => {
            Shard::new(1, count)?; // a count a run would accept
            let units = work_units_of(&experiments, &summaries);
            let mut owner: Vec<Vec<u32>> = experiments
                .iter()
                .map(|e| vec![0; e.config.rows.len() + 1])
                .collect();
            for (unit, index) in units.iter().zip(assign(&units, count)) {
                for &r in &unit.rows {
                    owner[unit.experiment][r] = index;
                }
                if unit.tune {
                    *owner[unit.experiment]
                        .last_mut()
                        .expect("one slot for the search") = index;
                }
            }
            Some(owner)
        }
        None => None,
    };
    let mut out = String::new();
    let mut total_rows = 0;
    for (e, (exp, rows)) in experiments.iter().zip(&summaries).enumerate() {
        total_rows += rows.len();
        outln!(
            out,
            "{}: {} ({}){}, {}",
            exp.name,
            exp.config.title,
            exp.file.display(),
            if quick { ", quick settings" } else { "" },
            count(rows.len(), "row")
        );
        let shard_cell = |r: usize| {
            shard_of
                .as_ref()
                .map(|owner| format!("{}/{}", owner[e][r], shards.unwrap_or(1)))
        };
        let mut header: Vec<String> = [
            "row",
            "label",
            "method",
            "timesteps",
            "inputs",
            "actions",
            "cells",
            "cell size",
            "between",
            "pass",
            "bound",
            "substep",
            "memory",
            "est. s",
            "build/synth/check/MC s",
        ]
        .map(String::from)
        .to_vec();
        if shard_of.is_some() {
            header.push("shard".into());
        }
        header.push("setting".into());
        let body: Vec<Vec<String>> = rows
            .iter()
            .enumerate()
            .map(|(r, row)| {
                let mut cells = row_cells(r, row);
                let setting = cells.pop().expect("the setting cell");
                cells.extend(shard_cell(r));
                cells.push(setting);
                cells
            })
            .collect();
        let left: Vec<bool> = header
            .iter()
            .map(|h| matches!(h.as_str(), "label" | "method" | "setting"))
            .collect();
        out += &align_columns(&header, &body, &left);
        if let Some(flow) = &flow_checks[e] {
            outln!(out, "{flow}");
        }
        // The labels are the file's: one line for its rows.
        if let Some((row, line)) = rows
            .first()
            .and_then(|r| Some((r, r.kind_cells.summary()?)))
        {
            outln!(out, "row 1 `{}`: {line}", row.label);
        }
        for (r, row) in rows.iter().enumerate() {
            for w in row.warnings() {
                outln!(out, "warning: row {} `{}`: {w}", r + 1, row.label);
            }
        }
        if let Some(t) = &exp.config.tune {
            outln!(
                out,
                "+ the tuned row: the best set of a {} search over {:?} s within {} actions \
                 on row `{}`, known once the search has run{}",
                t.search.name(),
                t.candidates,
                t.budget,
                t.row,
                shard_cell(exp.config.rows.len())
                    .map_or(String::new(), |s| format!(" (shard {s}, with the search)"))
            );
        }
        if let (Some(owner), Some(count)) = (&shard_of, shards) {
            for index in 1..=count {
                let mine: Vec<usize> = (0..rows.len()).filter(|&r| owner[e][r] == index).collect();
                if !mine.is_empty() {
                    outln!(out, "shard {index}/{count}: rows {}", ranges(&mine));
                }
            }
        }
        outln!(out,);
    }
    outln!(
        out,
        "{}, {} checked; nothing was run",
        count(experiments.len(), "experiment"),
        count(total_rows, "row")
    );
    // A reader that stops early (`| head`) is no error.
    match std::io::stdout().lock().write_all(out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// The cells of a row, its sweep setting last.
fn row_cells(r: usize, row: &RowSummary) -> Vec<String> {
    // 12 significant digits: a cell of 9.6 / 96 reads 0.1, not 0.10000000000000002.
    let list = |v: &[f64]| {
        v.iter()
            .map(|&x| significant(x, 12))
            .collect::<Vec<_>>()
            .join(", ")
    };
    vec![
        format!("{}", r + 1),
        row.label.clone(),
        row.method.clone(),
        list(&row.timesteps),
        row.inputs.to_string(),
        row.actions.to_string(),
        row.cells.to_string(),
        list(&row.cell_size),
        row.between_samples.to_string(),
        // A run builds this row in one pass with its twin (unless --build-rows-apart).
        row.shares_build_with
            .map_or("own".to_string(), |twin| format!("with {}", twin + 1)),
        row.growth_bound.to_string(),
        format!("{}", row.max_substep),
        format!("{:.1} MiB", row.bytes as f64 / 1048576.0),
        seconds(row.seconds.total()),
        [
            row.seconds.build,
            row.seconds.synthesis,
            row.seconds.check,
            row.seconds.monte_carlo,
        ]
        .map(seconds)
        .join("/"),
        row.setting
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join("; "),
    ]
}

/// Estimated seconds, to two significant digits: an estimate claims no more.
fn seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{s:.1}")
    } else {
        significant(s, 2)
    }
}

/// 0-based row indices as 1-based ranges: `1-3, 5`.
fn ranges(rows: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < rows.len() {
        let mut j = i;
        while j + 1 < rows.len() && rows[j + 1] == rows[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            format!("{}", rows[i] + 1)
        } else {
            format!("{}-{}", rows[i] + 1, rows[j] + 1)
        });
        i = j + 1;
    }
    parts.join(", ")
}
