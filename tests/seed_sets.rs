//! The seed sets are disjoint: training never draws a validation or test seed, and the redraw
//! that makes it so changes nothing for the shipped training configurations.

use std::path::Path;

use marc_controller::task::TaskId;
use marc_sim::seeds::{EVALUATION_SEEDS_END, SCRATCH_SEEDS, SeedSet};
use marc_sim::train::config::TrainConfig;
use marc_sim::vec_env::episode_stream;

/// More environment steps than any documented training run takes (the longest, beam-plate's
/// second stage, is 5 M; bolt-pick-place's shipped bundle 4 M).
const STEPS_BOUND: u64 = 10_000_000;

#[test]
fn evaluation_sets_are_disjoint_and_below_training() {
    let (v, t) = (SeedSet::Validation.seeds(), SeedSet::Test.seeds());
    assert!(SCRATCH_SEEDS.end <= v.start && v.end <= t.start && t.end <= EVALUATION_SEEDS_END);
    assert!(!v.is_empty() && !t.is_empty());
}

#[test]
fn shipped_training_configs_never_draw_an_evaluation_seed() {
    let mut configs: Vec<TrainConfig> = TaskId::ALL
        .iter()
        .map(|t| TrainConfig::from_file(&TrainConfig::shipped_path(t.name())).expect("shipped config"))
        .collect();
    let stage2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("policy-export/bundles/beam-plate-stage2.toml");
    configs.push(TrainConfig::from_file(&stage2).expect("beam-plate's second stage"));
    let mut checked = Vec::new();
    for c in &configs {
        if checked.contains(&(c.seed, c.envs)) {
            continue;
        }
        checked.push((c.seed, c.envs));
        // An environment draws one seed at its first reset and one after each episode (at
        // least one step long): at most its steps + 1. The trainer runs whole updates of
        // `rollout_len` steps per environment.
        let per_update = (c.rollout_len() * c.envs) as u64;
        let steps_per_env = STEPS_BOUND.max(c.total_steps).div_ceil(per_update) * c.rollout_len() as u64;
        for env in 0..c.envs as u64 {
            let mut stream = episode_stream(c.seed, env);
            for draw in 0..=steps_per_env {
                let seed = stream.next_u64();
                assert!(
                    seed >= EVALUATION_SEEDS_END,
                    "{}: seed {}, environment {env}, draw {draw} is the evaluation seed {seed}: the redraw would change this training run",
                    c.task,
                    c.seed
                );
            }
        }
    }
    assert!(!checked.is_empty());
}

fn marc(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// One kinematic episode of task 1, 0.2 s long.
const SHORT: [&str; 8] =
    ["--task", "bolt-pick-place", "--mode", "kinematic", "--max-time", "0.2", "--episodes", "1"];

#[test]
fn commands_run_the_named_set_and_refuse_seeds_outside_it() {
    let json = std::env::temp_dir().join(format!("marc-seed-sets-{}.json", std::process::id()));
    let j = json.to_str().expect("utf-8 path");
    let mut args = vec!["eval", "--set", "test", "--json", j];
    args.extend_from_slice(&SHORT);
    let (ok, out, err) = marc(&args);
    assert!(ok, "{err}");
    assert!(out.starts_with("evaluation, kinematic mode, policy shipped, filter on, 1 episodes per task (test seeds 9000000..9000001)"), "{out}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("rows");
    assert_eq!((rows[0]["set"].as_str(), rows[0]["first_seed"].as_u64()), (Some("test"), Some(9_000_000)));
    let _ = std::fs::remove_file(&json);

    // trace: one episode, the set's first seed by default.
    let (ok, out, err) = marc(&[
        "trace",
        "--task",
        "bolt-pick-place",
        "--set",
        "test",
        "--mode",
        "kinematic",
        "--max-time",
        "0.2",
        "--format",
        "jsonl",
    ]);
    assert!(ok, "{err}");
    let last: serde_json::Value = serde_json::from_str(out.lines().last().expect("a line")).expect("json");
    assert_eq!(
        (last["outcome"]["seed"].as_u64(), last["outcome"]["set"].as_str()),
        (Some(9_000_000), Some("test"))
    );

    // A range leaving its set, for each command.
    let refused = |command: &[&str], expect: &str| {
        let mut args = command.to_vec();
        args.extend_from_slice(&SHORT[..6]);
        let (ok, _, err) = marc(&args);
        assert!(!ok && err.contains(expect), "{command:?}: expected {expect:?}, got {err}");
    };
    refused(
        &["eval", "--set", "test", "--seed", "1000000"],
        "--seed 1000000 is outside the test set (it is a validation seed: add --set validation)",
    );
    refused(&["eval", "--seed", "8999999", "--episodes", "2"], "runs past the end of the validation set");
    refused(&["trace", "--seed", "999999"], "outside the validation set");
    refused(
        &["hil", "--set", "test", "--seed", "99999999", "--episodes", "2"],
        "runs past the end of the test set",
    );
}
