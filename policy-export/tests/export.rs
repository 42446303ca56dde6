//! Checkpoint → bundle: every task exports and the controller accepts it; the controller's
//! policy path over the exported bytes gives the trainer's deterministic action bit for bit;
//! every refusal names what and where.

use marc_controller::Controller;
use marc_controller::bundle::{Bundle, BundleError, param_count};
use marc_controller::policy::{OBS_CLIP, Tensor, dot, tanh};
use marc_controller::task::{ARM_ACTION_DIM, AgentRole, OBS_DIM, POLICY_WIDTH, TaskId};
use marc_export::fixture::{seeded_checkpoint, seeded_checkpoint_with_hidden};
use marc_export::{AgentCheckpoint, Checkpoint, ExportError, export, read_checkpoint};
use marc_sim::rng::Rng;

mod support;
use support::controller_action;

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A scratch directory of this test process.
fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("marc-export-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn every_task_exports_and_the_controller_accepts_it() {
    for (k, task) in TaskId::ALL.into_iter().enumerate() {
        let checkpoint = seeded_checkpoint(task, 40 + k as u64);
        let bytes = export(&checkpoint).unwrap_or_else(|e| panic!("{task}: {e}"));
        let controller = Controller::from_bytes(&bytes).unwrap_or_else(|e| panic!("{task}: {e}"));
        assert_eq!(controller.task(), task);
        let bundle = Bundle::parse(&bytes).expect("parses");
        assert_eq!(bundle.payload.task, task);
        assert_eq!(bundle.payload.control_period_s, checkpoint.control_period_s);
        assert_eq!(bundle.payload.decimation, checkpoint.decimation);
        // The tensors are the checkpoint's, bit for bit, in the task's agent order.
        assert_eq!(bundle.payload.agents.len(), checkpoint.agents.len());
        for ((record, agent), &role) in
            bundle.payload.agents.iter().zip(&checkpoint.agents).zip(task.agents())
        {
            assert_eq!(record.role, role);
            assert_eq!(record.params, le_bytes(&agent.actor).as_slice());
            assert_eq!(record.obs_mean, le_bytes(&agent.obs_mean).as_slice());
            assert_eq!(record.obs_std, le_bytes(&agent.obs_std).as_slice());
            assert_eq!(record.action_scale, le_bytes(&agent.action_scale).as_slice());
        }
        // The sizes BUNDLE.md states (they depend only on the dimensions).
        let expected_len = if task == TaskId::BoxTransport { 107_295 } else { 71_379 };
        assert_eq!(bytes.len(), expected_len, "{task}");
        // Deterministic: the same checkpoint gives the same bytes.
        assert_eq!(export(&checkpoint).expect("again"), bytes);
        println!("{task}: {} bytes", bytes.len());
    }
}

/// The trainer's deterministic action, written out plainly from the checkpoint's f32 vectors:
/// `tanh(mean) · scale`, `mean` the MLP of `clamp((x − obs_mean) / obs_std, ±10)` with the
/// controller's `dot` and `tanh` (what `marc_sim::train::net` computes).
fn reference_action(agent: &AgentCheckpoint, out: usize, x: &[f32]) -> Vec<f32> {
    let (i, h) = (OBS_DIM, POLICY_WIDTH);
    let p = &agent.actor;
    let z: Vec<f32> = x
        .iter()
        .zip(&agent.obs_mean)
        .zip(&agent.obs_std)
        .map(|((&x, &m), &s)| ((x - m) / s).clamp(-OBS_CLIP, OBS_CLIP))
        .collect();
    let (w1, rest) = p.split_at(h * i);
    let (b1, rest) = rest.split_at(h);
    let (w2, rest) = rest.split_at(h * h);
    let (b2, rest) = rest.split_at(h);
    let (w3, b3) = rest.split_at(out * h);
    assert_eq!(b3.len(), out);
    let h1: Vec<f32> = (0..h).map(|j| tanh(dot(&w1[j * i..(j + 1) * i], &z) + b1[j])).collect();
    let h2: Vec<f32> = (0..h).map(|j| tanh(dot(&w2[j * h..(j + 1) * h], &h1) + b2[j])).collect();
    (0..out).map(|k| tanh(dot(&w3[k * h..(k + 1) * h], &h2) + b3[k]) * agent.action_scale[k]).collect()
}

