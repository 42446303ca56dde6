//! The wire format against its spec (`controller/WIRE.md`): byte-exact examples, and proptests
//! of round trips, noise between frames, corruption and random bytes.

use marc_controller::frames::{CommandFrame, SensorFrame};
use marc_controller::wire::{
    DropReason, Frame, MAX_ENCODED_LEN, Message, decode::Decoder, encode, encode_command, encode_reset,
    encode_sensor,
};
use proptest::prelude::*;

// The examples of WIRE.md, byte for byte.
const RESET_HEX: &str = "00 05 4d 57 01 03 01 01 01 05 19 76 34 bd 00";
const DEFAULT_COMMAND_HEX: &str = "
00 06 4d 57 01 02 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 05 6d 1e 7b 72 00
";
const SMALL_SENSOR_HEX: &str = "
00 06 4d 57 01 01 02 01 01 05 02 a0 8d 06 01 01
01 01 01 01 02 3f 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 03 80 bf 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 03 80 3f 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 01 01
01 01 01 01 01 01 01 01 01 01 01 01 01 01 05 4a
64 e2 4e 00
";

fn small_sensor() -> SensorFrame {
    let mut f = SensorFrame { sequence: 2, timestamp_us: 100_000, ..Default::default() };
    f.arm_q[0][1] = 0.5;
    f.arm_q[1][3] = -1.0;
    f.objects[0].rotation = [1.0, 0.0, 0.0, 0.0];
    f
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ")
}

fn unhex(text: &str) -> Vec<u8> {
    text.split_whitespace().map(|t| u8::from_str_radix(t, 16).expect("hex byte")).collect()
}

fn encoded(sequence: u32, message: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let n = encode(sequence, message, &mut buf).expect("fits");
    buf[..n].to_vec()
}

/// The examples: name in WIRE.md, link sequence, message, pinned hex.
fn examples() -> [(&'static str, u32, Message, &'static str); 3] {
    [
        ("reset", 0, Message::Reset, RESET_HEX),
        ("default-command", 1, Message::Command(CommandFrame::default()), DEFAULT_COMMAND_HEX),
        ("small-sensor", 2, Message::Sensor(small_sensor()), SMALL_SENSOR_HEX),
    ]
}

/// The hex block after `<!-- wire-example: NAME -->` in WIRE.md.
fn spec_example(spec: &str, name: &str) -> Vec<u8> {
    let marker = format!("<!-- wire-example: {name} -->");
    let after = spec.split_once(&marker).unwrap_or_else(|| panic!("WIRE.md has no {marker}")).1;
    let block = after.split_once("```text").expect("a text block after the marker").1;
    unhex(block.split_once("```").expect("closed block").0)
}

#[test]
fn examples_are_byte_exact() {
    for (name, sequence, message, pinned) in examples() {
        let bytes = encoded(sequence, &message);
        assert_eq!(hex(&bytes), hex(&unhex(pinned)), "{name}");
        let mut d = Decoder::new();
        let mut out = Vec::new();
        d.push_bytes(&bytes, |r| out.push(r));
        assert_eq!(out, vec![Ok(Frame { sequence, message })], "{name}");
    }
}

#[test]
fn wire_md_examples_match_the_code() {
    let spec = include_str!("../WIRE.md");
    for (name, sequence, message, _) in examples() {
        assert_eq!(
            hex(&spec_example(spec, name)),
            hex(&encoded(sequence, &message)),
            "WIRE.md example {name}"
        );
    }
}

fn f32s<const N: usize>(bits: &mut impl Iterator<Item = u32>) -> [f32; N] {
    core::array::from_fn(|_| f32::from_bits(bits.next().unwrap_or(0)))
}

/// Any sensor frame: any float bits (NaN payloads included), any integers.
fn any_sensor() -> impl Strategy<Value = SensorFrame> {
    (any::<u32>(), any::<u64>(), proptest::collection::vec(any::<u32>(), 80), any::<u8>()).prop_map(
        |(sequence, timestamp_us, bits, obstacle_count)| {
            let mut b = bits.into_iter();
            let mut f = SensorFrame { sequence, timestamp_us, obstacle_count, ..Default::default() };
            f.arm_q = [f32s(&mut b), f32s(&mut b)];
            f.arm_qdot = [f32s(&mut b), f32s(&mut b)];
            f.wheels = f32s(&mut b);
            for o in &mut f.objects {
                o.position = f32s(&mut b);
                o.rotation = f32s(&mut b);
            }
            f.targets = [f32s(&mut b), f32s(&mut b)];
            for o in &mut f.obstacles {
                o.center = f32s(&mut b);
                o.half_extents = f32s(&mut b);
                o.yaw = f32s::<1>(&mut b)[0];
            }
            f
        },
    )
}

fn any_command() -> impl Strategy<Value = CommandFrame> {
    (
        any::<u32>(),
        proptest::collection::vec(any::<u32>(), 37),
        any::<[bool; 2]>(),
        any::<([u8; 2], bool, [u8; 3], u16, bool, u32)>(),
    )
        .prop_map(
            |(
                sequence,
                bits,
                gripper_closed,
                (phases, policy_step, bytes, iterations, intervened, faults),
            )| {
                let mut b = bits.into_iter();
                let mut c = CommandFrame { sequence, gripper_closed, ..Default::default() };
                c.arm_q_target = [f32s(&mut b), f32s(&mut b)];
                c.arm_qdot = [f32s(&mut b), f32s(&mut b)];
                c.wheels = f32s(&mut b);
                let s = &mut c.status;
                (s.phases, s.policy_step, s.iterations, s.intervened) =
                    (phases, policy_step, iterations, intervened);
                [s.filter_outcome, s.active_constraints, s.pairs_in_qp] = bytes;
                s.smallest_distance_m = f32s::<1>(&mut b)[0];
                s.faults = marc_controller::Faults(faults);
                c
            },
        )
}

