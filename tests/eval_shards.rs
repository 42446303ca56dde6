//! `marc eval --shard K/N` and `marc eval merge`: the merged table and JSON are a single run's,
//! bit for bit (the cycle times aside: a wall-clock measurement, different in any two runs),
//! and shards that are missing, repeated or of another run are refused.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn marc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Six short kinematic episodes of task 1 (3 s each: the arms reach their bolts and pick, so
/// every figure and both hand-overs move).
const RUN: [&str; 9] =
    ["eval", "--task", "bolt-pick-place", "--episodes", "6", "--mode", "kinematic", "--max-time", "3"];

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("marc-eval-shards-{}-{name}.json", std::process::id()))
}

/// Runs `RUN` with `extra` and `--json` into `name`; returns stdout and the path.
fn eval(extra: &[&str], name: &str) -> (String, PathBuf) {
    let path = temp(name);
    let mut args: Vec<&str> = RUN.to_vec();
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--json", path.to_str().expect("utf-8 path")]);
    let (ok, out, err) = marc(&args);
    assert!(ok, "marc {args:?}: {err}");
    (out, path)
}

/// The output's header and table lines, Table 3's row without its last cell (the cycle times
/// `mean / p99 / max`: the only cell of three numbers).
fn tables(out: &str) -> Vec<String> {
    let timing = |cell: &str| {
        let parts: Vec<&str> = cell.trim().trim_end_matches('|').trim().split(" / ").collect();
        parts.len() == 3 && parts.iter().all(|p| p.parse::<f64>().is_ok())
    };
    out.lines()
        .filter(|l| l.starts_with('|') || l.starts_with("evaluation,"))
        .map(|l| match l.trim_end_matches(" |").rsplit_once(" | ") {
            Some((row, last)) if timing(last) => row.to_string(),
            _ => l.to_string(),
        })
        .collect()
}

/// The JSON rows without the wall-clock fields.
fn rows(path: &PathBuf) -> Vec<Value> {
    let text = std::fs::read_to_string(path).expect("read json");
    let mut rows: Vec<Value> = serde_json::from_str(&text).expect("json rows");
    for r in &mut rows {
        let o = r.as_object_mut().expect("a row is an object");
        assert!(o.remove("cycle_us").is_some() && o.remove("wall_s").is_some());
    }
    rows
}

#[test]
fn merged_shards_are_the_single_run_and_bad_sets_are_refused() {
    let (single_out, single) = eval(&[], "single");
    let shards: Vec<PathBuf> =
        (0..3).map(|k| eval(&["--shard", &format!("{k}/3")], &format!("s{k}")).1).collect();
    let name = |p: &PathBuf| p.to_str().expect("utf-8 path").to_string();
    let merged = temp("merged");
    // Out of order on purpose: the merge puts the episodes back in seed order.
    let (ok, merged_out, err) = marc(&[
        "eval",
        "merge",
        &name(&shards[2]),
        &name(&shards[0]),
        &name(&shards[1]),
        "--json",
        &name(&merged),
    ]);
    assert!(ok, "{err}");

    let (a, b) = (tables(&single_out), tables(&merged_out));
    assert_eq!(a, b, "tables\n{single_out}\n{merged_out}");
    // Table 3's head and row, the contribution table's head and row, and the header line.
    assert_eq!(a.len(), 7, "{a:?}");
    let (a, b) = (rows(&single), rows(&merged));
    assert_eq!(a, b);
    let hash = a[0]["command_hash"].as_str().expect("a hash");
    assert_eq!(hash.len(), 16);
    assert_eq!(a[0]["set"], "validation");
    assert!(a[0]["contribution"]["grasp_handover"][0].as_f64().is_some_and(|r| r > 0.0), "{:?}", a[0]);
    // One shard of one is the whole run.
    let (_, s0) = eval(&["--shard", "0/1"], "whole");
    assert_eq!(rows_of_merge(&[&name(&s0)]), a);

    // Missing, repeated, of another run, or not a shard at all.
    let refused = |files: &[&str], expect: &str| {
        let mut args = vec!["eval", "merge"];
        args.extend_from_slice(files);
        let (ok, _, err) = marc(&args);
        assert!(!ok && err.contains(expect), "merge {files:?}: expected {expect:?}, got {err}");
    };
    let (s0n, s1n, s2n) = (name(&shards[0]), name(&shards[1]), name(&shards[2]));
    refused(&[&s0n, &s2n], "missing: 1/3");
    refused(&[&s0n, &s1n, &s1n, &s2n], "shard 1/3 is there twice");
    let (_, zero) = eval(&["--shard", "1/3", "--policy", "zero"], "zero");
    refused(&[&s0n, &name(&zero), &s2n], "is a shard of another run than");
    refused(&[&s0n, &name(&zero), &s2n], "policy shipped vs zero");
    let (_, halves) = eval(&["--shard", "1/2"], "half");
    refused(&[&s0n, &name(&halves)], "shard count 3 vs 2");
    refused(&[&name(&single)], "not a shard: run with --shard K/N");
    let mut damaged: Value =
        serde_json::from_str(&std::fs::read_to_string(&shards[1]).expect("read")).expect("json");
    damaged["tasks"][0]["episodes"].as_array_mut().expect("episodes").pop();
    let damaged_path = temp("damaged");
    std::fs::write(&damaged_path, damaged.to_string()).expect("write");
    refused(&[&s0n, &name(&damaged_path), &s2n], "should hold 2 episodes");

    for p in shards.iter().chain([&single, &merged, &s0, &zero, &halves, &damaged_path]) {
        let _ = std::fs::remove_file(p);
    }
}

/// The JSON rows `marc eval merge FILES --json` writes.
fn rows_of_merge(files: &[&str]) -> Vec<Value> {
    let out = temp("merge-of");
    let mut args = vec!["eval", "merge"];
    args.extend_from_slice(files);
    let o = out.to_str().expect("utf-8 path").to_string();
    args.extend_from_slice(&["--json", &o]);
    let (ok, _, err) = marc(&args);
    assert!(ok, "{err}");
    let r = rows(&out);
    let _ = std::fs::remove_file(&out);
    r
}

#[test]
fn a_shard_needs_its_json_and_a_valid_index() {
    let (ok, _, err) = marc(&["eval", "--task", "bolt-pick-place", "--episodes", "2", "--shard", "0/2"]);
    assert!(!ok && err.contains("--shard needs --json"), "{err}");
    let (ok, _, err) = marc(&["eval", "--shard", "2/2", "--json", "x.json"]);
    assert!(!ok && err.contains("K must be below N"), "{err}");
}
