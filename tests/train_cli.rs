//! `marc train` end to end: Ctrl-C (SIGINT) finishes the update under way, saves a checkpoint
//! that `--resume` continues from and the learning curves, and exits cleanly.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("marc-train-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn ctrl_c_saves_a_checkpoint_that_resume_continues() {
    let out = temp_dir("ctrlc");
    let out_s = out.to_str().expect("utf-8 path");
    let mut child = Command::new(env!("CARGO_BIN_EXE_marc"))
        .args(["train", "--task", "bolt-pick-place", "--steps", "100000000", "--out", out_s])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start marc train");
    // Wait for two logged updates (the handler is installed before the first).
    let log = out.join("log.csv");
    let t0 = Instant::now();
    while std::fs::read_to_string(&log).map_or(0, |t| t.lines().count()) < 3 {
        assert!(t0.elapsed() < Duration::from_secs(300), "no training progress in 300 s");
        std::thread::sleep(Duration::from_millis(200));
    }
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(status.success());
    let t1 = Instant::now();
    let exit = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(t1.elapsed() < Duration::from_secs(120), "marc train did not stop after SIGINT");
        std::thread::sleep(Duration::from_millis(100));
    };
    let output = child.wait_with_output().expect("output");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(exit.success(), "exit {exit:?}: {}", String::from_utf8_lossy(&output.stderr));
    assert!(stdout.contains("interrupted after update"), "{stdout}");
    let png = std::fs::read(out.join("learning_curves.png")).expect("learning curves written");
    assert_eq!(png.get(..8), Some(&b"\x89PNG\r\n\x1a\n"[..]), "not a PNG");
    let ckpt_path = out.join("checkpoint.json");
    let text = std::fs::read_to_string(&ckpt_path).expect("checkpoint written");
    let ckpt: marc_sim::train::checkpoint::Checkpoint =
        serde_json::from_str(&text).expect("checkpoint parses");
    let steps = ckpt.env_steps;
    assert!((4_000..100_000_000).contains(&steps), "checkpoint at {steps} steps");
    // Resume for one more update from it.
    let more = (steps + 2_000).to_string();
    let resumed = Command::new(env!("CARGO_BIN_EXE_marc"))
        .args(["train", "--task", "bolt-pick-place", "--steps", &more, "--out", out_s, "--resume"])
        .arg(&ckpt_path)
        .output()
        .expect("resume");
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let text = std::fs::read_to_string(&ckpt_path).expect("checkpoint after resume");
    let after: marc_sim::train::checkpoint::Checkpoint = serde_json::from_str(&text).expect("parses");
    assert_eq!(after.env_steps, steps + 2_000);
    let _ = std::fs::remove_dir_all(&out);
}
