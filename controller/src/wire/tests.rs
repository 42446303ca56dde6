//! Unit tests: sizes, round trips, every drop reason, resynchronisation. The proptests and the
//! byte-exact examples of `controller/WIRE.md` are in `controller/tests/wire.rs`.

use heapless::Vec;

use super::*;
use crate::bundle::crc32::crc32;
use crate::frames::{CommandFrame, SensorFrame};

/// A stream of a few frames.
type Stream = Vec<u8, 4096>;
/// Decoder output: frames and drops in order.
type Out = Vec<Result<Frame, DropReason>, 64>;

fn sensor(seed: u32) -> SensorFrame {
    let mut f = SensorFrame { sequence: seed, timestamp_us: 1000 * u64::from(seed), ..Default::default() };
    f.arm_q[0][1] = 0.5;
    f.arm_q[1][3] = -1.25;
    f.objects[0].rotation = [1.0, 0.0, 0.0, 0.0];
    f.obstacle_count = 1;
    f.obstacles[0].half_extents = [0.5, 0.3, 0.02];
    f
}

fn command(seed: u32) -> CommandFrame {
    let mut c = CommandFrame { sequence: seed, ..Default::default() };
    c.arm_q_target[1][6] = 0.75;
    c.gripper_closed = [true, false];
    c.status.iterations = 300;
    c
}

/// A frame with every varint at its longest and no zero byte in the floats: the largest
/// encoding.
fn worst_sensor() -> SensorFrame {
    let x = f32::from_bits(0x3F81_8181);
    SensorFrame {
        sequence: u32::MAX,
        timestamp_us: u64::MAX,
        arm_q: [[x; 7]; 2],
        arm_qdot: [[x; 7]; 2],
        wheels: [x; 8],
        objects: [crate::frames::WirePose { position: [x; 3], rotation: [x; 4] }; 2],
        targets: [[x; 3]; 2],
        obstacles: [crate::frames::ObstacleBox { center: [x; 3], half_extents: [x; 3], yaw: x }; 4],
        obstacle_count: 0xFF,
    }
}

fn worst_command() -> CommandFrame {
    let x = f32::from_bits(0x3F81_8181);
    let mut c = CommandFrame {
        sequence: u32::MAX,
        arm_q_target: [[x; 7]; 2],
        arm_qdot: [[x; 7]; 2],
        wheels: [x; 8],
        gripper_closed: [true; 2],
        ..Default::default()
    };
    c.status.phases = [0xFF; 2];
    c.status.iterations = u16::MAX;
    c.status.smallest_distance_m = x;
    c.status.faults = crate::Faults(u32::MAX);
    c
}

fn push_encoded(stream: &mut Stream, sequence: u32, message: &Message) {
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let n = encode(sequence, message, &mut buf).unwrap();
    stream.extend_from_slice(&buf[..n]).unwrap();
}

/// `00 | COBS(raw) | 00` for a hand-made unstuffed frame.
fn push_stuffed(stream: &mut Stream, raw: &[u8]) {
    let mut buf = [0u8; 1024];
    let n = cobs::encode(raw, &mut buf);
    stream.push(0).unwrap();
    stream.extend_from_slice(&buf[..n]).unwrap();
    stream.push(0).unwrap();
}

/// Header, payload and a correct CRC.
fn raw_frame(magic: [u8; 2], version: u8, kind: u8, sequence: u32, payload: &[u8]) -> Vec<u8, 1024> {
    let mut raw = Vec::new();
    raw.extend_from_slice(&magic).unwrap();
    raw.extend_from_slice(&[version, kind]).unwrap();
    raw.extend_from_slice(&sequence.to_le_bytes()).unwrap();
    raw.extend_from_slice(payload).unwrap();
    let crc = crc32(&raw);
    raw.extend_from_slice(&crc.to_le_bytes()).unwrap();
    raw
}