fn any_message() -> impl Strategy<Value = Message> {
    prop_oneof![
        any_sensor().prop_map(Message::Sensor),
        any_command().prop_map(Message::Command),
        Just(Message::Reset)
    ]
}

/// Decodes a whole stream: frames (re-encoded, so NaN bits compare) and drops.
fn decode_stream(bytes: &[u8]) -> (Vec<Vec<u8>>, Vec<DropReason>, Decoder) {
    let mut d = Decoder::new();
    let (mut frames, mut drops) = (Vec::new(), Vec::new());
    d.push_bytes(bytes, |r| match r {
        Ok(f) => frames.push(encoded(f.sequence, &f.message)),
        Err(e) => drops.push(e),
    });
    (frames, drops, d)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, .. ProptestConfig::default() })]

    #[test]
    fn round_trip_sensor(sequence in any::<u32>(), frame in any_sensor()) {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_sensor(sequence, &frame, &mut buf).unwrap();
        let (frames, drops, d) = decode_stream(&buf[..n]);
        prop_assert_eq!(frames, vec![buf[..n].to_vec()]);
        prop_assert!(drops.is_empty());
        prop_assert_eq!(d.stats().decoded, 1);
    }

    #[test]
    fn round_trip_command(sequence in any::<u32>(), frame in any_command()) {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_command(sequence, &frame, &mut buf).unwrap();
        let mut d = Decoder::new();
        let mut out = Vec::new();
        d.push_bytes(&buf[..n], |r| out.push(r));
        prop_assert_eq!(out.len(), 1);
        let Ok(Frame { sequence: s, message: Message::Command(c) }) = out[0] else {
            return Err(TestCaseError::fail(format!("{:?}", out[0])));
        };
        prop_assert_eq!(s, sequence);
        // Bit for bit, NaN payloads included.
        let bits = |c: &CommandFrame| {
            c.arm_q_target.iter().chain(&c.arm_qdot).flatten().chain(&c.wheels).map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        prop_assert_eq!(bits(&c), bits(&frame));
        prop_assert_eq!(c.status.smallest_distance_m.to_bits(), frame.status.smallest_distance_m.to_bits());
        prop_assert_eq!((c.sequence, c.gripper_closed, c.status.faults), (frame.sequence, frame.gripper_closed, frame.status.faults));
    }

    /// Noise of any bytes before, between and after frames: every frame decodes, in order.
    #[test]
    fn every_frame_survives_noise_between_frames(
        messages in proptest::collection::vec(any_message(), 1..6),
        noise in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..80), 7),
        first in any::<u32>(),
    ) {
        let mut stream = noise[6].clone();
        let mut sent = Vec::new();
        for (i, m) in messages.iter().enumerate() {
            let bytes = encoded(first.wrapping_add(i as u32), m);
            stream.extend_from_slice(&bytes);
            stream.extend_from_slice(&noise[i]);
            sent.push(bytes);
        }
        let (frames, _, d) = decode_stream(&stream);
        prop_assert_eq!(frames, sent);
        prop_assert_eq!(d.stats().missing, 0);
        prop_assert_eq!(d.stats().bytes, stream.len() as u64);
    }

    /// One frame corrupted (bytes changed, lost or inserted): it is dropped, not misread, and
    /// every other frame decodes.
    #[test]
    fn a_corrupted_frame_costs_only_itself(
        messages in proptest::collection::vec(any_message(), 3..6),
        victim in any::<prop::sample::Index>(),
        at in any::<prop::sample::Index>(),
        edit in 0u8..3,
        value in any::<u8>(),
    ) {
        let frames: Vec<Vec<u8>> = messages.iter().enumerate().map(|(i, m)| encoded(i as u32, m)).collect();
        let v = victim.index(frames.len());
        let mut stream = Vec::new();
        for (i, f) in frames.iter().enumerate() {
            if i != v {
                stream.extend_from_slice(f);
                continue;
            }
            let mut f = f.clone();
            // Inside the delimiters, so the neighbours keep theirs.
            let k = 1 + at.index(f.len() - 2);
            match edit {
                0 => f[k] ^= value | 1,
                1 => { f.remove(k); }
                _ => f.insert(k, value),
            }
            stream.extend_from_slice(&f);
        }
        let (decoded, drops, _) = decode_stream(&stream);
        let others: Vec<Vec<u8>> = frames.iter().enumerate().filter(|&(i, _)| i != v).map(|(_, f)| f.clone()).collect();
        prop_assert_eq!(decoded, others);
        prop_assert!(!drops.is_empty());
    }

    /// Any bytes at all: no panic, one result per frame, the stats add up.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1500), sparse in any::<bool>()) {
        // Mostly non-zero bytes reach the overlong path; raw bytes the short ones.
        let bytes: Vec<u8> = if sparse { bytes.iter().map(|&b| if b < 2 { 0 } else { b }).collect() } else { bytes };
        let (frames, drops, d) = decode_stream(&bytes);
        let s = d.stats();
        prop_assert_eq!(s.decoded as usize, frames.len());
        prop_assert_eq!(s.total_dropped() as usize, drops.len());
        for r in DropReason::ALL {
            prop_assert_eq!(s.dropped(r) as usize, drops.iter().filter(|&&x| x == r).count());
        }
    }
}

#[test]
fn reset_frames_need_no_payload_buffer() {
    let mut buf = [0u8; 15];
    assert_eq!(encode_reset(0, &mut buf), Ok(15));
}
