//! `run.json`: where a set of results came from.

pub use crate::machine::Machine;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// The commit of the working tree, with `-dirty` when it has uncommitted changes outside
/// `results` (the folder a run writes to, whose tracked files the run itself rewrites);
/// `None` outside a git checkout.
pub fn git_commit(dir: &Path, results: &Path) -> Option<String> {
    // The trimmed output of a git command run in `cwd`; `None` if it fails.
    let run = |cwd: &Path, args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(cwd)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(dir, &["rev-parse", "HEAD"])?;
    // From the top of the worktree, so that `.` is all of it.
    let top = run(dir, &["rev-parse", "--show-toplevel"])?;
    let exclude = std::fs::canonicalize(results)
        .ok()
        .filter(|r| r.starts_with(&top))
        .map(|r| format!(":(exclude){}", r.display()));
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--", "."];
    if let Some(e) = &exclude {
        status.push(e);
    }
    // A status that cannot be read is not evidence of a clean tree.
    let dirty = run(Path::new(&top), &status).is_none_or(|s| !s.is_empty());
    Some(if dirty {
        format!("{commit}-dirty")
    } else {
        commit
    })
}

/// Now, as an RFC 3339 UTC timestamp.
pub fn now_utc() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// `YYYY-MM-DDTHH:MM:SSZ` back to seconds since the epoch (the inverse of [`rfc3339`]);
/// `None` for anything else.
pub fn parse_rfc3339(text: &str) -> Option<u64> {
    let b = text.as_bytes();
    if b.len() != 20 || b[4] != b'-' || b[7] != b'-' || b[10] != b'T' || b[19] != b'Z' {
        return None;
    }
    let num = |r: std::ops::Range<usize>| text.get(r)?.parse::<i64>().ok();
    let (year, month, day) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (hour, minute, second) = (num(11..13)?, num(14..16)?, num(17..19)?);
    // Howard Hinnant's days-from-civil algorithm.
    let y = year - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    u64::try_from(days * 86_400 + hour * 3600 + minute * 60 + second).ok()
}

/// Seconds since the epoch as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar).
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rest = secs % 86_400;
    // Howard Hinnant's days-to-civil algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    )
}

/// Seeds a run used.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Seeds {
    pub simulation: u64,
    pub audit: u64,
    /// Per sampled row: (row label, build seed, validation seed).
    pub sampled_rows: Vec<(String, u64, u64)>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Provenance {
    pub crate_version: String,
    pub git_commit: Option<String>,
    pub experiment: String,
    pub experiment_file: String,
    /// FNV-1a of the experiment file's bytes, hexadecimal.
    pub experiment_hash: String,
    /// `--set KEY=VALUE` overrides applied to the file, in order.
    #[serde(default)]
    pub overrides: Vec<String>,
    pub quick: bool,
    pub threads: usize,
    pub seeds: Seeds,
    pub started: String,
    pub finished: String,
    /// The rows of the run: those finished so far and those still to come (kept rows of
    /// an earlier run included).
    #[serde(default)]
    pub rows_total: usize,
    pub rows_finished: usize,
    /// The signal that stopped the run before its last row (`SIGINT`, `SIGTERM`,
    /// `SIGHUP`); `None` while it runs and once it has finished.
    #[serde(default)]
    pub interrupted: Option<String>,
    pub machine: Machine,
    /// `I/N` for the record of one shard of a sharded run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// For results merged from shards: each shard's own provenance, in shard order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shards: Vec<Provenance>,
}

pub fn write_provenance(path: &Path, p: &Provenance) -> std::io::Result<()> {
    let mut active = ACTIVE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    write_json(path, p)?;
    // The run in progress, so that a signal can still say in its run.json that it stopped.
    *active = Some((path.to_path_buf(), p.clone()));
    Ok(())
}

fn write_json(path: &Path, p: &Provenance) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(p).map_err(std::io::Error::other)?;
    crate::atomic_file::write_atomic(path, |f| f.write_all(json.as_bytes()))
}

/// The run.json last written by this process, while its run goes on.
static ACTIVE: std::sync::Mutex<Option<(std::path::PathBuf, Provenance)>> =
    std::sync::Mutex::new(None);

/// The run of the last run.json written has ended: a signal no longer concerns it.
pub fn provenance_closed() {
    *ACTIVE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner) = None;
}

/// Rewrites the run.json of the run in progress, if there is one, with `signal` as the
/// reason it stopped. Returns the lock held, so that no row's write can follow it before
/// the process exits; the caller exits while holding it.
pub fn mark_interrupted(
    signal: &str,
) -> std::sync::MutexGuard<'static, Option<(std::path::PathBuf, Provenance)>> {
    let mut active = ACTIVE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((path, p)) = active.as_mut() {
        p.interrupted = Some(signal.to_string());
        p.finished = now_utc();
        if let Err(e) = write_json(path, p) {
            eprintln!("cannot record the interruption in {}: {e}", path.display());
        } else {
            eprintln!(
                "{signal}: stopped after {} of {} rows; {} says so",
                p.rows_finished,
                p.rows_total,
                path.display()
            );
        }
    }
    active
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_read_back() {
        for secs in [0, 951_782_400, 1_797_334_287, 4_102_444_799] {
            assert_eq!(parse_rfc3339(&rfc3339(secs)), Some(secs));
        }
        assert_eq!(parse_rfc3339("2026-12-15 10:11:27"), None);
    }

    #[test]
    fn timestamps_are_rfc3339() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_797_120_000 + 3_723), "2026-12-13T01:02:03Z");
    }

    #[test]
    fn a_run_rewriting_its_own_results_does_not_make_the_tree_dirty() {
        let dir = std::env::temp_dir().join(format!("tempo-git-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("results")).unwrap();
        std::fs::create_dir_all(dir.join("experiments")).unwrap();
        let git = |args: &[&str]| {
            std::process::Command::new("git")
                .args(["-c", "user.name=t", "-c", "user.email=t@t"])
                .args(args)
                .current_dir(&dir)
                .output()
                .unwrap()
        };
        std::fs::write(dir.join("experiments/a.toml"), "a").unwrap();
        std::fs::write(dir.join("results/rows.csv"), "1").unwrap();
        git(&["init", "-q"]);
        git(&["add", "."]);
        git(&["commit", "-q", "-m", "x"]);
        let experiments = dir.join("experiments");
        let results = dir.join("results");
        let clean = git_commit(&experiments, &results).unwrap();
        assert!(!clean.ends_with("-dirty"), "{clean}");
        std::fs::write(dir.join("results/rows.csv"), "2").unwrap();
        assert_eq!(git_commit(&experiments, &results).unwrap(), clean);
        std::fs::write(dir.join("experiments/a.toml"), "b").unwrap();
        assert_eq!(
            git_commit(&experiments, &results).unwrap(),
            format!("{clean}-dirty")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
