//! Splitting a run over the tasks of a job array (`--shard I/N`) and putting it back
//! together (`--merge`). The rows of every experiment of a run are independent: each shard
//! runs a deterministic share of them, balanced by estimated cost, and leaves them as a
//! fragment beside the experiment's results; the merge checks that every shard is there,
//! once, with the settings of the experiment file, and writes the results as one process
//! would have.
//!
//! Layout, under `<out>/<experiment>/shards/`: `shard-I-of-N.jsonl` (the finished rows,
//! in the format of `rows.jsonl`) and `shard-I-of-N.json` (the shard's record: which rows
//! it was given, whether it finished, and its provenance). Every shard writes a record for
//! every experiment of the run, also when it was given none of its rows, so a missing
//! shard is seen.

use super::finished::{FinishedRow, load_finished};
use super::provenance::Provenance;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Shard `index` of `count`, counted from 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    pub fn new(index: u32, count: u32) -> Result<Shard, ShardError> {
        if count == 0 || index == 0 || index > count {
            return Err(ShardError::OutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }

    /// `I/N`, or `slurm`: the task of a SLURM job array, from `SLURM_ARRAY_TASK_ID`,
    /// `SLURM_ARRAY_TASK_MIN` and `SLURM_ARRAY_TASK_COUNT` (read through `env`).
    pub fn parse(text: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        if text == "slurm" {
            return Shard::from_slurm(env);
        }
        let bad = || ShardError::Syntax(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        Shard::new(
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        )
    }

    fn from_slurm(env: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        let var = |name: &'static str| -> Result<u32, ShardError> {
            let value = env(name).ok_or(ShardError::NoSlurm(name))?;
            value
                .trim()
                .parse()
                .map_err(|_| ShardError::SlurmValue { name, value })
        };
        let (id, count) = (var("SLURM_ARRAY_TASK_ID")?, var("SLURM_ARRAY_TASK_COUNT")?);
        let min = var("SLURM_ARRAY_TASK_MIN")?;
        if let Ok(step) = var("SLURM_ARRAY_TASK_STEP")
            && step != 1
        {
            return Err(ShardError::SlurmStep(step));
        }
        // `--array=0-2` and `--array=1-3` both give shards 1 to 3.
        Shard::new(id.saturating_sub(min) + 1, count)
    }

    /// `shard-I-of-N`, the stem of the shard's files.
    pub fn stem(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ShardError {
    #[error("--shard `{0}`: expected I/N (shard I of N, counted from 1) or `slurm`")]
    Syntax(String),
    #[error(
        "--shard {index}/{count}: the shard must be between 1 and the count, and the count at least 1"
    )]
    OutOfRange { index: u32, count: u32 },
    #[error("--shard slurm: {0} is not set (is this a task of a job array?)")]
    NoSlurm(&'static str),
    #[error("--shard slurm: {name} is `{value}`, not a number")]
    SlurmValue { name: &'static str, value: String },
    #[error("--shard slurm: the array has step {0}; shards need consecutive task ids (step 1)")]
    SlurmStep(u32),
}

/// Rows of one experiment that one shard runs whole: a row, or all the rows of an
/// experiment with a timestep search (its tuned row needs the search first).
#[derive(Clone, Debug, PartialEq)]
pub struct WorkUnit {
    /// Position of the experiment in the run's list of files.
    pub experiment: usize,
    /// 0-based rows of the experiment's file.
    pub rows: Vec<usize>,
    /// Whether the unit includes the experiment's timestep search (and its tuned row).
    pub tune: bool,
    /// Estimated cost, in arbitrary units comparable across experiments.
    pub cost: f64,
}

/// The shard of each unit, longest processing time first: units by decreasing cost (ties
/// in run order), each to the shard with the least cost so far (ties to the lowest index).
/// Every shard computes the same assignment from the same files.
pub fn assign(units: &[WorkUnit], count: u32) -> Vec<u32> {
    let mut order: Vec<usize> = (0..units.len()).collect();
    order.sort_by(|&a, &b| units[b].cost.total_cmp(&units[a].cost).then(a.cmp(&b)));
    let mut load = vec![0.0f64; count as usize];
    let mut shard = vec![0u32; units.len()];
    for u in order {
        let (best, _) = load
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0)))
            .expect("at least one shard");
        load[best] += units[u].cost;
        shard[u] = best as u32 + 1;
    }
    shard
}