#[test]
fn controller_policy_path_equals_the_trainers_deterministic_action_bit_for_bit() {
    const SAMPLES: usize = 2_000;
    let mut rng = Rng::new(2026);
    let (mut compared, mut clamped, mut worst) = (0usize, 0usize, 0.0f32);
    for (k, task) in TaskId::ALL.into_iter().enumerate() {
        let checkpoint = seeded_checkpoint(task, 7 + k as u64);
        let bytes = export(&checkpoint).expect("export");
        let bundle = Bundle::parse(&bytes).expect("parse");
        for (record, agent) in bundle.payload.agents.iter().zip(&checkpoint.agents) {
            for _ in 0..SAMPLES {
                let mut x = [0.0f32; OBS_DIM];
                x.iter_mut().for_each(|v| *v = rng.uniform(-3.0, 3.0) as f32);
                clamped += x
                    .iter()
                    .zip(&agent.obs_mean)
                    .zip(&agent.obs_std)
                    .filter(|((x, m), s)| ((**x - **m) / **s).abs() > OBS_CLIP)
                    .count();
                let want = reference_action(agent, record.role.action_dim(), &x);
                let got = controller_action(record, &x);
                for (w, g) in want.iter().zip(&got) {
                    worst = worst.max((w - g).abs());
                    assert_eq!(w.to_bits(), g.to_bits(), "{task} {}: {w} vs {g}", record.role);
                }
                compared += 1;
            }
        }
    }
    assert_eq!(compared, SAMPLES * 9);
    assert!(clamped > 0, "the ±10 clamp should be exercised");
    println!("{compared} observations compared bit for bit ({clamped} entries clamped), worst |Δ| {worst}");
}

