//! Which shard of a job array runs which rows (`--shard I/N`): a deterministic share of
//! every experiment's rows, balanced by estimated cost.

use std::fmt;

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
