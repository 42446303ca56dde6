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

/// `marc trace` with `args`: its exit code, standard output and standard error.
fn marc_code(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_marc")).args(args).output().expect("run marc");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Task 1, kinematic, the shipped bundle, 1 s of the episode of seed 1,000,000.
const TRACE: [&str; 9] =
    ["trace", "--task", "bolt-pick-place", "--seed", "1000000", "--mode", "kinematic", "--max-time", "1"];

const PHASES: [&str; 12] = [
    "approach",
    "grasp",
    "transport",
    "place",
    "release",
    "hand-over",
    "receive",
    "await-lift",
    "lift",
    "done",
    "hold",
    "retreat",
];

/// The outcome line's JSON.
fn outcome_of(line: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(line).expect("outcome JSON");
    assert!(v["cycles"].is_u64() && v["command_hash"].is_string(), "{v}");
    v
}

#[test]
fn trace_writes_one_csv_row_per_cycle_the_same_bytes_every_run_and_eval_hashes_the_same_commands() {
    let (ok, csv, err) = marc(&TRACE);
    assert!(ok, "{err}");
    let (ok, again, err) = marc(&TRACE);
    assert!(ok, "{err}");
    assert!(csv == again, "two runs of the same trace differ");

    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for column in [
        "cycle",
        "time_s",
        "phase_l",
        "phase_r",
        "faults",
        "fault_names",
        "policy_step",
        "filter_outcome",
        "intervened",
        "active_constraints",
        "iterations",
        "smallest_distance_m",
        "q_target_l1",
        "q_target_r7",
        "gripper_closed_l",
        "gripper_closed_r",
        "tip_l_x",
        "tip_r_z",
        "obj0_x",
        "obj1_z",
        "target1_z",
        "holds_obj_l",
        "self_pairs",
        "frame_q_r7",
        "frame_obj1_qw",
    ] {
        assert!(header.contains(&column), "no column {column} in {header:?}");
    }
    let at = |name: &str| header.iter().position(|c| *c == name).expect("column");
    let (rows, rest): (Vec<&str>, Vec<&str>) = lines.partition(|l| !l.starts_with('#'));
    assert_eq!(rest.len(), 1, "one outcome line at the end: {rest:?}");
    assert!(csv.lines().last().is_some_and(|l| l.starts_with("# outcome ")));
    let outcome = outcome_of(rest[0].trim_start_matches("# outcome "));
    // 1 s of 10 ms cycles: the task is not done by then, so the episode ran them all.
    assert_eq!(rows.len(), 100);
    assert_eq!(outcome["cycles"], 100);
    assert_eq!(outcome["filter"], true);
    let mut policy_steps = 0;
    for (k, row) in rows.iter().enumerate() {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), header.len(), "row {k}: {row}");
        assert_eq!(cells[at("cycle")], (k + 1).to_string());
        let t: f64 = cells[at("time_s")].parse().expect("time");
        assert!((t - 0.01 * (k + 1) as f64).abs() < 1e-6, "row {k}: t = {t}");
        for side in ["phase_l", "phase_r"] {
            assert!(PHASES.contains(&cells[at(side)]), "row {k}: {side} {}", cells[at(side)]);
        }
        assert!(
            ["solved", "max-iterations", "infeasible", "non-finite-input", "not-run"]
                .contains(&cells[at("filter_outcome")]),
            "row {k}: {row}"
        );
        policy_steps += usize::from(cells[at("policy_step")] == "true");
        for c in ["q_target_l1", "tip_l_x", "obj0_z", "frame_q_l1"] {
            assert!(cells[at(c)].parse::<f64>().is_ok_and(f64::is_finite), "row {k}: {c} {}", cells[at(c)]);
        }
    }
    // The policies run at the decision rate (0.1 s), not every cycle.
    assert!((5..=20).contains(&policy_steps), "{policy_steps} policy steps in 1 s");

    // `marc eval` of the same episode commanded the same bits.
    let json = std::env::temp_dir().join(format!("marc-cli-trace-eval-{}.json", std::process::id()));
    let j = json.to_str().expect("utf-8 path");
    let eval = [
        "eval",
        "--task",
        "bolt-pick-place",
        "--episodes",
        "1",
        "--seed",
        "1000000",
        "--mode",
        "kinematic",
        "--max-time",
        "1",
        "--json",
        j,
    ];
    let (ok, _, err) = marc(&eval);
    assert!(ok, "{err}");
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("eval json")).expect("eval JSON");
    assert_eq!(table[0]["command_hash"], outcome["command_hash"]);
    let _ = std::fs::remove_file(&json);
}