/// What one shard runs of one experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardRun {
    pub shard: Shard,
    /// 0-based rows of the experiment's file.
    pub rows: Vec<usize>,
    /// Whether this shard runs the experiment's timestep search and its tuned row.
    pub tune: bool,
}

impl ShardRun {
    /// The share of `shard` of every experiment, from the units of the whole run.
    pub fn plan(units: &[WorkUnit], experiments: usize, shard: Shard) -> Vec<ShardRun> {
        let owner = assign(units, shard.count);
        let mut runs: Vec<ShardRun> = (0..experiments)
            .map(|_| ShardRun {
                shard,
                rows: Vec::new(),
                tune: false,
            })
            .collect();
        for (unit, &s) in units.iter().zip(&owner) {
            if s == shard.index {
                let run = &mut runs[unit.experiment];
                run.rows.extend(&unit.rows);
                run.tune |= unit.tune;
            }
        }
        for run in &mut runs {
            run.rows.sort_unstable();
        }
        runs
    }
}

/// What a shard records of its part of one experiment.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ShardRecord {
    pub shard: Shard,
    pub quick: bool,
    /// Fingerprints of the rows the shard was given, in its order.
    pub keys: Vec<String>,
    /// Their labels, for messages.
    pub labels: Vec<String>,
    /// Whether the shard finished all of them.
    pub complete: bool,
    pub provenance: Provenance,
}

pub fn shards_dir(dir: &Path) -> PathBuf {
    dir.join("shards")
}

pub fn record_path(dir: &Path, shard: Shard) -> PathBuf {
    shards_dir(dir).join(format!("{}.json", shard.stem()))
}

pub fn fragment_path(dir: &Path, shard: Shard) -> PathBuf {
    shards_dir(dir).join(format!("{}.jsonl", shard.stem()))
}

pub fn write_record(dir: &Path, record: &ShardRecord) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(record).map_err(std::io::Error::other)?;
    super::results::write_atomic(&record_path(dir, record.shard), |f| {
        f.write_all(json.as_bytes())
    })
}

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("{experiment}: no shard results in {dir}; run the shards first (--shard I/N)")]
    NoShards { experiment: String, dir: PathBuf },
    #[error(
        "{experiment}: the experiment has a timestep search but {path} is missing; the shard that runs it has not finished"
    )]
    NoSearch { experiment: String, path: PathBuf },
    #[error("{path}: cannot read this shard file: {message}")]
    Unreadable { path: PathBuf, message: String },
    #[error(
        "{experiment}: shards of different counts in {dir} ({counts}); remove the folder and rerun the shards of one count"
    )]
    MixedCounts {
        experiment: String,
        dir: PathBuf,
        counts: String,
    },
    #[error("{experiment}: shard {shard} appears twice, in {first} and {second}")]
    Duplicate {
        experiment: String,
        shard: Shard,
        first: PathBuf,
        second: PathBuf,
    },
    #[error("{experiment}: missing shard{} {missing} of {count} (no {example}); run {} and merge again", if *several { "s" } else { "" }, if *several { "them" } else { "it" })]
    Missing {
        experiment: String,
        missing: String,
        count: u32,
        several: bool,
        example: PathBuf,
    },
    #[error(
        "{experiment}: shard {shard} ({path}) was run with other settings than the experiment file now gives: {what}; rerun that shard"
    )]
    OtherSettings {
        experiment: String,
        shard: Shard,
        path: PathBuf,
        what: String,
    },
    #[error(
        "{experiment}: shard {shard} has not finished ({done} of {given} rows in {path}); rerun it (with --resume to keep its finished rows)"
    )]
    Incomplete {
        experiment: String,
        shard: Shard,
        path: PathBuf,
        done: usize,
        given: usize,
    },
    #[error("{experiment}: row `{row}` is in shard {first} and in shard {second}")]
    RowTwice {
        experiment: String,
        row: String,
        first: Shard,
        second: Shard,
    },
    #[error("{experiment}: no shard has row{} {rows}", if *several { "s" } else { "" })]
    RowMissing {
        experiment: String,
        rows: String,
        several: bool,
    },
}

