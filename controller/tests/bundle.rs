//! The bundle format: round trips for every task, every refusal with its location, and no
//! panic on corrupted, truncated or random bytes.

use marc_controller::bundle::{
    Bundle, BundleError, Dim, FORMAT_VERSION, HEADER_LEN, SCHEMA_HASH, crc32::crc32,
};
use marc_controller::policy::{ParamError, Tensor};
use marc_controller::task::{AgentRole, TaskId};
use proptest::prelude::*;

mod support {
    pub mod bundle_fixture;
    #[path = "../../../tests/support/seeded_rng.rs"]
    pub mod seeded_rng;
}
use support::bundle_fixture::{OwnedBundle, le_bytes};

fn parse(bytes: &[u8]) -> Result<Bundle<'_>, BundleError> {
    Bundle::parse(bytes)
}

/// Re-seals a payload edited in place: fixes the header's length and CRC.
fn reseal(bytes: &mut [u8]) {
    let len = (bytes.len() - HEADER_LEN) as u32;
    bytes[16..20].copy_from_slice(&len.to_le_bytes());
    let crc = crc32(&bytes[HEADER_LEN..]);
    bytes[20..24].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn every_task_round_trips() {
    for (k, task) in TaskId::ALL.into_iter().enumerate() {
        let owned = OwnedBundle::seeded(task, 100 + k as u64);
        let bytes = owned.to_bytes();
        let bundle = parse(&bytes).unwrap_or_else(|e| panic!("{task}: {e}"));
        assert_eq!(bundle.payload, owned.payload(), "{task}");
        // Zero-copy: the tensors point into the file.
        let range = bytes.as_ptr_range();
        for agent in &bundle.payload.agents {
            assert!(range.contains(&agent.params.as_ptr()));
        }
        println!("{task}: {} bytes, {} agents", bytes.len(), bundle.payload.agents.len());
    }
}

#[test]
fn schema_hash_is_pinned() {
    // Changing the payload layout must change SCHEMA (and this value): a deliberate decision,
    // because every existing bundle becomes unreadable.
    assert_eq!(SCHEMA_HASH, 0x4c34_bbd3, "schema hash changed: {SCHEMA_HASH:#010x}");
}

#[test]
fn header_errors_name_the_problem() {
    let good = OwnedBundle::seeded(TaskId::BoltPickPlace, 1).to_bytes();
    let mut b = good.clone();
    b[0] = b'X';
    assert!(matches!(parse(&b), Err(BundleError::BadMagic { found }) if found[0] == b'X'));
    let mut b = good.clone();
    b[8..10].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert_eq!(
        parse(&b),
        Err(BundleError::UnsupportedVersion { found: FORMAT_VERSION + 1, supported: FORMAT_VERSION })
    );
    let mut b = good.clone();
    b[10] = 1;
    assert_eq!(parse(&b), Err(BundleError::UnsupportedFlags { found: 1 }));
    let mut b = good.clone();
    b[12] ^= 0xFF;
    assert!(
        matches!(parse(&b), Err(BundleError::SchemaMismatch { expected, .. }) if expected == SCHEMA_HASH)
    );
    let mut b = good.clone();
    b.push(0);
    assert_eq!(
        parse(&b),
        Err(BundleError::TrailingBytes { declared: good.len(), available: good.len() + 1 })
    );
    let mut b = good.clone();
    let last = b.len() - 1;
    b[last] ^= 0x01;
    assert!(matches!(parse(&b), Err(BundleError::CrcMismatch { .. })));
    // Every truncation is refused as truncated (never a panic, never a partial bundle).
    for len in 0..good.len() {
        let needed = if len < HEADER_LEN { HEADER_LEN } else { good.len() };
        assert_eq!(
            parse(&good[..len]),
            Err(BundleError::Truncated { needed, available: len }),
            "length {len}"
        );
    }
}

#[test]
fn malformed_payload_with_a_valid_crc_is_refused() {
    let mut b = OwnedBundle::seeded(TaskId::BoltPickPlace, 2).to_bytes();
    // The task enum is the payload's first byte: 9 is no task.
    b[HEADER_LEN] = 9;
    reseal(&mut b);
    assert!(
        matches!(parse(&b), Err(BundleError::Malformed { reason }) if reason.contains("enum")),
        "{:?}",
        parse(&b)
    );
    // A payload cut short, re-sealed.
    let mut b = OwnedBundle::seeded(TaskId::BoltPickPlace, 2).to_bytes();
    b.truncate(b.len() - 10);
    reseal(&mut b);
    assert_eq!(parse(&b), Err(BundleError::Malformed { reason: "unexpected end of payload" }));
    // Extra bytes inside the sealed payload.
    let mut b = OwnedBundle::seeded(TaskId::BoltPickPlace, 2).to_bytes();
    b.extend_from_slice(&[0, 0, 0]);
    reseal(&mut b);
    assert_eq!(parse(&b), Err(BundleError::Malformed { reason: "bytes left over after the payload" }));
}

#[test]
fn content_errors_name_agent_tensor_and_index() {
    let base = OwnedBundle::seeded(TaskId::BoxTransport, 3);

    let mut o = base.clone();
    o.robot_model_hash ^= 1;
    assert!(matches!(parse(&o.to_bytes()), Err(BundleError::RobotModelMismatch { .. })));

    let mut o = base.clone();
    o.agents.swap(0, 1);
    assert_eq!(
        parse(&o.to_bytes()),
        Err(BundleError::WrongAgents {
            task: TaskId::BoxTransport,
            index: 0,
            expected: Some(AgentRole::Wheels),
            found: Some(AgentRole::LeftArm)
        })
    );
    let mut o = base.clone();
    o.agents.pop();
    assert_eq!(
        parse(&o.to_bytes()),
        Err(BundleError::WrongAgents {
            task: TaskId::BoxTransport,
            index: 2,
            expected: Some(AgentRole::RightArm),
            found: None
        })
    );
    let mut o = OwnedBundle::seeded(TaskId::BoltPickPlace, 3);
    o.agents.push(o.agents[0].clone());
    assert_eq!(
        parse(&o.to_bytes()),
        Err(BundleError::WrongAgents {
            task: TaskId::BoltPickPlace,
            index: 2,
            expected: None,
            found: Some(AgentRole::LeftArm)
        })
    );

    let mut o = base.clone();
    o.agents[1].hidden_width = 512;
    assert_eq!(
        parse(&o.to_bytes()),
        Err(BundleError::DimsMismatch {
            agent: AgentRole::LeftArm,
            dim: Dim::Hidden,
            expected: 64,
            found: 512
        })
    );
    let mut o = base.clone();
    o.agents[0].action_dim = 7;
    assert_eq!(
        parse(&o.to_bytes()),
        Err(BundleError::DimsMismatch { agent: AgentRole::Wheels, dim: Dim::Action, expected: 8, found: 7 })
    );
    let tensor = |agent, error| Err(BundleError::Tensor { agent, error });
    let mut o = base.clone();
    o.agents[2].obs_mean.truncate(4 * 63);
    assert_eq!(
        parse(&o.to_bytes()),
        tensor(
            AgentRole::RightArm,
            ParamError::WrongLength { tensor: Tensor::ObsMean, expected: 256, found: 252 }
        )
    );
    let mut o = base.clone();
    o.agents[0].params.extend_from_slice(&[0; 4]);
    assert!(matches!(
        parse(&o.to_bytes()),
        Err(BundleError::Tensor {
            agent: AgentRole::Wheels,
            error: ParamError::WrongLength { tensor: Tensor::MlpParams, .. }
        })
    ));

    // A NaN weight deep inside W2 of the right arm: found, with its tensor and index in it.
    let mut o = base.clone();
    let index = 64 * 64 + 64 + 123;
    o.agents[2].params[4 * index..4 * index + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(
        parse(&o.to_bytes()),
        tensor(AgentRole::RightArm, ParamError::NonFinite { tensor: Tensor::W2, index: 123 })
    );
    let mut o = base.clone();
    o.agents[1].params[0..4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    assert_eq!(
        parse(&o.to_bytes()),
        tensor(AgentRole::LeftArm, ParamError::NonFinite { tensor: Tensor::W1, index: 0 })
    );
    let mut o = base.clone();
    o.agents[0].obs_std[8..12].copy_from_slice(&0.0f32.to_le_bytes());
    assert_eq!(
        parse(&o.to_bytes()),
        tensor(AgentRole::Wheels, ParamError::NotPositive { tensor: Tensor::ObsStd, index: 2 })
    );
    // An arm may not be asked to move faster than its joint's speed limit.
    let mut o = base.clone();
    let too_fast = (marc_ik::LEFT_ARM.joints[3].velocity as f32) * 0.1 * 1.01;
    o.agents[1].action_scale[12..16].copy_from_slice(&too_fast.to_le_bytes());
    assert!(matches!(
        parse(&o.to_bytes()),
        Err(BundleError::ActionScaleTooLarge { agent: AgentRole::LeftArm, index: 3, value, .. }) if value == too_fast
    ));
    let mut o = base.clone();
    o.agents[0].action_scale = le_bytes(&[0.5, 0.5, 0.5, -0.5, 10.0, 10.0, 10.0, 10.0]);
    assert_eq!(
        parse(&o.to_bytes()),
        tensor(AgentRole::Wheels, ParamError::NotPositive { tensor: Tensor::ActionScale, index: 3 })
    );
}

#[test]
fn scalar_parameters_out_of_range_are_named() {
    let base = OwnedBundle::seeded(TaskId::BoltHandover, 4);
    type Edit = Box<dyn Fn(&mut OwnedBundle)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("control_period_s", Box::new(|o| o.control_period_s = 0.0)),
        ("control_period_s", Box::new(|o| o.control_period_s = f32::NAN)),
        ("decimation", Box::new(|o| o.decimation = 0)),
        ("decision period (control_period_s × decimation), s", Box::new(|o| o.decimation = 200)),
        ("filter.safety_distance_m", Box::new(|o| o.filter.safety_distance_m = -0.01)),
        ("filter.activation_distance_m", Box::new(|o| o.filter.activation_distance_m = 0.01)),
        ("filter.barrier_gamma", Box::new(|o| o.filter.barrier_gamma = 0.0)),
        ("filter.barrier_gamma", Box::new(|o| o.filter.barrier_gamma = 1.5)),
        ("filter.joint_margin_rad", Box::new(|o| o.filter.joint_margin_rad = f32::INFINITY)),
        ("filter.joint_acceleration_rad_s2", Box::new(|o| o.filter.joint_acceleration_rad_s2 = Some(-1.0))),
        ("filter.max_iterations", Box::new(|o| o.filter.max_iterations = 0)),
        ("phase.handover_distance_m", Box::new(|o| o.phase.handover_distance_m = 2.0)),
        ("phase.alignment_tolerance_m", Box::new(|o| o.phase.alignment_tolerance_m = 0.0)),
        ("phase.ik_speed_m_s", Box::new(|o| o.phase.ik_speed_m_s = f32::NAN)),
        ("phase.grasp_cycles", Box::new(|o| o.phase.grasp_cycles = 0)),
        ("phase.place_tolerance_m", Box::new(|o| o.phase.place_tolerance_m = 1.0)),
        ("phase.lift_height_m", Box::new(|o| o.phase.lift_height_m = -0.1)),
    ];
    for (name, edit) in cases {
        let mut o = base.clone();
        edit(&mut o);
        match parse(&o.to_bytes()) {
            Err(BundleError::OutOfRange { parameter, .. }) => assert_eq!(parameter, name),
            // The arm scales are checked against the decision period before the filter.
            Err(BundleError::ActionScaleTooLarge { .. }) if name.starts_with("decision") => {}
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn messages_say_what_and_where() {
    let mut o = OwnedBundle::seeded(TaskId::BeamPlate, 5);
    o.agents[1].obs_std[0..4].copy_from_slice(&(-1.0f32).to_le_bytes());
    let e = parse(&o.to_bytes()).expect_err("negative std");
    assert_eq!(e.to_string(), "right arm: tensor obs_std: value 0 must be > 0");
    let e = parse(&[0u8; 3]).expect_err("short");
    assert_eq!(e.to_string(), "bundle truncated: needs 24 bytes, has 3");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    /// Any byte flipped, with the CRC re-sealed so the decoder and the checks see it: a
    /// valid bundle or an error, never a panic.
    #[test]
    fn corrupted_resealed_bundles_never_panic(at in 0usize..100_000, value in any::<u8>(), cut in 0usize..64) {
        let mut b = OwnedBundle::seeded(TaskId::BoltPickPlace, 6).to_bytes();
        let at = HEADER_LEN + at % (b.len() - HEADER_LEN);
        b[at] = value;
        let keep = b.len() - cut.min(b.len() - HEADER_LEN);
        b.truncate(keep);
        reseal(&mut b);
        let _ = parse(&b);
    }

    /// Without re-sealing, every change of the payload is caught (by the CRC).
    #[test]
    fn unsealed_corruption_is_always_an_error(at in 0usize..100_000, flip in 1u8..=255) {
        let mut b = OwnedBundle::seeded(TaskId::BoxTransport, 7).to_bytes();
        let at = at % b.len();
        b[at] ^= flip;
        prop_assert!(parse(&b).is_err());
    }

    /// Random bytes, with and without a valid-looking header.
    #[test]
    fn random_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..600), header in any::<bool>()) {
        let mut b = body;
        if header && b.len() >= HEADER_LEN {
            b[..8].copy_from_slice(b"MARCBNDL");
            b[8..10].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
            b[10..12].copy_from_slice(&[0, 0]);
            b[12..16].copy_from_slice(&SCHEMA_HASH.to_le_bytes());
            reseal(&mut b);
        }
        prop_assert!(parse(&b).is_err());
    }
}
