//! A controller as SCOTS v0.2 writes its `StaticController` (`.scs`), so that SCOTS's own
//! readers (its C++ `read_from_file` and MATLAB `StaticController.m`) load it: the state
//! grid, the input grid, then the winning domain with one input id per state.
//!
//! SCOTS's `UniformGrid` puts its points at integer multiples of `eta` and numbers them with
//! dimension 0 varying fastest, as tempo numbers its cells; a grid whose cell centres are not
//! at multiples of the cell size cannot be written without moving every point, and is
//! refused. With several timesteps the input grid gets one more dimension, the index of the
//! timestep in the JSON header's `timesteps` (step 1, from 0): SCOTS has no timesteps.

use crate::abstraction::ActionSet;
use crate::grid::{CellId, Grid};
use crate::synthesis::Solution;
use std::fmt::Write as _;
use std::path::Path;

/// Why a controller cannot be written in SCOTS's format.
#[derive(Debug, thiserror::Error)]
pub enum ScotsExportError {
    #[error(
        "state dimension {dim}: the cell centres start at {first}, not at a multiple of the \
         cell size {eta}, and SCOTS's grid points are multiples of eta"
    )]
    StateGrid { dim: usize, first: f64, eta: f64 },
    #[error(
        "state dimension {dim} is periodic, and SCOTS's grid has no wrapping dimension: a \
         state past its end would be read as outside the grid"
    )]
    Periodic { dim: usize },
    #[error("input dimension {dim}: {why}, and SCOTS's input grid is uniform at multiples of eta")]
    InputGrid { dim: usize, why: String },
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}

/// One dimension of a SCOTS `UniformGrid`: its step and first and last points.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    eta: f64,
    first: f64,
    last: f64,
}

/// How close (in steps) a point must be to a multiple of its step.
const ALIGNED: f64 = 1e-6;

fn aligned(x: f64, eta: f64) -> bool {
    let k = x / eta;
    (k - k.round()).abs() <= ALIGNED
}

fn state_axes<const N: usize>(grid: &Grid<N>) -> Result<Vec<Axis>, ScotsExportError> {
    if let Some(dim) = (0..N).find(|&d| grid.periods().is_periodic(d)) {
        return Err(ScotsExportError::Periodic { dim: dim + 1 });
    }
    let first = grid.centre(CellId(0));
    let last = grid.centre(CellId(grid.num_cells() as u32 - 1));
    (0..N)
        .map(|dim| {
            let eta = grid.cell_size()[dim];
            if !aligned(first[dim], eta) {
                return Err(ScotsExportError::StateGrid {
                    dim: dim + 1,
                    first: first[dim],
                    eta,
                });
            }
            Ok(Axis {
                eta,
                first: first[dim],
                last: last[dim],
            })
        })
        .collect()
}

/// The input grid's axes and, per tempo input, its SCOTS input id (without the timestep).
fn input_axes<const M: usize>(
    actions: &ActionSet<M>,
) -> Result<(Vec<Axis>, Vec<u64>), ScotsExportError> {
    let inputs = actions.inputs();
    let mut axes = Vec::with_capacity(M);
    let mut values_per_dim: Vec<Vec<f64>> = Vec::with_capacity(M);
    for dim in 0..M {
        let bad = |why: String| ScotsExportError::InputGrid { dim: dim + 1, why };
        let mut values: Vec<f64> = inputs.iter().map(|u| u[dim]).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        let (lo, hi) = (values[0], values[values.len() - 1]);
        let eta = if values.len() > 1 {
            (hi - lo) / (values.len() - 1) as f64
        } else if lo != 0.0 {
            lo.abs()
        } else {
            1.0
        };
        for (k, v) in values.iter().enumerate() {
            if ((v - lo) / eta - k as f64).abs() > ALIGNED {
                return Err(bad(format!("the values are not evenly spaced ({v})")));
            }
        }
        if !aligned(lo, eta) {
            return Err(bad(format!(
                "the first value {lo} is not a multiple of the step {eta}"
            )));
        }
        axes.push(Axis {
            eta,
            first: lo,
            last: hi,
        });
        values_per_dim.push(values);
    }
    let total: usize = values_per_dim.iter().map(Vec::len).product();
    if total != inputs.len() {
        return Err(ScotsExportError::InputGrid {
            dim: 1,
            why: format!(
                "the {} inputs are not the whole product of their axes ({total} points)",
                inputs.len()
            ),
        });
    }
    let ids = inputs
        .iter()
        .map(|u| {
            let mut id = 0u64;
            let mut stride = 1u64;
            for (dim, values) in values_per_dim.iter().enumerate() {
                let k = values
                    .iter()
                    .position(|&v| v == u[dim])
                    .expect("a value of its own axis");
                id += k as u64 * stride;
                stride *= values.len() as u64;
            }
            id
        })
        .collect();
    Ok((axes, ids))
}

