//! A compact recording of sensor frames and episode boundaries, for replaying a closed-loop run
//! (a harness episode) through a controller somewhere else: the firmware's cycle-budget image
//! replays recorded episodes of every task under QEMU and times each cycle
//! (`controller/firmware/README.md`, "Cycle budget").
//!
//! The stream is a sequence of items: a byte [`RESET`] (an episode starts: the controller is
//! reset) or a byte [`FRAME`] and a frame. A frame is its [`WORDS`] 32-bit words
//! ([`to_words`]: the `f32` fields by their bits) XORed with the previous frame's (zeros before
//! the first); per word a 2-bit code (`0`: unchanged, `1`, `2`, `3`: the low 2, 3 or 4 bytes
//! follow), the codes first (4 a byte, first word in the low bits), then the bytes,
//! little-endian. Slowly changing floats keep their sign, exponent and top mantissa bits, so a
//! frame of a harness episode takes about a third of its wire size. Bit-exact both ways: the
//! decoded frame is the recorded one, NaN payloads included.

use crate::frames::{FRAME_OBJECTS, FRAME_OBSTACLES, FRAME_TARGETS, ObstacleBox, SensorFrame, WirePose};
use crate::task::WHEEL_ACTION_DIM;
use marc_ik::ARM_DOF;

/// Item tag: an episode starts (the controller is reset).
pub const RESET: u8 = 0;
/// Item tag: a sensor frame follows.
pub const FRAME: u8 = 1;

/// 32-bit words of a frame: sequence, timestamp (2), joint angles and speeds, wheels, objects,
/// targets, obstacles, obstacle count.
pub const WORDS: usize =
    1 + 2 + 4 * ARM_DOF + WHEEL_ACTION_DIM + 7 * FRAME_OBJECTS + 3 * FRAME_TARGETS + 7 * FRAME_OBSTACLES + 1;

/// Bytes of a frame's codes.
const CODE_BYTES: usize = WORDS.div_ceil(4);

/// Most bytes one item takes.
pub const MAX_ITEM_LEN: usize = 1 + CODE_BYTES + 4 * WORDS;

/// `frame` as words.
pub fn to_words(frame: &SensorFrame) -> [u32; WORDS] {
    let mut w = [0u32; WORDS];
    let mut it = w.iter_mut();
    let mut put = |v: u32| {
        if let Some(slot) = it.next() {
            *slot = v;
        }
    };
    put(frame.sequence);
    put(frame.timestamp_us as u32);
    put((frame.timestamp_us >> 32) as u32);
    for v in frame.arm_q.iter().flatten().chain(frame.arm_qdot.iter().flatten()).chain(frame.wheels.iter()) {
        put(v.to_bits());
    }
    for o in &frame.objects {
        for v in o.position.iter().chain(o.rotation.iter()) {
            put(v.to_bits());
        }
    }
    for v in frame.targets.iter().flatten() {
        put(v.to_bits());
    }
    for b in &frame.obstacles {
        for v in b.center.iter().chain(b.half_extents.iter()).chain(core::iter::once(&b.yaw)) {
            put(v.to_bits());
        }
    }
    put(u32::from(frame.obstacle_count));
    w
}

/// The frame of `words` ([`to_words`]'s inverse).
pub fn from_words(words: &[u32; WORDS]) -> SensorFrame {
    let mut it = words.iter().copied();
    let mut next = || it.next().unwrap_or(0);
    let sequence = next();
    let lo = next();
    let hi = next();
    let mut frame = SensorFrame {
        sequence,
        timestamp_us: u64::from(lo) | (u64::from(hi) << 32),
        arm_q: [[0.0; ARM_DOF]; 2],
        arm_qdot: [[0.0; ARM_DOF]; 2],
        wheels: [0.0; WHEEL_ACTION_DIM],
        objects: [WirePose { position: [0.0; 3], rotation: [0.0; 4] }; FRAME_OBJECTS],
        targets: [[0.0; 3]; FRAME_TARGETS],
        obstacles: [ObstacleBox::default(); FRAME_OBSTACLES],
        obstacle_count: 0,
    };
    for v in frame
        .arm_q
        .iter_mut()
        .flatten()
        .chain(frame.arm_qdot.iter_mut().flatten())
        .chain(frame.wheels.iter_mut())
    {
        *v = f32::from_bits(next());
    }
    for o in &mut frame.objects {
        for v in o.position.iter_mut().chain(o.rotation.iter_mut()) {
            *v = f32::from_bits(next());
        }
    }
    for v in frame.targets.iter_mut().flatten() {
        *v = f32::from_bits(next());
    }
    for b in &mut frame.obstacles {
        for v in b.center.iter_mut().chain(b.half_extents.iter_mut()).chain(core::iter::once(&mut b.yaw)) {
            *v = f32::from_bits(next());
        }
    }
    frame.obstacle_count = next() as u8;
    frame
}

/// Bytes a changed word keeps: its code and length.
fn code_of(x: u32) -> (u8, usize) {
    match x {
        0 => (0, 0),
        1..=0xFFFF => (1, 2),
        0x1_0000..=0xFF_FFFF => (2, 3),
        _ => (3, 4),
    }
}

/// Writes a recording: [`Encoder::reset`] at each episode's start, [`Encoder::frame`] per
/// frame; each returns the item's bytes.
#[derive(Clone, Debug)]
pub struct Encoder {
    last: [u32; WORDS],
}

impl Default for Encoder {
    fn default() -> Self {
        Encoder { last: [0; WORDS] }
    }
}

