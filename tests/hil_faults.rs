//! The fault-injection matrix of `marc hil --faults` (docs/hil.md, "Fault injection"): each row
//! one seeded 2.5 s kinematic episode of task 1 through the in-process link, and its reaction
//! asserted: the cycle of a bad or missing input holds (the controller's hold command or the
//! plant's missed-command hold), normal commands are back by the second good cycle after it
//! (the frame gate's bound), no robot self-collision and no arm on a fixed body, and every
//! injected fault counted where the count is exact. Plus the CLI's report and its refusals.

use std::path::PathBuf;
use std::process::Command;

use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::hil::{
    Applied, CycleRecord, FaultKind, FaultSpec, FaultyLink, InProcess, LinkFigures, Lockstep,
    run_episode_faulted,
};
use marc_sim::world::Fidelity;

const SEED: u64 = 1_000_000;
/// Simulated seconds per row.
const EPISODE_S: f64 = 2.5;
/// After a faulted cycle, the second fault-free cycle runs normally (the gate re-anchors on
/// two good frames; a real gap or an object jump-back costs one more held cycle).
const RECOVERY_CYCLES: usize = 2;

struct Row {
    trace: Vec<CycleRecord>,
    figures: LinkFigures,
    counts: marc_sim::hil::FaultCounts,
    controller: marc_controller::wire::LinkStats,
}

fn run_row(spec: &str, fidelity: Fidelity) -> Row {
    let spec = FaultSpec::parse(spec, SEED).expect("spec parses");
    let bundle =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("policy-export/bundles/bolt-pick-place.bundle");
    let bytes = std::fs::read(&bundle).expect("shipped bundle");
    let controller = Controller::from_bytes(&bytes).expect("bundle loads");
    let link = FaultyLink::new(InProcess::new(controller), spec).expect("in-process link answers at once");
    let mut lockstep = Lockstep::new(link);
    let mut env = TaskEnv::shipped(TaskId::from_name("bolt-pick-place").unwrap(), fidelity).unwrap();
    env.reset(SEED);
    let (_, _, trace) = run_episode_faulted(env.world_mut(), &mut lockstep, EPISODE_S).expect("episode runs");
    let link = lockstep.link();
    Row {
        trace,
        figures: lockstep.figures(),
        counts: *link.counts(),
        controller: *link.inner().controller_stats(),
    }
}

/// The assertions every row shares; `holds_at_once`: the faulted cycle itself must hold.
fn check_common(name: &str, row: &Row, holds_at_once: bool) {
    let trace = &row.trace;
    assert!(trace.iter().any(|c| !c.injected.is_empty()), "{name}: nothing injected");
    for (i, c) in trace.iter().enumerate() {
        assert_eq!(c.self_pairs, 0, "{name}: self-collision at cycle {}", i + 1);
        assert!(!c.arm_on_fixed, "{name}: an arm on a fixed body at cycle {}", i + 1);
        if holds_at_once && !c.injected.is_empty() {
            assert!(
                c.applied.held(),
                "{name}: cycle {} injected {:?} but applied {:?}",
                i + 1,
                c.injected,
                c.applied
            );
        }
        // Recovery: cycles i+1 ..= i+RECOVERY_CYCLES fault-free, then the last of them runs.
        let clean =
            trace.get(i + 1..=i + RECOVERY_CYCLES).is_some_and(|w| w.iter().all(|c| c.injected.is_empty()));
        if !c.injected.is_empty() && clean {
            let after = trace[i + RECOVERY_CYCLES].applied;
            assert!(
                !after.held(),
                "{name}: still held {RECOVERY_CYCLES} good cycles after cycle {}: {after:?}",
                i + 1
            );
        }
    }
    let missed = trace.iter().filter(|c| c.applied == Applied::MissedHold).count() as u64;
    assert_eq!(row.figures.missed_commands, missed, "{name}: missed commands counted");
}

