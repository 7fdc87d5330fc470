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

use crate::output::finished::{FinishedRow, load_finished};
use crate::output::provenance::Provenance;
use crate::plan::shards::Shard;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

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
    crate::atomic_file::write_atomic(&record_path(dir, record.shard), |f| {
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