/// `#MEMBER`, `#VECTOR` blocks of one `UniformGrid`, as SCOTS's `FileWriter` writes them
/// (vectors at 17 significant digits, C++'s `max_digits10`).
fn write_grid(out: &mut String, name: &str, axes: &[Axis]) {
    let vector = |out: &mut String, key: &str, values: Vec<f64>| {
        let _ = writeln!(out, "#VECTOR:{key}\n#BEGIN:{}", values.len());
        for v in values {
            let _ = writeln!(out, "{}", cpp_double(v));
        }
        out.push_str("#END\n");
    };
    let _ = writeln!(
        out,
        "#SCOTS:{name}\n#TYPE:UNIFORMGRID\n#MEMBER:DIM\n{}",
        axes.len()
    );
    vector(out, "ETA", axes.iter().map(|a| a.eta).collect());
    vector(out, "LOWER_LEFT", axes.iter().map(|a| a.first).collect());
    vector(out, "UPPER_RIGHT", axes.iter().map(|a| a.last).collect());
}

/// A double in a form C++'s `operator>>` reads back to the same number (Rust's shortest
/// round-trip decimal, where SCOTS writes 17 significant digits).
fn cpp_double(v: f64) -> String {
    format!("{v}")
}

/// Writes the controller's domain as a SCOTS v0.2 `StaticController` file at `path`.
pub fn write_scots_controller<const N: usize, const M: usize>(
    path: &Path,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    solution: &Solution,
) -> Result<(), ScotsExportError> {
    let states = state_axes(grid)?;
    let (mut inputs, input_ids) = input_axes(actions)?;
    let timesteps = actions.timesteps().len();
    let inputs_per_timestep: u64 = input_ids.len() as u64;
    if timesteps > 1 {
        inputs.push(Axis {
            eta: 1.0,
            first: 0.0,
            last: (timesteps - 1) as f64,
        });
    }
    let mut out = String::from("#SCOTS:v0.2\n#TYPE:STATICCONTROLLER\n");
    if timesteps > 1 {
        let _ = writeln!(
            out,
            "#SCOTS:tempo: input dimension {} is the index of the timestep in {:?} s",
            M + 1,
            actions.timesteps()
        );
    }
    write_grid(&mut out, "STATE_SPACE", &states);
    write_grid(&mut out, "INPUT_SPACE", &inputs);
    let _ = writeln!(
        out,
        "#TYPE:WINNINGDOMAIN\n#SCOTS:i (state) j_0 ... j_n (valid inputs)\n#MATRIX:DATA\n\
         #BEGIN:{} 1",
        grid.num_cells()
    );
    for cell in grid.cells() {
        if let Some(action) = solution.action(cell) {
            // The input's own id, the timestep's index as the slowest dimension.
            let (input, timestep) = actions.split(action);
            let id = input_ids[input] + timestep as u64 * inputs_per_timestep;
            let _ = writeln!(out, "{} {id}", cell.0);
        }
    }
    out.push_str("#END\n");
    crate::atomic_file::write_atomic(path, |f| f.write_all(out.as_bytes())).map_err(|source| {
        ScotsExportError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}
