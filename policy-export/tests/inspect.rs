//! `inspect`: a good bundle's report, and corrupted bundles still reported as far as they read,
//! with the controller's error.

use marc_controller::bundle::{
    Bundle, BundleError, FORMAT_VERSION, FilterParams, HEADER_LEN, PhaseParams, SCHEMA_HASH,
    SHIPPED_ROBOT_MODEL_HASH, bundle_len, crc32::crc32, write_bundle,
};
use marc_controller::task::{AgentRole, TaskId};
use marc_export::fixture::seeded_checkpoint;
use marc_export::{Refusal, export, inspect};
use marc_sim::rng::Rng;

fn bundle(task: TaskId) -> Vec<u8> {
    export(&seeded_checkpoint(task, 21)).expect("export")
}

#[test]
fn a_good_bundle_reports_header_contents_and_acceptance() {
    let bytes = bundle(TaskId::BoxTransport);
    let inspection = inspect(&bytes).expect("accepted");
    let h = &inspection.header;
    assert_eq!(h.file_len, bytes.len());
    assert_eq!(h.magic, Some(*b"MARCBNDL"));
    assert_eq!(
        (h.format_version, h.flags, h.schema_hash),
        (Some(FORMAT_VERSION), Some(0), Some(SCHEMA_HASH))
    );
    assert_eq!(h.payload_len, Some((bytes.len() - HEADER_LEN) as u32));
    assert_eq!(h.crc_stored, Some(crc32(&bytes[HEADER_LEN..])));
    assert_eq!(
        (h.magic_ok(), h.version_ok(), h.flags_ok(), h.schema_ok()),
        (Some(true), Some(true), Some(true), Some(true))
    );
    assert_eq!((h.length_ok(), h.crc_ok()), (Some(true), Some(true)));

    let c = &inspection.contents;
    let checkpoint = seeded_checkpoint(TaskId::BoxTransport, 21);
    assert_eq!(c.task, TaskId::BoxTransport);
    assert!(c.shipped_robot);
    assert_eq!(c.robot_model_hash, SHIPPED_ROBOT_MODEL_HASH);
    assert_eq!((c.control_period_s, c.decimation), (0.01, 10));
    assert_eq!(c.filter, FilterParams::DEFAULT);
    assert_eq!(c.phase, PhaseParams::DEFAULT);
    let roles: Vec<AgentRole> = c.agents.iter().map(|a| a.role).collect();
    assert_eq!(roles, TaskId::BoxTransport.agents());
    for (a, ck) in c.agents.iter().zip(&checkpoint.agents) {
        assert_eq!((a.obs_dim, a.hidden_width, a.action_dim as usize), (64, 64, a.role.action_dim()));
        assert_eq!(a.param_count, ck.actor.len());
        let min = ck.obs_std.iter().copied().fold(f32::INFINITY, f32::min);
        assert_eq!(a.obs_std_range.0, min);
        assert_eq!(a.action_scale, ck.action_scale);
    }

    let report = inspection.to_string();
    println!("{report}");
    for needle in [
        "magic            \"MARCBNDL\" ok",
        "schema hash      0x4c34bbd3 ok",
        "payload CRC-32   stored 0x",
        "task             box-transport (agents: wheels, left arm, right arm)",
        "the shipped robot's",
        "a decision every 0.1 s",
        "agent 0: wheels",
        "64 → 64 → 64 → 8, 8840 parameters (35360 bytes)",
        "action_scale   steer 0.5 0.5 0.5 0.5 rad, speed 10 10 10 10 rad/s",
        "agent 2: right arm",
        "rad per decision step",
        "safety filter    d_safe 0.02 m",
        "phase machine    hand-over 0.1 m",
        "verdict: accepted by the controller",
    ] {
        assert!(report.contains(needle), "missing {needle:?} in\n{report}");
    }
}

#[test]
fn a_flipped_payload_byte_is_reported_as_a_crc_mismatch_with_the_header() {
    let good = bundle(TaskId::BoltPickPlace);
    let mut bytes = good.clone();
    bytes[HEADER_LEN + 5_000] ^= 0x10;
    let e = inspect(&bytes).expect_err("corrupt");
    let stored = crc32(&good[HEADER_LEN..]);
    let computed = crc32(&bytes[HEADER_LEN..]);
    assert_eq!(e.refusal, Refusal::Bundle(BundleError::CrcMismatch { stored, computed }));
    assert_eq!(e.header.crc_ok(), Some(false));
    assert_eq!(e.header.magic_ok(), Some(true));
    assert!(e.contents.is_none());
    assert!(e.to_string().contains("does not match the header's"), "{e}");
    let report = e.report().to_string();
    println!("{report}");
    assert!(report.contains(&format!("stored {stored:#010x}, computed {computed:#010x} WRONG")), "{report}");
    assert!(report.contains("magic            \"MARCBNDL\" ok"), "{report}");
    assert!(report.contains("verdict: REFUSED: payload CRC-32"), "{report}");
}