impl Encoder {
    /// A new recording.
    pub fn new() -> Self {
        Self::default()
    }

    /// The episode-start item.
    pub fn reset(&mut self, out: &mut [u8; MAX_ITEM_LEN]) -> usize {
        out[0] = RESET;
        1
    }

    /// `frame`'s item in `out`; its length.
    pub fn frame(&mut self, frame: &SensorFrame, out: &mut [u8; MAX_ITEM_LEN]) -> usize {
        let words = to_words(frame);
        out[0] = FRAME;
        let (codes, body) = out.split_at_mut(1 + CODE_BYTES);
        let codes = codes.get_mut(1..).unwrap_or_default();
        codes.fill(0);
        let mut len = 0usize;
        for (k, (&w, last)) in words.iter().zip(self.last.iter_mut()).enumerate() {
            let x = w ^ *last;
            *last = w;
            let (code, n) = code_of(x);
            if let Some(c) = codes.get_mut(k / 4) {
                *c |= code << (2 * (k % 4));
            }
            for (slot, b) in body.iter_mut().skip(len).zip(x.to_le_bytes().iter().take(n)) {
                *slot = *b;
            }
            len += n;
        }
        1 + CODE_BYTES + len
    }
}

/// One item of a recording.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // one item at a time, on the stack: no gain in boxing
pub enum Item {
    /// An episode starts.
    Reset,
    /// A sensor frame.
    Frame(SensorFrame),
}

/// Reads a recording item by item (an iterator; it ends at the end of the bytes or at the
/// first malformed item).
#[derive(Clone, Debug)]
pub struct Decoder<'a> {
    bytes: &'a [u8],
    last: [u32; WORDS],
}

impl<'a> Decoder<'a> {
    /// A reader of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Decoder { bytes, last: [0; WORDS] }
    }
}

impl Iterator for Decoder<'_> {
    type Item = Item;

    fn next(&mut self) -> Option<Item> {
        let (&tag, rest) = self.bytes.split_first()?;
        match tag {
            RESET => {
                self.bytes = rest;
                Some(Item::Reset)
            }
            FRAME => {
                let (codes, mut body) = (rest.get(..CODE_BYTES)?, rest.get(CODE_BYTES..)?);
                let mut words = self.last;
                for (k, w) in words.iter_mut().enumerate() {
                    let code = (codes.get(k / 4)? >> (2 * (k % 4))) & 3;
                    let n = match code {
                        0 => 0,
                        1 => 2,
                        2 => 3,
                        _ => 4,
                    };
                    let (bytes, tail) = (body.get(..n)?, body.get(n..)?);
                    let mut le = [0u8; 4];
                    for (slot, &b) in le.iter_mut().zip(bytes) {
                        *slot = b;
                    }
                    *w ^= u32::from_le_bytes(le);
                    body = tail;
                }
                self.last = words;
                self.bytes = body;
                Some(Item::Frame(from_words(&words)))
            }
            _ => {
                self.bytes = &[];
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    fn frame(k: u32) -> SensorFrame {
        let mut f = SensorFrame {
            sequence: k,
            timestamp_us: 1_000_000 + 10_000 * u64::from(k) + (1u64 << 40),
            arm_q: [[0.0; ARM_DOF]; 2],
            arm_qdot: [[0.0; ARM_DOF]; 2],
            wheels: [0.0; WHEEL_ACTION_DIM],
            objects: [WirePose { position: [0.5, 0.1, 0.8], rotation: [1.0, 0.0, 0.0, 0.0] }; FRAME_OBJECTS],
            targets: [[0.7, 0.2, 0.9]; FRAME_TARGETS],
            obstacles: [ObstacleBox::default(); FRAME_OBSTACLES],
            obstacle_count: 1,
        };
        for (j, v) in f.arm_q.iter_mut().flatten().enumerate() {
            *v = 0.1 * j as f32 + 0.001 * k as f32;
        }
        f.arm_qdot[1][3] = if k == 3 { f32::from_bits(0x7FC0_1234) } else { -0.25 * k as f32 };
        f.wheels[7] = 1e-30 * k as f32;
        f
    }

    #[test]
    fn a_recording_decodes_bit_for_bit() {
        let mut e = Encoder::new();
        let mut bytes = Vec::new();
        let mut out = [0u8; MAX_ITEM_LEN];
        let mut want = Vec::new();
        for k in 0..20u32 {
            if k % 7 == 0 {
                let n = e.reset(&mut out);
                bytes.extend_from_slice(&out[..n]);
                want.push(None);
            }
            let f = frame(k);
            let n = e.frame(&f, &mut out);
            bytes.extend_from_slice(&out[..n]);
            want.push(Some(to_words(&f)));
        }
        let got: Vec<Option<[u32; WORDS]>> = Decoder::new(&bytes)
            .map(|item| match item {
                Item::Reset => None,
                Item::Frame(f) => Some(to_words(&f)),
            })
            .collect();
        assert_eq!(got, want);
        assert_eq!(from_words(&to_words(&frame(5))), frame(5));
    }

    #[test]
    fn a_truncated_recording_ends() {
        let mut e = Encoder::new();
        let mut out = [0u8; MAX_ITEM_LEN];
        let n = e.frame(&frame(1), &mut out);
        assert_eq!(Decoder::new(&out[..n - 1]).count(), 0);
        assert_eq!(Decoder::new(&[9u8, 1, 2]).count(), 0);
    }
}
