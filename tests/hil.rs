//! `marc hil`: the controller across a wire link in lockstep commands the same bits as
//! `marc eval` (in process, in a `marc hil-serve` process over TCP, and, where QEMU and the
//! image are there, the firmware under QEMU); clear errors for a wrong bundle or address.

use std::path::{Path, PathBuf};
use std::process::Command;

fn marc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Two short episodes of task 1 (0.5 s each, kinematic: the cheap fidelity).
const EPISODES: [&str; 10] = [
    "--task",
    "bolt-pick-place",
    "--episodes",
    "2",
    "--seed",
    "1000000",
    "--mode",
    "kinematic",
    "--max-time",
    "0.5",
];

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("marc-hil-test-{}-{name}.json", std::process::id()))
}

/// Runs `marc <command> EPISODES <extra> --json F` and returns the first JSON row.
fn json_row(command: &[&str], episodes: &[&str], extra: &[&str], name: &str) -> (serde_json::Value, String) {
    let path = temp(name);
    let mut args: Vec<&str> = command.to_vec();
    args.extend_from_slice(episodes);
    args.extend_from_slice(extra);
    let json = path.to_str().expect("utf-8 temp path");
    args.extend_from_slice(&["--json", json]);
    let (ok, out, err) = marc(&args);
    assert!(ok, "marc {args:?}: {err}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("json written")).expect("JSON");
    let _ = std::fs::remove_file(&path);
    (rows[0].clone(), out)
}

/// The link figures of a clean lockstep run of `episodes` episodes.
fn assert_clean_link(row: &serde_json::Value, episodes: u64) {
    let cycles = row["cycles"].as_u64().expect("cycles");
    // A reset before and after each episode and a sensor frame per cycle, each answered.
    assert_eq!(row["frames_sent"].as_u64(), Some(cycles + 2 * episodes), "{row}");
    assert_eq!(row["frames_received"].as_u64(), Some(cycles + 2 * episodes), "{row}");
    assert_eq!(row["dropped_total"], 0, "{row}");
    assert_eq!((row["missing"].as_u64(), row["out_of_order"].as_u64()), (Some(0), Some(0)), "{row}");
    assert_eq!(
        (row["stale_commands"].as_u64(), row["unexpected_frames"].as_u64()),
        (Some(0), Some(0)),
        "{row}"
    );
    let rtt = &row["round_trip_us"];
    assert!(
        rtt["p50"].as_f64() <= rtt["p99"].as_f64() && rtt["p99"].as_f64() <= rtt["max"].as_f64(),
        "{row}"
    );
}

#[test]
fn inproc_and_host_hil_command_the_same_bits_as_eval() {
    let (eval, _) = json_row(&["eval"], &EPISODES, &[], "eval");
    let (inproc, out) = json_row(&["hil", "--target", "inproc"], &EPISODES, &[], "inproc");
    let (host, _) = json_row(&["hil", "--target", "host"], &EPISODES, &[], "host");
    assert!(eval["command_hash"].is_string(), "{eval}");
    assert_eq!(inproc["command_hash"], eval["command_hash"], "in process vs eval");
    assert_eq!(host["command_hash"], eval["command_hash"], "host over TCP vs eval");
    assert_eq!(inproc["cycles"], host["cycles"]);
    for key in ["pick_up", "placement", "success", "self_collisions_per_episode", "filter_interventions"] {
        assert_eq!(inproc[key], eval[key], "{key}");
        assert_eq!(host[key], eval[key], "{key}");
    }
    assert_clean_link(&inproc, 2);
    assert_clean_link(&host, 2);
    assert!(host["peer"].as_str().is_some_and(|p| p.starts_with("tcp 127.0.0.1:")), "{host}");
    let hash = inproc["command_hash"].as_str().expect("hash");
    assert!(out.contains("| bolt-pick-place | inproc |") && out.contains(hash), "{out}");
}

#[test]
fn hil_refuses_a_bundle_of_another_task() {
    let bundle = Path::new(env!("CARGO_MANIFEST_DIR")).join("policy-export/bundles/bolt-pick-place.bundle");
    let bundle = bundle.to_str().expect("utf-8 path");
    for target in ["inproc", "host"] {
        let (ok, _, err) =
            marc(&["hil", "--target", target, "--task", "beam-plate", "--episodes", "1", "--bundle", bundle]);
        assert!(!ok);
        assert!(err.contains("is a bundle for bolt-pick-place, not beam-plate"), "{err}");
    }
}

#[test]
fn hil_host_names_the_address_it_cannot_connect_to() {
    // Bound and dropped: nothing listens there now.
    let addr = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port");
    let addr = addr.to_string();
    let (ok, _, err) = marc(&[
        "hil",
        "--target",
        "host",
        "--connect",
        &addr,
        "--task",
        "bolt-pick-place",
        "--episodes",
        "1",
    ]);
    assert!(!ok);
    assert!(err.contains(&format!("connecting to {addr}")), "{err}");
}

/// The firmware's wire image, as `cargo build --release --locked` in controller/firmware
/// leaves it.
fn wire_image() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("controller/firmware/target/thumbv7em-none-eabihf/release/wire_loop")
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware's wire_loop image; .ci/run runs it after the firmware build"]
fn qemu_hil_commands_the_same_bits_as_inproc() {
    assert!(wire_image().is_file(), "build it: cd controller/firmware && cargo build --release --locked");
    // One short episode: QEMU's boot checks the bundle (a few seconds).
    let one = [
        "--task",
        "bolt-pick-place",
        "--episodes",
        "1",
        "--seed",
        "1000000",
        "--mode",
        "kinematic",
        "--max-time",
        "0.5",
    ];
    let (inproc, _) = json_row(&["hil", "--target", "inproc"], &one, &[], "qemu-inproc");
    let (qemu, out) = json_row(&["hil", "--target", "qemu"], &one, &[], "qemu");
    assert_eq!(qemu["command_hash"], inproc["command_hash"], "QEMU (thumbv7em) vs in process (x86_64)");
    assert_clean_link(&qemu, 1);
    let firmware = &qemu["firmware"];
    assert_eq!(firmware["runs_reported"], 1, "{qemu}");
    assert_eq!(firmware["cycles"], qemu["cycles"], "{qemu}");
    assert!(firmware["ticks_per_cycle"]["max"].as_u64() > Some(0), "{qemu}");
    assert!(out.contains("| bolt-pick-place | qemu |"), "{out}");
}