#[test]
fn trace_as_json_lines_holds_the_csv_rows() {
    let mut args = TRACE.to_vec();
    args.push("--no-filter");
    let (ok, csv, err) = marc(&args);
    assert!(ok, "{err}");
    let out = std::env::temp_dir().join(format!("marc-cli-trace-{}.jsonl", std::process::id()));
    let path = out.to_str().expect("utf-8 path");
    args.extend(["--format", "jsonl", "--out", path]);
    let (ok, stdout, err) = marc(&args);
    assert!(ok, "{err}");
    assert!(
        stdout.starts_with(&format!("wrote 100 cycles of bolt-pick-place, seed 1000000, to {path}")),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&out).expect("trace written");
    let _ = std::fs::remove_file(&out);
    let objects: Vec<serde_json::Value> =
        text.lines().map(|l| serde_json::from_str(l).expect("a JSON object a line")).collect();
    let mut csv_lines = csv.lines();
    let header: Vec<&str> = csv_lines.next().expect("header").split(',').collect();
    let rows: Vec<&str> = csv_lines.filter(|l| !l.starts_with('#')).collect();
    assert_eq!(objects.len(), rows.len() + 1);
    for (object, row) in objects.iter().zip(&rows) {
        let map = object.as_object().expect("an object");
        let mut keys: Vec<&str> = map.keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut sorted = header.clone();
        sorted.sort_unstable();
        assert_eq!(keys, sorted, "the same columns");
        for (name, cell) in header.iter().zip(row.split(',')) {
            let v = &map[*name];
            let same = match v {
                serde_json::Value::String(s) => s == cell,
                serde_json::Value::Null => cell.is_empty() || cell == "inf",
                serde_json::Value::Number(n) => n.as_f64() == cell.parse::<f64>().ok(),
                serde_json::Value::Bool(b) => cell.parse::<bool>().ok() == Some(*b),
                other => panic!("{name}: an unexpected JSON value {other}"),
            };
            assert!(same, "{name}: {v} in JSON, {cell:?} in CSV");
        }
    }
    let outcome = &objects.last().expect("outcome line")["outcome"];
    let csv_outcome = outcome_of(csv.lines().last().expect("outcome").trim_start_matches("# outcome "));
    assert_eq!(outcome, &csv_outcome);
    assert_eq!(outcome["filter"], false);
}