fn command_payload(c: &CommandFrame) -> Vec<u8, 512> {
    let mut buf = [0u8; 512];
    Vec::from_slice(postcard::to_slice(c, &mut buf).unwrap()).unwrap()
}

fn decode_all(decoder: &mut Decoder, bytes: &[u8]) -> Out {
    let mut out = Out::new();
    decoder.push_bytes(bytes, |r| out.push(r).unwrap());
    out
}

fn only_drop(bytes: &[u8]) -> DropReason {
    let mut d = Decoder::new();
    let out = decode_all(&mut d, bytes);
    assert_eq!(out.len(), 1, "{out:?}");
    let reason = out[0].unwrap_err();
    assert_eq!(d.stats().dropped(reason), 1);
    assert_eq!(d.stats().total_dropped(), 1);
    assert_eq!(d.stats().decoded, 0);
    reason
}

#[test]
fn sizes_are_pinned() {
    // A change here is a change of the wire: bump WIRE_VERSION and update WIRE.md.
    assert_eq!(SensorFrame::MAX_WIRE_SIZE, 352);
    assert_eq!(CommandFrame::MAX_WIRE_SIZE, 170);
    assert_eq!(MAX_FRAME_LEN, 364);
    assert_eq!(SENSOR_MAX_ENCODED_LEN, 368);
    assert_eq!(COMMAND_MAX_ENCODED_LEN, 185);
    assert_eq!(RESET_ENCODED_LEN, 15);
    assert_eq!(MAX_ENCODED_LEN, SENSOR_MAX_ENCODED_LEN);
    // The frame buffer and about 80 bytes of state (WIRE.md).
    assert!(core::mem::size_of::<Decoder>() <= 440, "{}", core::mem::size_of::<Decoder>());
}

#[test]
fn worst_case_frames_fit_their_bounds_exactly() {
    let mut buf = [0u8; MAX_ENCODED_LEN + 8];
    let n = encode_sensor(0x0101_0101, &worst_sensor(), &mut buf).unwrap();
    assert!((SENSOR_MAX_ENCODED_LEN - 1..=SENSOR_MAX_ENCODED_LEN).contains(&n), "{n}");
    let n = encode_command(0x0101_0101, &worst_command(), &mut buf).unwrap();
    assert_eq!(n, COMMAND_MAX_ENCODED_LEN);
    assert_eq!(encode_reset(7, &mut buf), Ok(RESET_ENCODED_LEN));
}

#[test]
fn encoding_into_a_short_buffer_is_an_error() {
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let n = encode_sensor(5, &worst_sensor(), &mut buf).unwrap();
    for len in [0, 1, 2, n / 2, n - 2, n - 1] {
        assert_eq!(
            encode_sensor(5, &worst_sensor(), &mut buf[..len]),
            Err(EncodeError::BufferTooSmall),
            "{len}"
        );
    }
    assert_eq!(encode_sensor(5, &worst_sensor(), &mut buf[..n]), Ok(n));
    assert_eq!(encode_reset(5, &mut buf[..RESET_ENCODED_LEN - 1]), Err(EncodeError::BufferTooSmall));
}

#[test]
fn delimiters_only_at_both_ends() {
    let mut buf = [0u8; MAX_ENCODED_LEN];
    for message in [Message::Sensor(SensorFrame::default()), Message::Command(command(3)), Message::Reset] {
        let n = encode(9, &message, &mut buf).unwrap();
        assert_eq!((buf[0], buf[n - 1]), (DELIMITER, DELIMITER));
        assert!(buf[1..n - 1].iter().all(|&b| b != DELIMITER));
    }
}