#[test]
fn a_truncated_bundle_is_reported_as_far_as_it_reads() {
    let good = bundle(TaskId::BeamPlate);
    let cut = &good[..good.len() - 100];
    let e = inspect(cut).expect_err("truncated");
    assert_eq!(
        e.refusal,
        Refusal::Bundle(BundleError::Truncated { needed: good.len(), available: cut.len() })
    );
    assert_eq!(e.header.length_ok(), Some(false));
    let report = e.report().to_string();
    assert!(
        report.contains(&format!(
            "{} bytes declared, {} present WRONG",
            good.len() - HEADER_LEN,
            cut.len() - HEADER_LEN
        )),
        "{report}"
    );
    assert!(report.contains("(over the"), "{report}");

    // Inside the header: the fields that fit are read, the rest are missing.
    let e = inspect(&good[..10]).expect_err("truncated header");
    assert_eq!(e.refusal, Refusal::Bundle(BundleError::Truncated { needed: HEADER_LEN, available: 10 }));
    assert_eq!((e.header.magic_ok(), e.header.format_version, e.header.flags), (Some(true), Some(1), None));
    assert_eq!((e.header.crc_stored, e.header.crc_computed, e.header.crc_ok()), (None, None, None));
    let report = e.report().to_string();
    println!("{report}");
    assert!(report.contains("format version   1 ok"), "{report}");
    assert!(report.contains("flags            (not in the file)"), "{report}");
    assert!(report.contains("verdict: REFUSED: bundle truncated: needs 24 bytes, has 10"), "{report}");

    // No length, in the header or the payload, panics.
    for len in (0..HEADER_LEN + 8).chain((HEADER_LEN + 8..good.len()).step_by(97)) {
        assert!(inspect(&good[..len]).is_err(), "length {len}");
    }
}

#[test]
fn header_errors_are_named() {
    let good = bundle(TaskId::BoltPickPlace);
    let mut b = good.clone();
    b[..8].copy_from_slice(b"PK\x03\x04zip!");
    let e = inspect(&b).expect_err("magic");
    assert!(matches!(e.refusal, Refusal::Bundle(BundleError::BadMagic { .. })));
    assert!(e.report().to_string().contains("WRONG"));
    let mut b = good.clone();
    b[8] = 7;
    let report = inspect(&b).expect_err("version").report().to_string();
    assert!(report.contains("format version   7 WRONG (this reader: 1)"), "{report}");
    let mut b = good.clone();
    b[13] ^= 0xFF;
    let report = inspect(&b).expect_err("schema").report().to_string();
    assert!(report.contains("WRONG (this reader: 0x4c34bbd3)"), "{report}");
    let mut b = good;
    b.push(0);
    let e = inspect(&b).expect_err("trailing");
    assert!(matches!(e.refusal, Refusal::Bundle(BundleError::TrailingBytes { .. })));
}

#[test]
fn a_bundle_for_another_robot_is_refused_but_its_contents_are_shown() {
    let good = bundle(TaskId::BoltHandover);
    let mut payload = Bundle::parse(&good).expect("good").payload;
    payload.robot_model_hash ^= 0x5A5A;
    let mut bytes = vec![0; bundle_len(&payload).expect("len")];
    let n = write_bundle(&payload, &mut bytes).expect("write");
    bytes.truncate(n);
    let e = inspect(&bytes).expect_err("other robot");
    assert!(matches!(e.refusal, Refusal::Bundle(BundleError::RobotModelMismatch { .. })));
    let contents = e.contents.as_ref().expect("contents");
    assert!(!contents.shipped_robot);
    assert_eq!(contents.task, TaskId::BoltHandover);
    let report = e.report().to_string();
    assert!(report.contains("NOT the shipped robot's"), "{report}");
    assert!(report.contains("verdict: REFUSED: bundle is for robot model"), "{report}");
}

#[test]
fn random_bytes_and_random_corruptions_give_errors_not_panics() {
    let good = bundle(TaskId::BoltPickPlace);
    let mut rng = Rng::new(99);
    for round in 0..300 {
        let mut b = good.clone();
        for _ in 0..1 + round % 4 {
            let at = (rng.next_u64() % b.len() as u64) as usize;
            b[at] ^= 1 + (rng.next_u64() % 255) as u8;
        }
        assert!(inspect(&b).is_err(), "round {round}");
        let len = (rng.next_u64() % 200) as usize;
        let noise: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        assert!(inspect(&noise).is_err());
    }
}
