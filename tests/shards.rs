//! Sharded runs: N shards merged give what one process writes, column for column except
//! timings; a missing shard, a duplicated one and one with other settings are refused with
//! the shard named.

mod common;
use common::{TIMINGS, scratch, split_csv};
use std::path::{Path, PathBuf};
use tempo::plan::estimate::work_units;
use tempo::plan::shards::{Shard, ShardRun};
use tempo::plan::{Experiment, Override};
use tempo::run::shards::record_path;
use tempo::run::{RunOptions, merge_experiment, run_experiment};

fn options(out: &Path, shard: Option<ShardRun>) -> RunOptions {
    RunOptions {
        quick: true,
        out_dir: out.to_path_buf(),
        show_progress: false,
        rows: None,
        resume: false,
        shard,
        share_builds: true,
        controller_format: Default::default(),
    }
}

fn load(files: &[&str]) -> Vec<Experiment> {
    files
        .iter()
        .map(|f| Experiment::load(Path::new(f)).unwrap())
        .collect()
}

/// Runs shards `which` of `count` of the experiments into `out`, as `--shard I/N` does.
fn run_shards(experiments: &[Experiment], count: u32, which: &[u32], out: &Path) {
    let units = work_units(experiments, true).unwrap();
    for &i in which {
        let plans = ShardRun::plan(&units, experiments.len(), Shard::new(i, count).unwrap());
        for (exp, plan) in experiments.iter().zip(plans) {
            run_experiment(exp, &options(out, Some(plan))).unwrap();
        }
    }
}