#[test]
fn every_kind_round_trips() {
    let messages = [
        Message::Sensor(sensor(3)),
        Message::Command(command(3)),
        Message::Reset,
        Message::Sensor(worst_sensor()),
        Message::Command(worst_command()),
        Message::Sensor(SensorFrame::default()),
        Message::Command(CommandFrame::default()),
    ];
    let mut stream = Stream::new();
    for (i, m) in messages.iter().enumerate() {
        push_encoded(&mut stream, (u32::MAX - 3).wrapping_add(i as u32), m);
    }
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &stream);
    assert_eq!(out.len(), messages.len());
    for (i, (got, m)) in out.iter().zip(&messages).enumerate() {
        let frame = got.unwrap();
        assert_eq!(frame.sequence, (u32::MAX - 3).wrapping_add(i as u32));
        assert_eq!(&frame.message, m);
    }
    assert_eq!(d.stats().decoded, messages.len() as u32);
    assert_eq!(d.stats().total_dropped(), 0);
    assert_eq!((d.stats().missing, d.stats().out_of_order), (0, 0));
    assert_eq!(d.stats().bytes, stream.len() as u64);
}

#[test]
fn parse_is_the_decoders_check() {
    let raw = raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 77, &command_payload(&command(1)));
    let frame = parse(&raw).unwrap();
    assert_eq!(frame, Frame { sequence: 77, message: Message::Command(command(1)) });
    assert_eq!(parse(&raw[..raw.len() - 1]), Err(DropReason::BadCrc));
    assert_eq!(parse(&[]), Err(DropReason::TooShort));
}

#[test]
fn drop_bad_cobs() {
    // The code byte 05 promises four data bytes; the delimiter comes after two.
    assert_eq!(only_drop(&[0, 0x05, 0x11, 0x22, 0]), DropReason::BadCobs);
}

#[test]
fn drop_too_long_then_resync() {
    let mut stream = Stream::new();
    stream.push(0).unwrap();
    // Each 01 unstuffs to one 00 byte: one more than the buffer holds.
    for _ in 0..MAX_FRAME_LEN + 2 {
        stream.push(0x01).unwrap();
    }
    // More of the overlong frame, reported once.
    stream.extend_from_slice(&[0x37; 300]).unwrap();
    push_encoded(&mut stream, 1, &Message::Reset);
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &stream);
    assert_eq!(out.len(), 2, "{out:?}");
    assert_eq!(out[0], Err(DropReason::TooLong));
    assert_eq!(out[1], Ok(Frame { sequence: 1, message: Message::Reset }));
    assert_eq!(d.stats().too_long, 1);
}

#[test]
fn longest_frame_fits_the_buffer() {
    // MAX_FRAME_LEN unstuffed bytes is not too long (here a bad CRC, checked next).
    let mut stream = Stream::new();
    push_stuffed(&mut stream, &[0x55; MAX_FRAME_LEN]);
    assert_eq!(only_drop(&stream), DropReason::BadCrc);
    let mut stream = Stream::new();
    push_stuffed(&mut stream, &[0x55; MAX_FRAME_LEN + 1]);
    assert_eq!(only_drop(&stream), DropReason::TooLong);
}

#[test]
fn drop_too_short() {
    for len in [1, HEADER_LEN, HEADER_LEN + CRC_LEN - 1] {
        let mut stream = Stream::new();
        push_stuffed(&mut stream, &[0x4D; 16][..len]);
        assert_eq!(only_drop(&stream), DropReason::TooShort, "{len}");
    }
    // `01 00` is a valid COBS block of no bytes.
    assert_eq!(only_drop(&[0, 0x01, 0]), DropReason::TooShort);
}

#[test]
fn drop_bad_crc() {
    let mut raw = raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 1, &command_payload(&command(1)));
    for bit in [0, 8 * 3 + 1, 8 * 40 + 7, 8 * raw.len() - 1] {
        raw[bit / 8] ^= 1 << (bit % 8);
        let mut stream = Stream::new();
        push_stuffed(&mut stream, &raw);
        assert_eq!(only_drop(&stream), DropReason::BadCrc, "bit {bit}");
        raw[bit / 8] ^= 1 << (bit % 8);
    }
}