/// A row the experiment file gives: its fingerprint and label, in the file's order.
pub struct ExpectedRow {
    pub key: String,
    pub label: String,
}

/// Reads every shard of an experiment from `dir/shards`, checks that they are the `N`
/// shards of one run with the settings `expected` (and `quick`), each once, and returns the
/// rows in the order of `expected` with the records in shard order.
pub fn collect(
    experiment: &str,
    dir: &Path,
    quick: bool,
    expected: &[ExpectedRow],
) -> Result<(Vec<FinishedRow>, Vec<ShardRecord>), MergeError> {
    let folder = shards_dir(dir);
    let unreadable = |path: &Path, message: String| MergeError::Unreadable {
        path: path.to_path_buf(),
        message,
    };
    let mut paths: Vec<PathBuf> = match std::fs::read_dir(&folder) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect(),
        Err(_) => Vec::new(),
    };
    paths.sort();
    if paths.is_empty() {
        return Err(MergeError::NoShards {
            experiment: experiment.into(),
            dir: folder,
        });
    }
    let mut records: Vec<(PathBuf, ShardRecord)> = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path).map_err(|e| unreadable(&path, e.to_string()))?;
        let record: ShardRecord =
            serde_json::from_str(&text).map_err(|e| unreadable(&path, e.to_string()))?;
        records.push((path, record));
    }
    let mut counts: Vec<u32> = records.iter().map(|(_, r)| r.shard.count).collect();
    counts.sort_unstable();
    counts.dedup();
    if counts.len() > 1 {
        return Err(MergeError::MixedCounts {
            experiment: experiment.into(),
            dir: folder,
            counts: counts
                .iter()
                .map(|c| format!("of {c}"))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let count = counts[0];
    records.sort_by_key(|(p, r)| (r.shard.index, p.clone()));
    for pair in records.windows(2) {
        if pair[0].1.shard == pair[1].1.shard {
            return Err(MergeError::Duplicate {
                experiment: experiment.into(),
                shard: pair[0].1.shard,
                first: pair[0].0.clone(),
                second: pair[1].0.clone(),
            });
        }
    }
    let missing: Vec<u32> = (1..=count)
        .filter(|i| !records.iter().any(|(_, r)| r.shard.index == *i))
        .collect();
    if let Some(&first) = missing.first() {
        return Err(MergeError::Missing {
            experiment: experiment.into(),
            missing: missing
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            count,
            several: missing.len() > 1,
            example: record_path(
                dir,
                Shard {
                    index: first,
                    count,
                },
            ),
        });
    }
    let position: HashMap<&str, usize> = expected
        .iter()
        .enumerate()
        .map(|(i, e)| (e.key.as_str(), i))
        .collect();
    let mut rows: Vec<Option<(Shard, FinishedRow)>> = vec![None; expected.len()];
    for (path, record) in &records {
        let other = |what: String| MergeError::OtherSettings {
            experiment: experiment.into(),
            shard: record.shard,
            path: path.clone(),
            what,
        };
        if record.quick != quick {
            return Err(other(format!(
                "it ran {} quick settings",
                if record.quick { "with" } else { "without" }
            )));
        }
        for (key, label) in record.keys.iter().zip(&record.labels) {
            if !position.contains_key(key.as_str()) {
                let now = expected.iter().find(|e| &e.label == label);
                return Err(other(match now {
                    Some(e) => format!(
                        "row `{label}` has fingerprint {key}, the file now gives {}",
                        e.key
                    ),
                    None => format!("row `{label}` is not in the file"),
                }));
            }
        }
        let fragment = fragment_path(dir, record.shard);
        let finished =
            load_finished(&fragment).map_err(|e| unreadable(&fragment, e.to_string()))?;
        let done = record
            .keys
            .iter()
            .filter(|k| finished.iter().any(|f| &f.key == *k))
            .count();
        if !record.complete || done < record.keys.len() {
            return Err(MergeError::Incomplete {
                experiment: experiment.into(),
                shard: record.shard,
                path: fragment,
                done,
                given: record.keys.len(),
            });
        }
        // Only the rows the record gives count: a rerun shard's file holds each once.
        for row in finished {
            if !record.keys.contains(&row.key) {
                continue;
            }
            let slot = &mut rows[position[row.key.as_str()]];
            if let Some((first, _)) = slot {
                if *first == record.shard {
                    continue;
                }
                return Err(MergeError::RowTwice {
                    experiment: experiment.into(),
                    row: row.result.row.clone(),
                    first: *first,
                    second: record.shard,
                });
            }
            *slot = Some((record.shard, row));
        }
    }
    let absent: Vec<&str> = expected
        .iter()
        .zip(&rows)
        .filter(|(_, r)| r.is_none())
        .map(|(e, _)| e.label.as_str())
        .collect();
    if !absent.is_empty() {
        return Err(MergeError::RowMissing {
            experiment: experiment.into(),
            rows: absent
                .iter()
                .map(|l| format!("`{l}`"))
                .collect::<Vec<_>>()
                .join(", "),
            several: absent.len() > 1,
        });
    }
    Ok((
        rows.into_iter().map(|r| r.expect("checked").1).collect(),
        records.into_iter().map(|(_, r)| r).collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_env(_: &str) -> Option<String> {
        None
    }

    #[test]
    fn shards_parse_and_bad_ones_are_refused() {
        assert_eq!(
            Shard::parse("2/3", no_env),
            Ok(Shard { index: 2, count: 3 })
        );
        assert!(matches!(
            Shard::parse("0/3", no_env),
            Err(ShardError::OutOfRange { .. })
        ));
        assert!(matches!(
            Shard::parse("4/3", no_env),
            Err(ShardError::OutOfRange { .. })
        ));
        assert!(matches!(
            Shard::parse("2", no_env),
            Err(ShardError::Syntax(_))
        ));
        assert!(matches!(
            Shard::parse("a/b", no_env),
            Err(ShardError::Syntax(_))
        ));
        assert_eq!(
            Shard::parse("slurm", no_env),
            Err(ShardError::NoSlurm("SLURM_ARRAY_TASK_ID"))
        );
    }

    #[test]
    fn a_slurm_array_task_is_a_shard_from_any_first_id() {
        for (min, id, want) in [("0", "0", 1), ("0", "2", 3), ("1", "1", 1), ("1", "3", 3)] {
            let env = |name: &str| match name {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some(min.to_string()),
                "SLURM_ARRAY_TASK_COUNT" => Some("3".to_string()),
                _ => None,
            };
            assert_eq!(
                Shard::parse("slurm", env),
                Ok(Shard {
                    index: want,
                    count: 3
                })
            );
        }
        let stepped = |name: &str| match name {
            "SLURM_ARRAY_TASK_STEP" => Some("2".to_string()),
            _ => Some("1".to_string()),
        };
        assert_eq!(
            Shard::parse("slurm", stepped),
            Err(ShardError::SlurmStep(2))
        );
    }

    fn unit(experiment: usize, row: usize, cost: f64) -> WorkUnit {
        WorkUnit {
            experiment,
            rows: vec![row],
            tune: false,
            cost,
        }
    }

    #[test]
    fn costs_are_balanced_longest_first() {
        // One heavy row and many light ones: round-robin would put the heavy row with a
        // third of the light ones; longest-first gives it a shard of its own.
        let mut units = vec![unit(0, 0, 90.0)];
        units.extend((1..10).map(|r| unit(0, r, 10.0)));
        let owner = assign(&units, 2);
        let load = |s: u32| -> f64 {
            units
                .iter()
                .zip(&owner)
                .filter(|(_, o)| **o == s)
                .map(|(u, _)| u.cost)
                .sum()
        };
        assert_eq!((load(1), load(2)), (90.0, 90.0));
        // Every unit in exactly one shard, the same assignment every time.
        assert_eq!(assign(&units, 2), owner);
        let plans: Vec<Vec<ShardRun>> = (1..=3)
            .map(|i| ShardRun::plan(&units, 1, Shard::new(i, 3).unwrap()))
            .collect();
        let mut all: Vec<usize> = plans.iter().flat_map(|p| p[0].rows.clone()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }
}