#[test]
fn a_checkpoint_survives_json_bit_for_bit() {
    let dir = temp_dir("json");
    for task in TaskId::ALL {
        let checkpoint = seeded_checkpoint(task, 11);
        let path = dir.join(format!("{task}.json"));
        std::fs::write(&path, serde_json::to_string(&checkpoint).expect("json")).expect("write");
        let read = read_checkpoint(&path).expect("read");
        // Every f32 comes back with its bits (serde_json prints the shortest round-trip form).
        // (The f64 observation statistics are not exported and not compared: without
        // serde_json's `float_roundtrip` feature its f64 parsing is not always correctly rounded.)
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (a, b) in read.agents.iter().zip(&checkpoint.agents) {
            assert_eq!(a.role, b.role);
            for (x, y) in [
                (&a.actor, &b.actor),
                (&a.obs_mean, &b.obs_mean),
                (&a.obs_std, &b.obs_std),
                (&a.action_scale, &b.action_scale),
                (&a.log_std, &b.log_std),
                (&a.critic, &b.critic),
            ] {
                assert_eq!(bits(x), bits(y), "{task}");
            }
        }
        assert_eq!(read.control_period_s.to_bits(), checkpoint.control_period_s.to_bits());
        // So the bundles are the same bytes.
        assert_eq!(export(&read).expect("export"), export(&checkpoint).expect("export"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn export_err(checkpoint: &Checkpoint) -> ExportError {
    match export(checkpoint) {
        Ok(_) => panic!("exported a bad checkpoint"),
        Err(e) => e,
    }
}

#[test]
fn a_width_128_checkpoint_is_refused_with_the_widths() {
    let checkpoint = seeded_checkpoint_with_hidden(TaskId::BoltPickPlace, 1, 128);
    assert_eq!(checkpoint.agents[0].actor.len(), param_count(OBS_DIM, 128, ARM_ACTION_DIM));
    let e = export_err(&checkpoint);
    assert_eq!(e, ExportError::HiddenWidth { found: 128, compiled: 64 });
    assert_eq!(e.to_string(), "trained with width 128, the controller is compiled for 64 (POLICY_WIDTH)");
}

#[test]
fn a_nan_weight_is_refused_naming_agent_tensor_and_index() {
    let mut checkpoint = seeded_checkpoint(TaskId::BoltHandover, 2);
    // W2 starts after W1 [64][64] and b1 [64]: value 17 of W2 (row 0, column 17).
    let w2 = OBS_DIM * POLICY_WIDTH + POLICY_WIDTH;
    checkpoint.agents[1].actor[w2 + 17] = f32::NAN;
    let e = export_err(&checkpoint);
    assert!(
        matches!(e, ExportError::NonFinite { agent: AgentRole::RightArm, tensor: Tensor::W2, index: 17, actor_index: Some(a), value } if a == w2 + 17 && value.is_nan()),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "right arm: actor.w2[17] (actor[4177]) is NaN, not finite");

    // The last bias of the wheels, an infinite observation mean, a NaN action scale.
    let mut checkpoint = seeded_checkpoint(TaskId::BoxTransport, 2);
    let last = checkpoint.agents[0].actor.len() - 1;
    checkpoint.agents[0].actor[last] = f32::INFINITY;
    assert_eq!(
        export_err(&checkpoint).to_string(),
        format!("wheels: actor.b3[7] (actor[{last}]) is inf, not finite")
    );
    let mut checkpoint = seeded_checkpoint(TaskId::BoxTransport, 2);
    checkpoint.agents[2].obs_mean[5] = f32::NEG_INFINITY;
    assert_eq!(export_err(&checkpoint).to_string(), "right arm: obs_mean[5] is -inf, not finite");
    let mut checkpoint = seeded_checkpoint(TaskId::BoxTransport, 2);
    checkpoint.agents[1].action_scale[6] = f32::NAN;
    assert!(matches!(
        export_err(&checkpoint),
        ExportError::NonFinite {
            agent: AgentRole::LeftArm,
            tensor: Tensor::ActionScale,
            index: 6,
            actor_index: None,
            ..
        }
    ));
}

#[test]
fn structural_errors_name_what_and_where() {
    let good = seeded_checkpoint(TaskId::BoltPickPlace, 3);

    let mut c = good.clone();
    c.task = "bolt-juggling".into();
    assert_eq!(export_err(&c), ExportError::UnknownTask { name: "bolt-juggling".into() });
    assert!(export_err(&c).to_string().contains("\"bolt-juggling\" (tasks: bolt-pick-place, beam-plate"));

    let mut c = good.clone();
    c.format = 2;
    assert_eq!(export_err(&c), ExportError::UnsupportedFormat { found: 2, supported: 1 });

    // Agents in the wrong order, one missing, one extra, a misspelt role.
    let mut c = good.clone();
    c.agents.swap(0, 1);
    assert_eq!(
        export_err(&c).to_string(),
        "task bolt-pick-place: agent 0 should be left arm, the checkpoint has \"right arm\""
    );
    let mut c = good.clone();
    c.agents.pop();
    assert_eq!(
        export_err(&c),
        ExportError::WrongAgents {
            task: TaskId::BoltPickPlace,
            index: 1,
            expected: Some(AgentRole::RightArm),
            found: None
        }
    );
    let mut c = good.clone();
    c.agents.push(c.agents[0].clone());
    assert_eq!(
        export_err(&c).to_string(),
        "task bolt-pick-place: agent 2 should be nothing (the task has 2 agents), the checkpoint has \"left arm\""
    );
    let mut box_task = seeded_checkpoint(TaskId::BoxTransport, 3);
    box_task.agents[0].role = "wheel".into();
    assert!(matches!(
        export_err(&box_task),
        ExportError::WrongAgents { index: 0, expected: Some(AgentRole::Wheels), found: Some(ref f), .. } if f == "wheel"
    ));

    let mut c = good.clone();
    c.obs_dim = 70;
    assert_eq!(export_err(&c), ExportError::ObsDim { found: 70, compiled: 64 });

    // Tensor lengths.
    let mut c = good.clone();
    c.agents[1].actor.pop();
    let expected = param_count(OBS_DIM, POLICY_WIDTH, ARM_ACTION_DIM);
    assert_eq!(
        export_err(&c),
        ExportError::TensorLength {
            agent: AgentRole::RightArm,
            tensor: Tensor::MlpParams,
            expected,
            found: expected - 1
        }
    );
    assert_eq!(export_err(&c).to_string(), "right arm: actor has 8774 values, expected 8775");
    let mut c = good.clone();
    c.agents[0].obs_std.truncate(60);
    assert_eq!(export_err(&c).to_string(), "left arm: obs_std has 60 values, expected 64");
    let mut c = good.clone();
    c.agents[0].action_scale.push(0.1);
    assert_eq!(export_err(&c).to_string(), "left arm: action_scale has 8 values, expected 7");
}

#[test]
fn value_errors_name_agent_tensor_and_index() {
    let good = seeded_checkpoint(TaskId::BeamPlate, 4);

    let mut c = good.clone();
    c.agents[0].obs_std[9] = 0.0;
    assert_eq!(
        export_err(&c),
        ExportError::NotPositive { agent: AgentRole::LeftArm, tensor: Tensor::ObsStd, index: 9, value: 0.0 }
    );
    assert_eq!(export_err(&c).to_string(), "left arm: obs_std[9] = 0 must be > 0");
    let mut c = good.clone();
    c.agents[1].action_scale[2] = -0.01;
    assert_eq!(export_err(&c).to_string(), "right arm: action_scale[2] = -0.01 must be > 0");

    // Larger than the speed limit allows over a decision (the controller's check): joint 4 of
    // the right arm moves at most 75 °/s, 0.1309 rad per 0.1 s decision.
    let mut c = good.clone();
    c.agents[1].action_scale[3] = 0.2;
    let e = export_err(&c);
    assert!(
        matches!(e, ExportError::ActionScaleTooLarge { agent: AgentRole::RightArm, index: 3, value, max } if value == 0.2 && (max - 0.130_9).abs() < 1e-4),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("right arm: action_scale[3] = 0.2 exceeds the joint's speed limit × the decision period, rad: 0.1308"), "{e}");
    let mut c = seeded_checkpoint(TaskId::BoxTransport, 4);
    c.agents[0].action_scale[5] = 80.0;
    assert!(
        export_err(&c)
            .to_string()
            .starts_with("wheels: action_scale[5] = 80 exceeds the wheel-speed limit, rad/s: 50")
    );

    // Timing the controller refuses: its error, wrapped.
    let mut c = good.clone();
    c.control_period_s = 0.5;
    let e = export_err(&c);
    assert!(
        matches!(e, ExportError::Bundle(BundleError::OutOfRange { parameter: "control_period_s", .. })),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "the controller refuses the bundle: control_period_s = 0.5 is outside [0.0005, 0.1]"
    );
    let mut c = good.clone();
    c.decimation = 0;
    assert!(matches!(
        export_err(&c),
        ExportError::Bundle(BundleError::OutOfRange { parameter: "decimation", .. })
    ));
}

#[test]
fn read_checkpoint_locates_file_and_json_errors() {
    let dir = temp_dir("read");
    let missing = dir.join("missing.json");
    let e = read_checkpoint(&missing).expect_err("no file");
    assert!(matches!(e, ExportError::Io { ref path, .. } if path == &missing), "{e:?}");
    assert!(e.to_string().starts_with(&missing.display().to_string()), "{e}");

    // A syntax error on line 3.
    let path = dir.join("broken.json");
    std::fs::write(&path, "{\n  \"format\": 1,\n  \"task\": bolt\n}").expect("write");
    let e = read_checkpoint(&path).expect_err("broken");
    assert!(matches!(e, ExportError::Json { line: 3, column: 11, .. }), "{e:?}");
    assert!(e.to_string().starts_with(&format!("{}:3:11: not a valid checkpoint", path.display())), "{e}");
    assert!(!e.to_string().contains(" at line "), "the location once: {e}");

    // A wrong type deep inside: located too.
    let mut value = serde_json::to_value(seeded_checkpoint(TaskId::BoltPickPlace, 5)).expect("value");
    value["agents"][1]["obs_std"][3] = serde_json::Value::String("one".into());
    let path = dir.join("typed.json");
    std::fs::write(&path, serde_json::to_string_pretty(&value).expect("json")).expect("write");
    let e = read_checkpoint(&path).expect_err("wrong type");
    assert!(matches!(e, ExportError::Json { line, .. } if line > 1), "{e:?}");
    assert!(e.to_string().contains("invalid type: string \"one\""), "{e}");

    // Another format version with another layout: named as such.
    let path = dir.join("v2.json");
    std::fs::write(&path, "{\"format\": 2, \"policies\": []}").expect("write");
    assert_eq!(read_checkpoint(&path), Err(ExportError::UnsupportedFormat { found: 2, supported: 1 }));
    let mut v2 = seeded_checkpoint(TaskId::BoltPickPlace, 5);
    v2.format = 2;
    std::fs::write(&path, serde_json::to_string(&v2).expect("json")).expect("write");
    assert_eq!(read_checkpoint(&path), Err(ExportError::UnsupportedFormat { found: 2, supported: 1 }));
    let _ = std::fs::remove_dir_all(&dir);
}