#[test]
fn fault_matrix() {
    use FaultKind::*;
    let started = std::time::Instant::now();
    // (spec, the faulted cycle itself holds)
    let rows: [(&str, bool); 17] = [
        ("drop=0.01", true),
        ("drop=0.1", true),
        ("drop=0.3", true),
        ("burst=20", true),
        ("outage=50@200", true),
        ("dup=0.05", false),
        ("reorder=0.05", true),
        ("corrupt=0.05", true),
        ("truncate=0.05", true),
        ("delay=0.05", true),
        ("restart=100", false),
        ("nan=0.02", true),
        ("inf=0.02", true),
        ("range=0.02", true),
        ("stuck=0.05", true),
        ("jump=0.02", true),
        ("stale=0.05", true),
    ];
    for (spec, holds_at_once, fidelity) in rows
        .into_iter()
        .flat_map(|r| [(r, Fidelity::Kinematic), (r, Fidelity::Dynamic)])
        .map(|((s, h), f)| (s, h, f))
    {
        let row = run_row(spec, fidelity);
        let spec = &format!("{spec} ({fidelity:?})")[..];
        check_common(spec, &row, holds_at_once);
        let c = &row.counts;
        let f = &row.figures;
        let plant_drops = u64::from(f.received.total_dropped());
        let controller_drops = u64::from(row.controller.total_dropped());
        let frame_drops_up = c.of(Drop) - c.downlink_of(Drop);
        let kind = spec.split('=').next().unwrap();
        match kind {
            "drop" => {
                assert_eq!(f.missed_commands, c.of(Drop), "{spec}: a lost frame is a missed command");
                assert_eq!(u64::from(row.controller.missing), frame_drops_up, "{spec}: controller's gaps");
            }
            "burst" => assert_eq!(f.missed_commands, c.of(Burst), "{spec}"),
            "outage" => assert_eq!(f.missed_commands, c.of(Outage), "{spec}"),
            "dup" => {
                assert_eq!(f.missed_commands, 0, "{spec}");
                assert_eq!(f.stale_commands, c.of(Duplicate), "{spec}: each copy's answer is stale");
            }
            "reorder" => {
                assert_eq!(f.missed_commands, c.of(Reorder), "{spec}");
                assert_eq!(f.stale_commands, c.of(Reorder), "{spec}: the late frame's answer is stale");
            }
            kind @ ("corrupt" | "truncate") => {
                let k = if kind == "corrupt" { Corrupt } else { Truncate };
                assert_eq!(plant_drops, c.downlink_of(k), "{spec}: plant decoder drops");
                assert_eq!(controller_drops, c.of(k) - c.downlink_of(k), "{spec}: controller decoder drops");
                assert_eq!(f.missed_commands, c.of(k), "{spec}");
            }
            "delay" => {
                assert_eq!(f.missed_commands, c.of(Delay), "{spec}");
                assert_eq!(f.stale_commands, c.of(Delay), "{spec}: the late command is stale");
            }
            "restart" => {
                assert_eq!(c.of(Restart), row.trace.len() as u64 / 100, "{spec}: one per 100 cycles");
                assert_eq!(u64::from(f.received.out_of_order), c.of(Restart), "{spec}: sequence went back");
                assert_eq!(f.missed_commands, 0, "{spec}");
            }
            _ => {
                // Sensor faults: the controller's gate holds the cycle (checked above).
                assert_eq!(f.missed_commands, 0, "{spec}");
                assert!(f.held_cycles >= c.injected.iter().sum::<u64>(), "{spec}: held cycles");
            }
        }
        if !matches!(kind, "corrupt" | "truncate") {
            assert_eq!(plant_drops + controller_drops, 0, "{spec}: only spoiled bytes are dropped");
        }
        eprintln!(
            "{spec}: {} cycles, injected {}, missed {}, held {}, stale {}",
            row.trace.len(),
            c.summary(),
            f.missed_commands,
            f.held_cycles,
            f.stale_commands
        );
    }
    eprintln!("matrix: {:.1} s", started.elapsed().as_secs_f64());
}

#[test]
fn same_seed_same_run() {
    let spec = "drop=0.1,corrupt=0.05,nan=0.02,jump=0.02,restart=120";
    let (a, b) = (run_row(spec, Fidelity::Dynamic), run_row(spec, Fidelity::Dynamic));
    assert_eq!(a.trace, b.trace);
    assert_eq!(a.counts, b.counts);
    let c = run_row(&format!("{spec},seed=7"), Fidelity::Dynamic);
    assert_ne!(a.trace, c.trace, "another seed, other faults");
}

fn marc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_reports_and_refuses() {
    let base =
        ["hil", "--task", "bolt-pick-place", "--episodes", "1", "--mode", "kinematic", "--max-time", "1"];
    let (ok, out, err) = marc(&[&base[..], &["--faults", "drop=0.2,corrupt=0.05"]].concat());
    assert!(ok, "{err}");
    assert!(out.contains("faults drop=0.2,corrupt=0.05,seed=1000000"), "{out}");
    assert!(out.contains("| bolt-pick-place | drop "), "{out}");
    for (spec, names) in [
        ("drop=2", "\"drop=2\": expected a probability"),
        ("bogus=0.1", "\"bogus=0.1\": unknown fault kind"),
        ("burst=20@10", "\"burst=20@10\": the period must be longer"),
        ("drop=0.1,drop=0.2", "\"drop=0.2\": given twice"),
        ("restart", "\"restart\": expected KIND=VALUE"),
    ] {
        let (ok, _, err) = marc(&[&base[..], &["--faults", spec]].concat());
        assert!(!ok && err.contains(names), "{spec}: {err}");
    }
    let (ok, _, err) = marc(&[&base[..], &["--target", "host", "--faults", "drop=0.1"]].concat());
    assert!(!ok && err.contains("--faults needs --target inproc"), "{err}");
}