#[test]
fn drop_bad_header() {
    let payload = command_payload(&command(1));
    let cases = [
        (raw_frame(*b"MX", WIRE_VERSION, Kind::Command.code(), 1, &payload), DropReason::BadMagic),
        (
            raw_frame(MAGIC, WIRE_VERSION + 1, Kind::Command.code(), 1, &payload),
            DropReason::UnsupportedVersion,
        ),
        (raw_frame(MAGIC, 0, Kind::Command.code(), 1, &payload), DropReason::UnsupportedVersion),
        (raw_frame(MAGIC, WIRE_VERSION, 0, 1, &payload), DropReason::UnknownKind),
        (raw_frame(MAGIC, WIRE_VERSION, 4, 1, &payload), DropReason::UnknownKind),
    ];
    for (raw, reason) in cases {
        let mut stream = Stream::new();
        push_stuffed(&mut stream, &raw);
        assert_eq!(only_drop(&stream), reason);
    }
}

#[test]
fn drop_length_mismatch() {
    let payload = command_payload(&command(1));
    let mut longer: Vec<u8, 512> = payload.clone();
    longer.push(0).unwrap();
    let cases = [
        raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 1, &longer),
        raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 1, &payload[..payload.len() - 1]),
        // A command's bytes read as a sensor frame run out.
        raw_frame(MAGIC, WIRE_VERSION, Kind::Sensor.code(), 1, &payload),
        raw_frame(MAGIC, WIRE_VERSION, Kind::Reset.code(), 1, &[0]),
        raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 1, &[]),
    ];
    for raw in cases {
        let mut stream = Stream::new();
        push_stuffed(&mut stream, &raw);
        assert_eq!(only_drop(&stream), DropReason::LengthMismatch);
    }
}

#[test]
fn drop_bad_payload() {
    let mut payload = command_payload(&CommandFrame::default());
    // The first gripper bool: after the sequence (1 byte) and 36 f32.
    assert_eq!(payload[1 + 36 * 4], 0);
    payload[1 + 36 * 4] = 2;
    let mut stream = Stream::new();
    push_stuffed(&mut stream, &raw_frame(MAGIC, WIRE_VERSION, Kind::Command.code(), 1, &payload));
    assert_eq!(only_drop(&stream), DropReason::BadPayload);
}

#[test]
fn resync_after_garbage_and_fragments() {
    let mut stream = Stream::new();
    // A fragment before the first delimiter: skipped, not counted.
    stream.extend_from_slice(&[0x12, 0x34, 0x56]).unwrap();
    push_encoded(&mut stream, 1, &Message::Sensor(sensor(1)));
    // Garbage between frames: one drop.
    stream.extend_from_slice(b"\x07garbage\xff\xff").unwrap();
    push_encoded(&mut stream, 2, &Message::Command(command(2)));
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &stream);
    assert_eq!(out.len(), 3, "{out:?}");
    assert_eq!(out[0].map(|f| f.sequence), Ok(1));
    assert!(out[1].is_err());
    assert_eq!(out[2].map(|f| f.sequence), Ok(2));
    assert_eq!((d.stats().decoded, d.stats().total_dropped()), (2, 1));
}

#[test]
fn resync_after_a_truncated_frame() {
    let mut full = Stream::new();
    push_encoded(&mut full, 1, &Message::Sensor(sensor(1)));
    for cut in 2..full.len() - 1 {
        let mut stream = Stream::new();
        stream.extend_from_slice(&full[..cut]).unwrap();
        push_encoded(&mut stream, 2, &Message::Command(command(2)));
        let mut d = Decoder::new();
        let out = decode_all(&mut d, &stream);
        // The cut frame ends at the next frame's leading delimiter: one drop, then the frame.
        assert_eq!(out.len(), 2, "cut {cut}: {out:?}");
        assert!(matches!(out[0], Err(DropReason::BadCobs | DropReason::TooShort | DropReason::BadCrc)));
        assert_eq!(out[1], Ok(Frame { sequence: 2, message: Message::Command(command(2)) }));
    }
}

