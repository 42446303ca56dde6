//! End to end: `marc export` turns a checkpoint file into a bundle the controller accepts,
//! `marc inspect` reports it, and both refuse bad input with the reason and exit code 1.

use std::path::{Path, PathBuf};
use std::process::Command;

use marc_controller::task::TaskId;
use marc_export::fixture::{seeded_checkpoint, seeded_checkpoint_with_hidden};

fn marc(args: &[&str]) -> (bool, Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("marc-export-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn utf8(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

#[test]
fn export_writes_a_bundle_the_controller_accepts_and_inspect_reports_it() {
    let dir = temp_dir("ok");
    for (task, expected_len) in [(TaskId::BoltPickPlace, 71_379), (TaskId::BoxTransport, 107_295)] {
        let checkpoint = dir.join(format!("{task}.json"));
        let json = serde_json::to_string(&seeded_checkpoint(task, 5)).expect("json");
        std::fs::write(&checkpoint, json).expect("write checkpoint");
        let bundle = dir.join(format!("{task}.marcbndl"));

        let (ok, _, out, err) = marc(&["export", "--checkpoint", utf8(&checkpoint), "--out", utf8(&bundle)]);
        assert!(ok, "{err}");
        assert!(out.contains(&format!("wrote {expected_len} bytes to")), "{out}");
        assert!(out.contains(&format!("task {task} (agents: ")), "{out}");
        let bytes = std::fs::read(&bundle).expect("bundle written");
        assert_eq!(bytes.len(), expected_len);
        let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
        assert!(out.contains(&format!("payload CRC-32 {crc:#010x}")), "{out}");
        marc_controller::Controller::from_bytes(&bytes).expect("the controller accepts it");

        let (ok, _, report, err) = marc(&["inspect", utf8(&bundle)]);
        assert!(ok, "{err}");
        assert!(report.contains("magic            \"MARCBNDL\" ok"), "{report}");
        assert!(report.contains(&format!("stored {crc:#010x}, computed {crc:#010x} ok")), "{report}");
        assert!(report.contains(&format!("task             {task}")), "{report}");
        assert!(report.contains("verdict: accepted by the controller"), "{report}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inspect_of_a_corrupted_bundle_prints_the_header_and_fails() {
    let dir = temp_dir("corrupt");
    let mut bytes = marc_export::export(&seeded_checkpoint(TaskId::BeamPlate, 6)).expect("export");
    bytes[1_000] ^= 0x01;
    let bundle = dir.join("corrupt.marcbndl");
    std::fs::write(&bundle, &bytes).expect("write");
    let (ok, code, out, err) = marc(&["inspect", utf8(&bundle)]);
    assert!(!ok);
    assert_eq!(code, Some(1));
    assert!(out.contains("magic            \"MARCBNDL\" ok"), "{out}");
    assert!(out.contains("WRONG"), "{out}");
    assert!(err.contains("does not match the header's"), "{err}");
    assert!(err.contains("corrupt.marcbndl"), "{err}");

    let (ok, _, _, err) = marc(&["inspect", utf8(&dir.join("missing.marcbndl"))]);
    assert!(!ok);
    assert!(err.contains("missing.marcbndl"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_refuses_a_checkpoint_of_another_width_and_writes_nothing() {
    let dir = temp_dir("wide");
    let checkpoint = dir.join("wide.json");
    let json =
        serde_json::to_string(&seeded_checkpoint_with_hidden(TaskId::BoltHandover, 7, 128)).expect("json");
    std::fs::write(&checkpoint, json).expect("write");
    let bundle = dir.join("wide.marcbndl");
    let (ok, code, _, err) = marc(&["export", "--checkpoint", utf8(&checkpoint), "--out", utf8(&bundle)]);
    assert!(!ok);
    assert_eq!(code, Some(1));
    assert!(err.contains("trained with width 128, the controller is compiled for 64"), "{err}");
    assert!(!bundle.exists(), "nothing is written for a refused checkpoint");

    // Not JSON at all: the file, line and column.
    std::fs::write(&checkpoint, "{\"format\": 1,\n oops}").expect("write");
    let (ok, _, _, err) = marc(&["export", "--checkpoint", utf8(&checkpoint), "--out", utf8(&bundle)]);
    assert!(!ok);
    assert!(err.contains(&format!("{}:2:", utf8(&checkpoint))), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
