//! `wire::Responder`, the controller's end of a HIL link: the commands it sends are
//! `Controller::step`'s, bit for bit; a reset resets the controller and is answered; a hold
//! changes nothing; frames of the wrong kind and garbage are not answered.

use marc_controller::frames::{Faults, SensorFrame};
use marc_controller::selftest;
use marc_controller::wire::{
    Decoder, MAX_ENCODED_LEN, Message, Responder, Served, encode_command, encode_reset, encode_sensor,
};
use marc_controller::{CommandFrame, Controller};
use marc_ik::{ArmModel, LEFT_ARM};

const GOLDEN_TWO_ARM: &[u8] = include_bytes!("data/golden-bolt-pick-place.bundle");

/// Feeds `bytes` to `responder` and decodes everything it sends back.
fn serve(responder: &mut Responder, controller: &mut Controller<'_>, bytes: &[u8]) -> Vec<Message> {
    let mut out = [0u8; MAX_ENCODED_LEN];
    let mut plant = Decoder::new();
    let mut answers = Vec::new();
    for &b in bytes {
        if let Some(Served::Command { len, .. } | Served::Reset { len }) =
            responder.push(b, controller, &mut out)
        {
            plant.push_bytes(&out[..len], |r| answers.push(r.expect("the answer decodes").message));
        }
    }
    answers
}

fn sensor_bytes(sequence: u32, frame: &SensorFrame) -> Vec<u8> {
    let mut tx = [0u8; MAX_ENCODED_LEN];
    let n = encode_sensor(sequence, frame, &mut tx).expect("encode");
    tx[..n].to_vec()
}

fn reset_bytes(sequence: u32) -> Vec<u8> {
    let mut tx = [0u8; MAX_ENCODED_LEN];
    let n = encode_reset(sequence, &mut tx).expect("encode");
    tx[..n].to_vec()
}

/// `cycles` cycles of a kinematic loop (each command's targets are the next frame's joint
/// angles) through the wire, link sequence numbers from `link_sequence`, checked against a
/// directly stepped controller; returns the hash.
fn run_through_wire(
    responder: &mut Responder,
    wired: &mut Controller<'_>,
    direct: &mut Controller<'_>,
    link_sequence: u32,
    cycles: u32,
) -> u64 {
    let left = ArmModel::<f32>::new(&LEFT_ARM).expect("arm");
    let mut frame = selftest::first_frame(wired.task(), &left);
    let mut hash = selftest::FNV64_START;
    for k in 0..cycles {
        let answers = serve(responder, wired, &sensor_bytes(link_sequence + k, &frame));
        let expected = direct.step(&frame);
        let [Message::Command(got)] = answers[..] else { panic!("cycle {k}: {answers:?}") };
        assert_eq!(selftest::hash_command(0, &got), selftest::hash_command(0, &expected), "cycle {k}");
        hash = selftest::hash_command(hash, &got);
        frame.arm_q = got.arm_q_target;
        frame.arm_qdot = got.arm_qdot;
        frame.sequence += 1;
        frame.timestamp_us += 10_000;
    }
    hash
}

#[test]
fn commands_are_the_controllers_and_a_reset_starts_over() {
    let mut wired = Controller::from_bytes(GOLDEN_TWO_ARM).expect("bundle");
    let mut direct = Controller::from_bytes(GOLDEN_TWO_ARM).expect("bundle");
    let mut responder = Responder::new();
    let first = run_through_wire(&mut responder, &mut wired, &mut direct, 0, 200);
    // Reset over the wire: answered with a reset, and the same run gives the same bits (the
    // plant's link sequence goes on counting across the reset).
    assert_eq!(serve(&mut responder, &mut wired, &reset_bytes(200)), [Message::Reset]);
    direct.reset();
    assert_eq!(run_through_wire(&mut responder, &mut wired, &mut direct, 201, 200), first);
    let stats = responder.stats();
    assert_eq!((stats.decoded, stats.total_dropped(), stats.missing, stats.out_of_order), (401, 0, 0, 0));
}

#[test]
fn a_hold_answers_the_last_frame_and_changes_nothing() {
    let mut held = Controller::from_bytes(GOLDEN_TWO_ARM).expect("bundle");
    let mut plain = Controller::from_bytes(GOLDEN_TWO_ARM).expect("bundle");
    let mut responder = Responder::new();
    let mut out = [0u8; MAX_ENCODED_LEN];
    assert_eq!(responder.hold(&held, Faults::STALE_TIMESTAMP, &mut out), None, "nothing to hold yet");
    let left = ArmModel::<f32>::new(&LEFT_ARM).expect("arm");
    let frame = selftest::first_frame(held.task(), &left);
    serve(&mut responder, &mut held, &sensor_bytes(0, &frame));
    plain.step(&frame);
    let Some(Served::Command { len, faults }) = responder.hold(&held, Faults::STALE_TIMESTAMP, &mut out)
    else {
        panic!("a hold after a frame")
    };
    assert_eq!(faults, Faults::STALE_TIMESTAMP);
    let mut plant = Decoder::new();
    let mut hold = None::<CommandFrame>;
    plant.push_bytes(&out[..len], |r| {
        if let Ok(f) = r
            && let Message::Command(c) = f.message
        {
            hold = Some(c);
        }
    });
    let hold = hold.expect("the hold decodes");
    assert_eq!(hold.sequence, frame.sequence, "it answers the last frame");
    assert!(hold.status.faults.forces_hold() && hold.arm_qdot.iter().flatten().all(|&v| v == 0.0));
    assert_eq!(hold.arm_q_target, frame.arm_q, "stay where the arms are");
    // The next frame gives what a controller that never held gives.
    let mut next = frame;
    next.sequence += 1;
    next.timestamp_us += 10_000;
    let answers = serve(&mut responder, &mut held, &sensor_bytes(1, &next));
    let [Message::Command(got)] = answers[..] else { panic!("{answers:?}") };
    assert_eq!(selftest::hash_command(0, &got), selftest::hash_command(0, &plain.step(&next)));
}

#[test]
fn command_frames_and_garbage_are_not_answered() {
    let mut controller = Controller::from_bytes(GOLDEN_TWO_ARM).expect("bundle");
    let mut responder = Responder::new();
    let mut tx = [0u8; MAX_ENCODED_LEN];
    let n = encode_command(0, &CommandFrame::default(), &mut tx).expect("encode");
    let mut out = [0u8; MAX_ENCODED_LEN];
    let served: Vec<Served> =
        tx[..n].iter().filter_map(|&b| responder.push(b, &mut controller, &mut out)).collect();
    assert_eq!(served, [Served::Ignored]);
    let garbage = [0x00, 0x13, 0x37, 0x42, 0x00];
    let served: Vec<Served> =
        garbage.iter().filter_map(|&b| responder.push(b, &mut controller, &mut out)).collect();
    assert!(matches!(served[..], [Served::Dropped(_)]), "{served:?}");
}
