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

/// Width, height and RGB bytes of a PNG, decoded with the `png` crate.
fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().expect("PNG header");
    let mut rgb = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut rgb).expect("PNG pixels");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    rgb.truncate(info.buffer_size());
    (info.width, info.height, rgb)
}

#[test]
fn render_writes_a_png_of_the_scene_the_same_each_time() {
    let out = std::env::temp_dir().join(format!("marc-render-test-{}.png", std::process::id()));
    let path = out.to_str().expect("utf-8 temp path");
    let args = ["render", "--task", "box-transport", "--seed", "1", "--expert-steps", "5", "--out", path];
    let (ok, stdout, stderr) = marc(&args);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("t = 0.5 s"), "{stdout}");
    let bytes = std::fs::read(&out).expect("png written");
    let (w, h, rgb) = decode_png(&bytes);
    assert!(stdout.contains(&format!("({w} x {h} px)")), "{stdout}");
    assert_eq!((w, h), (1448, 536), "two 720 x 480 views under a title strip");
    // A real picture: many colours (solids, their shades, text), not an empty background.
    let colours: std::collections::BTreeSet<&[u8]> = rgb.chunks(3).collect();
    assert!(colours.len() > 200, "{} colours", colours.len());
    let (ok, _, stderr) = marc(&args);
    assert!(ok, "{stderr}");
    assert_eq!(std::fs::read(&out).expect("png written again"), bytes, "same scene, same bytes");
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

/// The size and the frames' delays (hundredths of a second) of a GIF, decoded with the `gif`
/// crate.
fn decode_gif(bytes: &[u8]) -> ((u16, u16), Vec<u16>) {
    let mut decoder = gif::DecodeOptions::new().read_info(std::io::Cursor::new(bytes)).expect("GIF header");
    assert_eq!(decoder.repeat(), gif::Repeat::Infinite, "loops forever");
    let size = (decoder.width(), decoder.height());
    let mut delays = Vec::new();
    while let Some(frame) = decoder.read_next_frame().expect("GIF frame") {
        assert_eq!((frame.width, frame.height), size, "every frame covers the picture");
        delays.push(frame.delay);
    }
    (size, delays)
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
        let (w, h, _) = decode_png(&std::fs::read(p).expect("picture"));
        assert_eq!((w, h), (1448, 536), "{p:?}");
    }
    // The animation of them, next to them: the pictures and the episode's last state.
    let gif_path = dir.join("bolt-pick-place.gif");
    assert_eq!(files.len(), pictures.len() + 1, "{files:?}");
    let gif = std::fs::read(&gif_path).expect("animation");
    let (size, delays) = decode_gif(&gif);
    assert_eq!(size, (1448, 536));
    let frames = delays.len();
    assert!(frames == pictures.len() || frames == pictures.len() + 1, "{frames} frames");
    // --render-every 2 s: 200 cs between pictures; the last frame is held 2 s longer.
    assert!(delays[..frames - 1].iter().all(|&d| d <= 200), "{delays:?}");
    assert!(delays.last().is_some_and(|&d| d >= 200), "{delays:?}");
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
