//! Decoding: [`parse`] checks one unstuffed frame; [`Decoder`] cuts a byte stream into frames
//! at the delimiters, unstuffs them as the bytes arrive, and counts what it drops.
//!
//! The checks run in this order, and the first that fails names the drop: COBS, length
//! ([`DropReason::TooLong`], [`DropReason::TooShort`]), CRC, then magic, version, kind and
//! payload. The CRC comes before the header so that a header fault means a frame that arrived
//! intact from a peer that speaks something else, and never line noise.

use core::fmt;

use cobs::{DecodeResult, DecoderState};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::{CRC_LEN, DELIMITER, Frame, HEADER_LEN, Kind, MAGIC, MAX_FRAME_LEN, Message, WIRE_VERSION};
use crate::bundle::crc32::crc32;

/// Why a frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DropReason {
    /// A delimiter arrived inside a COBS block: bytes were lost, or it was noise.
    BadCobs,
    /// More than [`MAX_FRAME_LEN`] unstuffed bytes without a delimiter (reported at once; the
    /// rest up to the next delimiter is discarded).
    TooLong,
    /// Fewer bytes than a header and a CRC.
    TooShort,
    /// The CRC-32 does not match: corrupted or truncated.
    BadCrc,
    /// Intact, but not a MARC wire frame.
    BadMagic,
    /// Intact, but a wire version this code does not speak.
    UnsupportedVersion,
    /// Intact, but an unknown kind byte.
    UnknownKind,
    /// Intact, but the payload is shorter or longer than its kind decodes to (a peer built
    /// with other frame sizes, or a reset with a payload).
    LengthMismatch,
    /// Intact and the right length, but postcard refused the payload (a bool not 0/1, a
    /// varint out of range).
    BadPayload,
}

impl DropReason {
    /// Every reason, in check order.
    pub const ALL: [DropReason; 9] = [
        DropReason::BadCobs,
        DropReason::TooLong,
        DropReason::TooShort,
        DropReason::BadCrc,
        DropReason::BadMagic,
        DropReason::UnsupportedVersion,
        DropReason::UnknownKind,
        DropReason::LengthMismatch,
        DropReason::BadPayload,
    ];

    /// A short name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            DropReason::BadCobs => "bad COBS",
            DropReason::TooLong => "too long",
            DropReason::TooShort => "too short",
            DropReason::BadCrc => "bad CRC",
            DropReason::BadMagic => "bad magic",
            DropReason::UnsupportedVersion => "unsupported version",
            DropReason::UnknownKind => "unknown kind",
            DropReason::LengthMismatch => "length mismatch",
            DropReason::BadPayload => "bad payload",
        }
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl core::error::Error for DropReason {}

/// Checks one unstuffed frame (header, payload, CRC; no COBS, no delimiter) and decodes it.
pub fn parse(raw: &[u8]) -> Result<Frame, DropReason> {
    let body_len = raw.len().checked_sub(CRC_LEN).filter(|&n| n >= HEADER_LEN).ok_or(DropReason::TooShort)?;
    let (body, crc) = raw.split_at_checked(body_len).ok_or(DropReason::TooShort)?;
    let crc: [u8; CRC_LEN] = crc.try_into().map_err(|_| DropReason::TooShort)?;
    if crc32(body) != u32::from_le_bytes(crc) {
        return Err(DropReason::BadCrc);
    }
    let (header, payload) = body.split_at_checked(HEADER_LEN).ok_or(DropReason::TooShort)?;
    let [m0, m1, version, kind, s0, s1, s2, s3]: [u8; HEADER_LEN] =
        header.try_into().map_err(|_| DropReason::TooShort)?;
    if [m0, m1] != MAGIC {
        return Err(DropReason::BadMagic);
    }
    if version != WIRE_VERSION {
        return Err(DropReason::UnsupportedVersion);
    }
    let message = match Kind::from_code(kind).ok_or(DropReason::UnknownKind)? {
        Kind::Sensor => Message::Sensor(decode_payload(payload)?),
        Kind::Command => Message::Command(decode_payload(payload)?),
        Kind::Reset if payload.is_empty() => Message::Reset,
        Kind::Reset => return Err(DropReason::LengthMismatch),
    };
    Ok(Frame { sequence: u32::from_le_bytes([s0, s1, s2, s3]), message })
}

