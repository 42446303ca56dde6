//! End to end: the `marc` binary loads the shipped robot and solves IK from the command line.

use std::process::Command;

fn marc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn robot_command_checks_the_shipped_urdf_against_the_firmware_arms() {
    let (ok, out, err) = marc(&["robot"]);
    assert!(ok, "{err}");
    assert_eq!(out.matches("SRS check passed").count(), 2, "{out}");
    assert_eq!(out.matches("firmware const copy differs by 0.0e0 m / 0.0e0 rad").count(), 2, "{out}");
    assert!(out.contains("d_bs 0.3600 m, d_se 0.4200 m, d_ew 0.4000 m, d_wf 0.1260 m"), "{out}");
    assert_eq!(out.matches("steer '").count(), 4, "{out}");
}

#[test]
fn robot_command_refuses_a_broken_urdf_naming_the_joint() {
    let text = std::fs::read_to_string(marc_sim::robot::shipped_urdf_path()).expect("shipped urdf");
    let broken = text.replacen(
        "<joint name=\"left_joint_4\" type=\"revolute\">",
        "<joint name=\"left_joint_4\" type=\"fixed\">",
        1,
    );
    assert_ne!(broken, text, "the edit must apply");
    let dir = std::env::temp_dir().join(format!("marc-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("broken.urdf");
    std::fs::write(&path, broken).expect("write");
    let (ok, _, err) = marc(&["robot", "--urdf", path.to_str().expect("utf-8 path")]);
    assert!(!ok);
    assert!(err.contains("left_joint_4"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ik_command_reaches_a_table_point_and_fk_agrees() {
    let (ok, out, err) = marc(&["ik", "--arm", "right", "--xyz", "0.75,-0.05,0.85"]);
    assert!(ok, "{err}");
    let line = out.lines().find(|l| l.trim_start().starts_with("q = ")).expect("a solution line");
    let q = line.trim_start().trim_start_matches("q = ").split_whitespace().next().expect("values");
    assert!(out.contains("pose error"), "{out}");
    let (ok, fk, err) = marc(&["fk", "--arm", "right", "--q", q]);
    assert!(ok, "{err}");
    assert!(fk.contains("xyz (0.750000, -0.050000, 0.850000) m"), "{fk}");
}

#[test]
fn ik_command_reports_unreachable_targets() {
    let (ok, _, err) = marc(&["ik", "--xyz", "3,0,1"]);
    assert!(!ok);
    assert!(err.contains("out of the arm's reach"), "{err}");
    let (ok, _, err) = marc(&["fk", "--q", "1,2,3"]);
    assert!(!ok);
    assert!(err.contains("expected 7 joint values"), "{err}");
}

#[test]
fn render_writes_a_png_of_the_scene() {
    let out = std::env::temp_dir().join(format!("marc-render-test-{}.png", std::process::id()));
    let path = out.to_str().expect("utf-8 temp path");
    let (ok, stdout, stderr) =
        marc(&["render", "--task", "box-transport", "--seed", "1", "--expert-steps", "5", "--out", path]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("t = 0.5 s"), "{stdout}");
    let bytes = std::fs::read(&out).expect("png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000, "a real picture, not an empty one: {} bytes", bytes.len());
    let _ = std::fs::remove_file(&out);
}

#[test]
fn render_refuses_an_unknown_task_by_name() {
    let (ok, _, stderr) = marc(&["render", "--task", "juggling", "--out", "/nonexistent/x.png"]);
    assert!(!ok);
    assert!(stderr.contains("unknown task \"juggling\""), "{stderr}");
}

#[test]
fn expert_prints_its_table() {
    let (ok, stdout, stderr) =
        marc(&["expert", "--task", "bolt-pick-place", "--mode", "kinematic", "--episodes", "3"]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("| bolt-pick-place | 100% |"), "{stdout}");
}

/// The number of images in a GIF, walking its blocks (header, global table, extensions and
/// images with their sub-blocks) up to the trailer.
fn gif_frames(b: &[u8]) -> usize {
    let skip_sub_blocks = |mut at: usize| {
        while b[at] != 0 {
            at += 1 + usize::from(b[at]);
        }
        at + 1
    };
    let mut at = 13 + if b[10] & 0x80 != 0 { 3 * (2 << (b[10] & 7)) } else { 0 };
    let mut images = 0;
    loop {
        match b[at] {
            0x21 => at = skip_sub_blocks(at + 2),
            0x2C => {
                assert_eq!(b[at + 9] & 0x80, 0, "no local colour table");
                images += 1;
                at = skip_sub_blocks(at + 11);
            }
            0x3B => {
                assert_eq!(at + 1, b.len(), "the trailer ends the file");
                return images;
            }
            other => panic!("block 0x{other:02x} at {at}"),
        }
    }
}

#[test]
fn eval_renders_pictures_of_the_first_episode() {
    let dir = std::env::temp_dir().join(format!("marc-cli-eval-render-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().expect("utf-8 path");
    let args = [
        "eval",
        "--task",
        "bolt-pick-place",
        "--episodes",
        "1",
        "--mode",
        "kinematic",
        "--render",
        d,
        "--render-every",
        "2",
    ];
    let (ok, out, err) = marc(&args);
    assert!(ok, "{err}");
    let files: Vec<_> = std::fs::read_dir(&dir).expect("render folder").flatten().map(|e| e.path()).collect();
    let pictures: Vec<_> = files.iter().filter(|p| p.extension().is_some_and(|e| e == "png")).collect();
    assert!(!pictures.is_empty(), "{out}");
    for p in &pictures {
        let bytes = std::fs::read(p).expect("picture");
        assert_eq!(bytes.get(..4), Some(&b"\x89PNG"[..]), "{p:?}");
    }
    // The animation of them, next to them: the pictures and the episode's last state.
    let gif_path = dir.join("bolt-pick-place.gif");
    assert_eq!(files.len(), pictures.len() + 1, "{files:?}");
    let gif = std::fs::read(&gif_path).expect("animation");
    assert_eq!(gif.get(..6), Some(&b"GIF89a"[..]));
    assert_eq!(gif.last(), Some(&0x3B));
    let frames = gif_frames(&gif);
    assert!(frames == pictures.len() || frames == pictures.len() + 1, "{frames} frames");
    assert!(
        out.contains(&format!(
            "wrote {} pictures of bolt-pick-place, seed 1000000, to {d} and an animation of {frames} frames, {}",
            pictures.len(),
            gif_path.display()
        )),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