#[test]
fn lost_delimiters() {
    let mut a = Stream::new();
    push_encoded(&mut a, 1, &Message::Command(command(1)));
    let mut b = Stream::new();
    push_encoded(&mut b, 2, &Message::Command(command(2)));
    let mut c = Stream::new();
    push_encoded(&mut c, 3, &Message::Command(command(3)));

    // One of the two delimiters between frames lost: both frames still decode.
    for (drop_a, drop_b) in [(true, false), (false, true)] {
        let mut stream = Stream::new();
        stream.extend_from_slice(&a[..a.len() - usize::from(drop_a)]).unwrap();
        stream.extend_from_slice(&b[usize::from(drop_b)..]).unwrap();
        let out = decode_all(&mut Decoder::new(), &stream);
        assert_eq!(out.iter().filter(|r| r.is_ok()).count(), 2, "{out:?}");
    }

    // Both lost: a and b run together and are dropped as one; c decodes.
    let mut stream = Stream::new();
    push_encoded(&mut stream, 0, &Message::Reset);
    stream.extend_from_slice(&a[..a.len() - 1]).unwrap();
    stream.extend_from_slice(&b[1..]).unwrap();
    stream.extend_from_slice(&c).unwrap();
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &stream);
    assert_eq!(out.len(), 3, "{out:?}");
    assert_eq!(out[1], Err(DropReason::BadCrc), "two short frames fit the buffer");
    assert_eq!(out[2].map(|f| f.sequence), Ok(3));
    // The link sequence tells how many frames the one drop cost.
    assert_eq!((d.stats().total_dropped(), d.stats().missing), (1, 2));
}

#[test]
fn back_to_back_and_split_at_every_byte() {
    let mut stream = Stream::new();
    push_encoded(&mut stream, 10, &Message::Sensor(sensor(10)));
    push_encoded(&mut stream, 11, &Message::Sensor(sensor(11)));
    for split in 0..=stream.len() {
        let mut d = Decoder::new();
        let mut out = decode_all(&mut d, &stream[..split]);
        for r in decode_all(&mut d, &stream[split..]) {
            out.push(r).unwrap();
        }
        assert_eq!(out.len(), 2, "split {split}");
        assert_eq!(out[0], Ok(Frame { sequence: 10, message: Message::Sensor(sensor(10)) }));
        assert_eq!(out[1], Ok(Frame { sequence: 11, message: Message::Sensor(sensor(11)) }));
    }
}

#[test]
fn sequence_gaps_and_resets() {
    let mut stream = Stream::new();
    for seq in [u32::MAX - 1, u32::MAX, 2, 2, 1] {
        push_encoded(&mut stream, seq, &Message::Command(command(seq)));
    }
    // A restarted sender: its reset does not count against the old sequence.
    push_encoded(&mut stream, 0, &Message::Reset);
    push_encoded(&mut stream, 1, &Message::Command(command(1)));
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &stream);
    assert!(out.iter().all(|r| r.is_ok()));
    // MAX -> 2 skips 0 and 1; 2 -> 2 and 2 -> 1 go backwards.
    assert_eq!((d.stats().decoded, d.stats().missing, d.stats().out_of_order), (7, 2, 2));

    d.reset();
    d.clear_stats();
    assert_eq!(*d.stats(), LinkStats::default());
    let out = decode_all(&mut d, &stream[stream.len() - 10..]);
    assert!(out.is_empty(), "mid-frame after a reset: hunting");
}

#[test]
fn kind_codes() {
    for kind in [Kind::Sensor, Kind::Command, Kind::Reset] {
        assert_eq!(Kind::from_code(kind.code()), Some(kind));
    }
    assert_eq!(Kind::from_code(0), None);
    assert_eq!(Kind::from_code(0xFF), None);
    assert_eq!(DropReason::ALL.len(), 9);
}