fn decode_payload<T: DeserializeOwned>(payload: &[u8]) -> Result<T, DropReason> {
    match postcard::take_from_bytes::<T>(payload) {
        Ok((value, [])) => Ok(value),
        Ok(_) | Err(postcard::Error::DeserializeUnexpectedEnd) => Err(DropReason::LengthMismatch),
        Err(_) => Err(DropReason::BadPayload),
    }
}

/// What a [`Decoder`] has seen: frames decoded, frames dropped by cause, sequence gaps.
/// Counters saturate at `u32::MAX`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Bytes pushed.
    pub bytes: u64,
    /// Frames decoded.
    pub decoded: u32,
    /// Dropped: [`DropReason::BadCobs`].
    pub bad_cobs: u32,
    /// Dropped: [`DropReason::TooLong`].
    pub too_long: u32,
    /// Dropped: [`DropReason::TooShort`].
    pub too_short: u32,
    /// Dropped: [`DropReason::BadCrc`].
    pub bad_crc: u32,
    /// Dropped: [`DropReason::BadMagic`].
    pub bad_magic: u32,
    /// Dropped: [`DropReason::UnsupportedVersion`].
    pub unsupported_version: u32,
    /// Dropped: [`DropReason::UnknownKind`].
    pub unknown_kind: u32,
    /// Dropped: [`DropReason::LengthMismatch`].
    pub length_mismatch: u32,
    /// Dropped: [`DropReason::BadPayload`].
    pub bad_payload: u32,
    /// Sequence numbers skipped between decoded frames (lost frames, however they were lost).
    pub missing: u32,
    /// Decoded frames whose sequence number was not ahead of the previous one (duplicates,
    /// reordering, or a sender that restarted without a reset).
    pub out_of_order: u32,
}

impl LinkStats {
    /// Frames dropped for `reason`.
    pub const fn dropped(&self, reason: DropReason) -> u32 {
        match reason {
            DropReason::BadCobs => self.bad_cobs,
            DropReason::TooLong => self.too_long,
            DropReason::TooShort => self.too_short,
            DropReason::BadCrc => self.bad_crc,
            DropReason::BadMagic => self.bad_magic,
            DropReason::UnsupportedVersion => self.unsupported_version,
            DropReason::UnknownKind => self.unknown_kind,
            DropReason::LengthMismatch => self.length_mismatch,
            DropReason::BadPayload => self.bad_payload,
        }
    }

    /// Frames dropped, all causes.
    pub fn total_dropped(&self) -> u32 {
        DropReason::ALL.iter().fold(0u32, |sum, &r| sum.saturating_add(self.dropped(r)))
    }

    fn count_drop(&mut self, reason: DropReason) {
        let counter = match reason {
            DropReason::BadCobs => &mut self.bad_cobs,
            DropReason::TooLong => &mut self.too_long,
            DropReason::TooShort => &mut self.too_short,
            DropReason::BadCrc => &mut self.bad_crc,
            DropReason::BadMagic => &mut self.bad_magic,
            DropReason::UnsupportedVersion => &mut self.unsupported_version,
            DropReason::UnknownKind => &mut self.unknown_kind,
            DropReason::LengthMismatch => &mut self.length_mismatch,
            DropReason::BadPayload => &mut self.bad_payload,
        };
        *counter = counter.saturating_add(1);
    }
}

