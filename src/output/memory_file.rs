//! The memory of a temporal-logic controller, beside its table: the formula's regions and
//! automaton and the sets of automaton states the memory takes (in the header), what each
//! cell reads of the regions (`<stem>.letters.csv`), and the action at each cell and set
//! (`<stem>.memory.csv`). The table of the controller itself holds each cell's action at the
//! start of a run; a run that goes on reads the memory's.

use super::controller_file::{BoxJson, ControllerFileError, action_of, conditions_of, to_box};
use crate::abstraction::ActionSet;
use crate::grid::Grid;
use crate::ltl::{CellLetters, Dfa, LtlSpec, Region};
use crate::plan::schema::SystemConfig;
use crate::synthesis::Solution;
use crate::synthesis::product::{Knowledge, MemoryController};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// A named region as the header writes it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LabelJson {
    pub name: String,
    pub boxes: Vec<BoxJson>,
}

/// The formula's automaton: `next[q][letter]`, letter bit `k` set when label `k` holds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AutomatonJson {
    pub initial: usize,
    pub accepting: Vec<bool>,
    pub next: Vec<Vec<usize>>,
}

/// What the header says of a temporal-logic controller's memory.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MemoryHeader {
    pub formula: String,
    pub labels: Vec<LabelJson>,
    /// The labels under `G !`: regions a run must never be in.
    pub avoided: Vec<String>,
    pub automaton: AutomatonJson,
    /// The sets of automaton states the memory takes, by index; the first is the initial
    /// state alone, the memory before any cell is read.
    pub sets: Vec<Vec<usize>>,
    /// `cell,must,may`: the labels a cell surely reads and those it may read (bit masks),
    /// for every cell that reads one.
    pub letters_table: String,
    /// `cell,set,value,<inputs>,timestep`: the action and worst-case cost to acceptance at
    /// each cell and set that has one.
    pub memory_table: String,
}