fn merge(experiments: &[Experiment], out: &Path) -> Result<(), String> {
    for exp in experiments {
        merge_experiment(exp, &options(out, None)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn read(path: PathBuf) -> String {
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `rows.csv` of both runs, equal column for column except timings; the witnesses and the
/// figures the same files.
fn assert_same(single: &Path, merged: &Path, name: &str, label: &str) {
    let table = |dir: &Path| -> Vec<Vec<String>> {
        read(dir.join(name).join("rows.csv"))
            .lines()
            .map(split_csv)
            .collect()
    };
    let (a, b) = (table(single), table(merged));
    assert_eq!(a.len(), b.len(), "{label} {name}: rows");
    assert_eq!(a[0], b[0], "{label} {name}: columns");
    for (x, y) in a.iter().zip(&b).skip(1) {
        for (k, column) in a[0].iter().enumerate() {
            if !TIMINGS.contains(&column.as_str()) {
                assert_eq!(x[k], y[k], "{label} {name}: row {}, column {column}", x[1]);
            }
        }
    }
    let files = |dir: &Path| -> Vec<String> {
        let mut f: Vec<String> = std::fs::read_dir(dir.join(name))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f != "shards")
            .collect();
        f.sort();
        f
    };
    assert_eq!(files(single), files(merged), "{label} {name}: files");
    let witnesses = single.join(name).join("witnesses.csv");
    if witnesses.exists() {
        assert_eq!(
            read(witnesses),
            read(merged.join(name).join("witnesses.csv")),
            "{label} {name}: witnesses"
        );
    }
}

/// `tempo check --shards N` puts each row in the shard whose record says it ran it.
fn assert_check_lists_the_shards(
    files: &[&str],
    experiments: &[Experiment],
    count: u32,
    out: &Path,
) {
    let mut args = vec!["check".to_string(), "--quick".into(), "--shards".into()];
    args.push(count.to_string());
    args.extend(files.iter().map(|f| f.to_string()));
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(&args)
        .output()
        .unwrap();
    assert!(output.status.success());
    let stdout = String::from_utf8(output.stdout).unwrap();
    for exp in experiments {
        let labels: Vec<String> = tempo::plan::estimate::row_summaries(exp, true)
            .unwrap()
            .into_iter()
            .map(|r| r.label)
            .collect();
        let section: Vec<&str> = stdout
            .lines()
            .skip_while(|l| !l.starts_with(&format!("{}: ", exp.name)))
            .take_while(|l| !l.is_empty())
            .collect();
        for i in 1..=count {
            let record: serde_json::Value = serde_json::from_str(&read(record_path(
                &out.join(&exp.name),
                Shard::new(i, count).unwrap(),
            )))
            .unwrap();
            let ran: Vec<String> = record["labels"]
                .as_array()
                .unwrap()
                .iter()
                .map(|l| l.as_str().unwrap().to_string())
                .collect();
            let listed: Vec<String> = section
                .iter()
                .find_map(|l| l.strip_prefix(&format!("shard {i}/{count}: rows ")))
                .map(|rows| {
                    rows.split(", ")
                        .flat_map(|part| {
                            let (a, b) = part.split_once('-').unwrap_or((part, part));
                            let (a, b): (usize, usize) = (a.parse().unwrap(), b.parse().unwrap());
                            (a..=b).map(|r| labels[r - 1].clone())
                        })
                        .collect()
                })
                .unwrap_or_default();
            assert_eq!(listed, ran, "{}, shard {i}/{count}", exp.name);
        }
    }
}

#[test]
fn merged_shards_equal_a_single_run() {
    let dir = scratch("shards-equal");
    // The pendulum (growth-bound and sampled rows) and the path planning (ignore and avoid,
    // sampled rows with witnesses); with 3 shards also a timestep search.
    let files = [
        "experiments/pendulum.toml",
        "experiments/path_planning.toml",
    ];
    let experiments = load(&files);
    let single = dir.join("single");
    for exp in &experiments {
        run_experiment(exp, &options(&single, None)).unwrap();
    }
    for count in [1u32, 2, 3, 7] {
        let out = dir.join(format!("of-{count}"));
        let all: Vec<u32> = (1..=count).collect();
        run_shards(&experiments, count, &all, &out);
        merge(&experiments, &out).unwrap();
        for exp in &experiments {
            assert_same(&single, &out, &exp.name, &format!("{count} shards"));
        }
        assert_check_lists_the_shards(&files, &experiments, count, &out);
        // run.json keeps every shard's provenance.
        let run: serde_json::Value =
            serde_json::from_str(&read(out.join("pendulum/run.json"))).unwrap();
        assert_eq!(run["shards"].as_array().unwrap().len(), count as usize);
        assert_eq!(run["shards"][0]["shard"], format!("1/{count}"));
    }
}

#[test]
fn an_experiment_with_a_timestep_search_merges_to_the_single_run() {
    let dir = scratch("shards-tune");
    let experiments = load(&[
        "experiments/tune_pendulum.toml",
        "experiments/pendulum.toml",
    ]);
    let single = dir.join("single");
    for exp in &experiments {
        run_experiment(exp, &options(&single, None)).unwrap();
    }
    let out = dir.join("sharded");
    run_shards(&experiments, 3, &[1, 2, 3], &out);
    merge(&experiments, &out).unwrap();
    for exp in &experiments {
        assert_same(&single, &out, &exp.name, "3 shards");
    }
    // The search's table, but for its times.
    let search = |dir: &Path| -> Vec<Vec<String>> {
        let text = read(dir.join("tune_pendulum/tune.csv"));
        let header = split_csv(text.lines().next().unwrap());
        let timed = |c: &str| c.ends_with("_s");
        text.lines()
            .map(|l| {
                split_csv(l)
                    .into_iter()
                    .zip(&header)
                    .filter(|(_, c)| !timed(c))
                    .map(|(v, _)| v)
                    .collect()
            })
            .collect()
    };
    assert_eq!(search(&single), search(&out));
}

#[test]
fn a_missing_a_duplicated_and_an_other_settings_shard_are_refused_by_name() {
    let dir = scratch("shards-refused");
    let experiments = load(&["experiments/pendulum.toml"]);

    // Missing: shards 1 and 3 of 3 only.
    let out = dir.join("missing");
    run_shards(&experiments, 3, &[1, 3], &out);
    let e = merge(&experiments, &out).unwrap_err();
    assert!(
        e.contains("missing shard 2 of 3") && e.contains("shard-2-of-3.json"),
        "{e}"
    );

    // Duplicated: the record of shard 1 copied under another name.
    run_shards(&experiments, 3, &[2], &out);
    merge(&experiments, &out).unwrap();
    let first = record_path(&out.join("pendulum"), Shard::new(1, 3).unwrap());
    let copy = first.with_file_name("shard-1-of-3-again.json");
    std::fs::copy(&first, &copy).unwrap();
    let e = merge(&experiments, &out).unwrap_err();
    assert!(
        e.contains("shard 1/3 appears twice") && e.contains("shard-1-of-3-again.json"),
        "{e}"
    );
    std::fs::remove_file(&copy).unwrap();

    // A shard run twice is counted once.
    run_shards(&experiments, 3, &[2], &out);
    merge(&experiments, &out).unwrap();
    let rows = read(out.join("pendulum/rows.csv"));
    assert_eq!(rows.lines().count(), 8, "7 rows and the header");

    // Other settings: shard 3 rerun with another closed-loop seed.
    let other = Experiment::load_with(
        Path::new("experiments/pendulum.toml"),
        &[Override::parse("simulation.seed=7").unwrap()],
    )
    .unwrap();
    run_shards(std::slice::from_ref(&other), 3, &[3], &out);
    let e = merge(&experiments, &out).unwrap_err();
    assert!(
        e.contains("shard 3/3") && e.contains("other settings") && e.contains("shard-3-of-3"),
        "{e}"
    );

    // Shards of another count in the same folder.
    run_shards(&experiments, 2, &[1], &out);
    let e = merge(&experiments, &out).unwrap_err();
    assert!(e.contains("different counts"), "{e}");
}

#[test]
fn bad_shard_arguments_are_refused_with_the_reason() {
    let tempo = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
            .args(args)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} was accepted");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let file = "experiments/pendulum.toml";
    let out = scratch("shards-cli");
    let out = out.to_str().unwrap();
    let e = tempo(&["run", file, "--quick", "--out", out, "--shard", "4/3"]);
    assert!(e.contains("between 1 and the count"), "{e}");
    let e = tempo(&["run", file, "--quick", "--out", out, "--shard", "two"]);
    assert!(e.contains("expected I/N"), "{e}");
    let e = tempo(&["run", file, "--quick", "--out", out, "--shard", "slurm"]);
    assert!(e.contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
    let e = tempo(&[
        "run", file, "--quick", "--out", out, "--rows", "1", "--shard", "1/2",
    ]);
    assert!(e.contains("--rows cannot be combined"), "{e}");
    let e = tempo(&["run", file, "--quick", "--out", out, "--merge"]);
    assert!(e.contains("no shard results"), "{e}");
}