#[test]
fn trace_refuses_bad_input_with_a_clear_message() {
    let task1 =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("policy-export/bundles/bolt-pick-place.bundle");
    let dir = std::env::temp_dir().join(format!("marc-cli-trace-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let garbage = dir.join("garbage.bundle");
    std::fs::write(&garbage, b"not a bundle at all").expect("write");
    let t1 = task1.to_str().expect("utf-8 path");
    let g = garbage.to_str().expect("utf-8 path");
    let cases: [(&[&str], String); 6] = [
        (&["trace", "--task", "juggling"], "unknown task \"juggling\"".into()),
        (&["trace", "--task", "beam-plate", "--mode", "wobbly"], "unknown mode \"wobbly\"".into()),
        (
            &["trace", "--task", "beam-plate", "--format", "xml"],
            "unknown format \"xml\" (csv or jsonl)".into(),
        ),
        (
            &["trace", "--task", "beam-plate", "--bundle", t1],
            format!("{t1} is a bundle for bolt-pick-place, not beam-plate"),
        ),
        (&["trace", "--task", "beam-plate", "--bundle", g], format!("error: {g}: ")),
        (
            &[
                "trace",
                "--task",
                "bolt-pick-place",
                "--max-time",
                "0.1",
                "--out",
                "/nonexistent/dir/trace.csv",
            ],
            "error: /nonexistent/dir/trace.csv: No such file or directory".into(),
        ),
    ];
    for (args, message) in cases {
        let (code, stdout, stderr) = marc_code(args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(&message), "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "{args:?}: {stdout}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn trace_of_task_4_shows_the_base_closing_in_on_the_handles() {
    let args = ["trace", "--task", "box-transport", "--mode", "kinematic", "--max-time", "3"];
    let (ok, csv, err) = marc(&args);
    assert!(ok, "{err}");
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let at = header.iter().position(|c| *c == "box_closing").expect("a box_closing column for task 4");
    let closing: Vec<bool> = lines.map(|l| l.split(',').nth(at) == Some("true")).collect();
    assert_eq!(closing.len(), 300);
    // The policy drives the base first; the controller closes in on the handles later.
    assert!(!closing[0] && closing.iter().any(|&c| c), "closing in at cycles {closing:?}");
}

/// `--policy`: the adversaries run through the CLI, are named in the JSON, command other bits
/// than the shipped networks, and an unknown name is refused with the choices.
#[test]
fn eval_runs_the_adversaries_in_place_of_the_networks() {
    let mut hashes = Vec::new();
    for policy in ["shipped", "zero", "random", "random-net"] {
        let json = std::env::temp_dir().join(format!("marc-cli-policy-{policy}-{}.json", std::process::id()));
        let j = json.to_str().expect("utf-8 path");
        let args = [
            "eval",
            "--task",
            "bolt-pick-place",
            "--episodes",
            "1",
            "--mode",
            "kinematic",
            "--max-time",
            "1",
            "--policy",
            policy,
            "--json",
            j,
        ];
        let (ok, out, err) = marc(&args);
        assert!(ok, "{err}");
        assert!(out.contains(&format!("policy {policy}")), "{out}");
        let table: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("eval json")).expect("eval JSON");
        assert_eq!(table[0]["policy"], policy);
        assert_eq!(table[0]["self_collisions_per_episode"], 0.0, "{policy}");
        hashes.push(table[0]["command_hash"].as_str().expect("hash").to_string());
        let _ = std::fs::remove_file(&json);
    }
    for (i, a) in hashes.iter().enumerate() {
        assert!(hashes[i + 1..].iter().all(|b| b != a), "{hashes:?}");
    }
    let (ok, _, err) = marc(&["eval", "--policy", "nonsense", "--episodes", "1"]);
    assert!(!ok);
    assert!(err.contains("random-net"), "{err}");
}

/// `marc eval --scene`: a variant scene is what the episodes run in (the paper's shared bolt
/// area draws other starts than the shipped lane), it is named in the header and the JSON, and
/// a scene for another task, or for `--task all`, is refused.
#[test]
fn eval_runs_a_variant_scene_and_refuses_one_for_another_task() {
    let variant =
        marc_sim::scene::shipped_scene_dir().join("variants").join("bolt-pick-place-shared-area.toml");
    let variant = variant.to_str().expect("utf-8 path");
    let dir = std::env::temp_dir().join(format!("marc-cli-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let hash_of = |scene: Option<&str>, name: &str| {
        let json = dir.join(name);
        let mut args = vec![
            "eval",
            "--task",
            "bolt-pick-place",
            "--episodes",
            "2",
            "--mode",
            "kinematic",
            "--max-time",
            "1",
        ];
        let json_arg = json.to_str().expect("utf-8 path").to_string();
        args.extend(["--json", json_arg.as_str()]);
        if let Some(s) = scene {
            args.extend(["--scene", s]);
        }
        let (ok, out, err) = marc(&args);
        assert!(ok, "{err}");
        assert_eq!(out.contains("scene "), scene.is_some(), "{out}");
        let rows: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
        assert_eq!(rows[0]["scene"].as_str(), scene, "{rows}");
        rows[0]["command_hash"].as_str().expect("hash").to_string()
    };
    assert_ne!(hash_of(None, "shipped.json"), hash_of(Some(variant), "variant.json"));
    let (ok, _, err) = marc(&["eval", "--task", "beam-plate", "--episodes", "1", "--scene", variant]);
    assert!(!ok && err.contains("is a scene for bolt-pick-place, not beam-plate"), "{err}");
    let (ok, _, err) = marc(&["eval", "--task", "all", "--episodes", "1", "--scene", variant]);
    assert!(!ok && err.contains("--scene is for one --task"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