/// Writes the memory's two tables in `dir` and returns what the header says of it.
pub fn write_memory<const N: usize, const M: usize>(
    dir: &Path,
    stem: &str,
    ltl: &LtlSpec<N>,
    memory: &MemoryController,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
) -> std::io::Result<MemoryHeader> {
    let letters_table = format!("{stem}.letters.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join(&letters_table))?);
    writeln!(f, "cell,must,may")?;
    for (c, l) in memory.letters.iter().enumerate() {
        if l.must | l.may != 0 {
            writeln!(f, "{c},{},{}", l.must, l.may)?;
        }
    }
    f.into_inner()?.sync_all()?;
    let memory_table = format!("{stem}.memory.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join(&memory_table))?);
    let inputs: Vec<String> = (0..M).map(|i| format!("input_{i}")).collect();
    writeln!(f, "cell,set,value,{},timestep", inputs.join(","))?;
    for cell in grid.cells() {
        for set in 0..memory.sets.len() {
            if let Some(a) = memory.action(cell, set) {
                let u: Vec<String> = actions.input(a).iter().map(|x| format!("{x}")).collect();
                writeln!(
                    f,
                    "{},{set},{},{},{}",
                    cell.0,
                    memory.value(cell, set),
                    u.join(","),
                    actions.timestep(a)
                )?;
            }
        }
    }
    f.into_inner()?.sync_all()?;
    let dfa = &ltl.dfa;
    Ok(MemoryHeader {
        formula: ltl.formula.clone(),
        labels: ltl
            .regions
            .iter()
            .map(|r| LabelJson {
                name: r.name.clone(),
                boxes: r
                    .boxes
                    .iter()
                    .zip(&r.conditions)
                    .map(|(b, c)| BoxJson::with(&b.into(), c))
                    .collect(),
            })
            .collect(),
        avoided: ltl.avoided_regions().map(|r| r.name.clone()).collect(),
        automaton: AutomatonJson {
            initial: dfa.initial,
            accepting: dfa.accepting.clone(),
            next: dfa.table(),
        },
        sets: memory
            .sets
            .iter()
            .map(|&s| (0..dfa.states()).filter(|q| s & (1 << q) != 0).collect())
            .collect(),
        letters_table,
        memory_table,
    })
}

/// Reads a temporal-logic controller's memory back: its formula and regions, and the
/// controller with memory on `grid` and `actions`.
pub fn load_memory<const N: usize, const M: usize>(
    path: &Path,
    header: &MemoryHeader,
    system: &SystemConfig,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
) -> Result<(LtlSpec<N>, MemoryController), ControllerFileError> {
    let bad = |message: String| ControllerFileError::Header {
        path: path.to_path_buf(),
        message,
    };
    let mut regions = Vec::new();
    for label in &header.labels {
        let what = format!("labels.{}", label.name);
        let mut region = Region {
            name: label.name.clone(),
            boxes: Vec::new(),
            conditions: Vec::new(),
        };
        for b in &label.boxes {
            region.boxes.push(to_box::<N>(path, &what, b)?);
            region
                .conditions
                .push(conditions_of(path, system, &what, b)?);
        }
        regions.push(region);
    }
    let a = &header.automaton;
    let dfa = Dfa::from_table(regions.len(), a.initial, a.accepting.clone(), &a.next)
        .map_err(|e| bad(format!("automaton: {e}")))?;
    let mut avoided = 0;
    for name in &header.avoided {
        let k = regions
            .iter()
            .position(|r| r.name == *name)
            .ok_or_else(|| bad(format!("avoided: `{name}` is not a label")))?;
        avoided |= 1 << k;
    }
    let mut sets: Vec<Knowledge> = Vec::new();
    for (k, states) in header.sets.iter().enumerate() {
        let mut set: Knowledge = 0;
        for &q in states {
            if q >= dfa.states() {
                return Err(bad(format!(
                    "sets[{k}]: state {q} is not an automaton state"
                )));
            }
            set |= 1 << q;
        }
        sets.push(set);
    }
    let cells = grid.num_cells();
    let mut letters = vec![CellLetters::default(); cells];
    let all: u32 = (1u32 << regions.len()) - 1;
    read_table(path, &header.letters_table, 3, |fields| {
        let cell = cell_of(fields[0], cells)?;
        let mask = |i: usize| -> Result<u32, String> {
            let m: u32 = fields[i]
                .parse()
                .map_err(|e| format!("field {}: {e}", i + 1))?;
            if m & !all != 0 {
                return Err(format!(
                    "field {}: {m} names a label that does not exist",
                    i + 1
                ));
            }
            Ok(m)
        };
        letters[cell] = CellLetters {
            must: mask(1)?,
            may: mask(2)?,
        };
        Ok(())
    })?;
    let n_sets = sets.len();
    let mut product = Solution {
        value: vec![f64::INFINITY; cells * n_sets],
        controller: vec![None; cells * n_sets],
    };
    read_table(path, &header.memory_table, 3 + M + 1, |fields| {
        let cell = cell_of(fields[0], cells)?;
        let set: usize = fields[1].parse().map_err(|e| format!("set: {e}"))?;
        if set >= n_sets {
            return Err(format!("set {set} is not one of the header's {n_sets}"));
        }
        let num = |i: usize| -> Result<f64, String> {
            fields[i]
                .parse()
                .map_err(|e| format!("field {}: {e}", i + 1))
        };
        let input: Vec<f64> = (0..M).map(|i| num(3 + i)).collect::<Result<_, _>>()?;
        let tau = num(3 + M)?;
        let action = action_of(actions, &input, tau)?;
        let p = cell * n_sets + set;
        product.controller[p] = Some(action);
        product.value[p] = num(2)?;
        Ok(())
    })?;
    let memory = MemoryController::from_parts(&dfa, sets, letters, product)
        .map_err(|e| bad(format!("memory: {e}")))?;
    let spec = LtlSpec {
        formula: header.formula.clone(),
        dfa,
        regions,
        avoided,
    };
    Ok((spec, memory))
}

fn cell_of(field: &str, cells: usize) -> Result<usize, String> {
    let cell: usize = field.parse().map_err(|e| format!("cell id: {e}"))?;
    if cell >= cells {
        return Err(format!("cell {cell} is outside the grid"));
    }
    Ok(cell)
}

/// Calls `row` on each line after the header of the table `name` beside `path`, with its
/// `width` fields; an error names the table and the line.
fn read_table(
    path: &Path,
    name: &str,
    width: usize,
    mut row: impl FnMut(&[&str]) -> Result<(), String>,
) -> Result<(), ControllerFileError> {
    let table = path.with_file_name(name);
    let text = std::fs::read_to_string(&table).map_err(|error| ControllerFileError::Io {
        path: table.clone(),
        error,
    })?;
    for (k, line) in text.lines().enumerate().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let result = if fields.len() == width {
            row(&fields)
        } else {
            Err(format!("expected {width} fields, found {}", fields.len()))
        };
        result.map_err(|message| ControllerFileError::Table {
            path: table.clone(),
            line: k + 1,
            message,
        })?;
    }
    Ok(())
}