/// The streaming decoder: push the received bytes one at a time (from a UART interrupt, say).
///
/// Each delimiter ends a frame; the bytes up to it are unstuffed as they arrive into a fixed
/// [`MAX_FRAME_LEN`]-byte buffer and checked when the delimiter comes. Empty frames (two
/// delimiters in a row) are skipped silently. Whatever goes wrong, the next delimiter starts
/// over, so the decoder is back in step after at most one dropped frame: garbage, a truncated
/// frame and a lost delimiter each cost the frames they touch and nothing after them.
///
/// [`Decoder::push`] does constant work per byte except at a delimiter, where it checks the
/// frame: a CRC over at most [`MAX_FRAME_LEN`] bytes and one postcard decode.
#[derive(Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME_LEN],
    len: usize,
    cobs: DecoderState,
    /// Bytes are ignored up to the next delimiter: at power-up and after a reset (the stream
    /// may be mid-frame), and after [`DropReason::TooLong`].
    hunting: bool,
    last_sequence: Option<u32>,
    stats: LinkStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder hunting for the first delimiter (whatever precedes it is a fragment and is
    /// skipped uncounted), its stats zero.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_FRAME_LEN],
            len: 0,
            cobs: DecoderState::Idle,
            hunting: true,
            last_sequence: None,
            stats: LinkStats {
                bytes: 0,
                decoded: 0,
                bad_cobs: 0,
                too_long: 0,
                too_short: 0,
                bad_crc: 0,
                bad_magic: 0,
                unsupported_version: 0,
                unknown_kind: 0,
                length_mismatch: 0,
                bad_payload: 0,
                missing: 0,
                out_of_order: 0,
            },
        }
    }

    /// Feeds one received byte. `None` while a frame is incomplete (or on an empty frame);
    /// otherwise the decoded frame or why it was dropped, once per frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, DropReason>> {
        self.stats.bytes = self.stats.bytes.saturating_add(1);
        if self.hunting {
            self.hunting = byte != DELIMITER;
            return None;
        }
        let result = match self.cobs.feed(byte) {
            Ok(DecodeResult::NoData) => return None,
            Ok(DecodeResult::DataContinue(b)) => match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = b;
                    self.len += 1;
                    return None;
                }
                None => {
                    // `b` came from a non-delimiter byte: the frame goes on past the buffer.
                    self.restart();
                    self.hunting = true;
                    Err(DropReason::TooLong)
                }
            },
            // The delimiter came inside a block; `feed` is back at Idle.
            Err(_) => {
                self.restart();
                Err(DropReason::BadCobs)
            }
            Ok(DecodeResult::DataComplete) => {
                let result = parse(self.buf.get(..self.len).unwrap_or(&[]));
                self.restart();
                result
            }
        };
        match &result {
            Ok(frame) => self.count_frame(frame),
            Err(reason) => self.stats.count_drop(*reason),
        }
        Some(result)
    }

    /// Feeds a chunk of received bytes (what a host `read` returns), handing each frame or
    /// drop to `on_frame` in order: the same as [`Decoder::push`] byte by byte.
    pub fn push_bytes<F: FnMut(Result<Frame, DropReason>)>(&mut self, bytes: &[u8], mut on_frame: F) {
        for &byte in bytes {
            if let Some(result) = self.push(byte) {
                on_frame(result);
            }
        }
    }

    /// What the decoder has seen so far.
    pub const fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Zeroes the stats (the decoder's state is kept).
    pub fn clear_stats(&mut self) {
        self.stats = LinkStats::default();
    }

    /// Back to the power-up state, the stats kept: a partly received frame and the sequence
    /// history are forgotten, and bytes are skipped up to the next delimiter.
    pub fn reset(&mut self) {
        self.restart();
        self.hunting = true;
        self.last_sequence = None;
    }

    fn restart(&mut self) {
        self.len = 0;
        self.cobs = DecoderState::Idle;
    }

    fn count_frame(&mut self, frame: &Frame) {
        self.stats.decoded = self.stats.decoded.saturating_add(1);
        let previous = self.last_sequence.replace(frame.sequence);
        if matches!(frame.message, Message::Reset) {
            return;
        }
        if let Some(previous) = previous {
            // Serial-number arithmetic (RFC 1982): ahead by less than 2^31 is forward.
            let gap = frame.sequence.wrapping_sub(previous).wrapping_sub(1);
            if gap < 1 << 31 {
                self.stats.missing = self.stats.missing.saturating_add(gap);
            } else {
                self.stats.out_of_order = self.stats.out_of_order.saturating_add(1);
            }
        }
    }
}
