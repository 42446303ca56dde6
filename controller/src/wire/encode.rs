//! Encoding: a frame into a buffer the caller owns, `00 | COBS(header | payload | CRC) | 00`.

use core::fmt;

use serde::Serialize;

use super::{
    CRC_LEN, DELIMITER, HEADER_LEN, Kind, MAGIC, MAX_FRAME_LEN, MAX_PAYLOAD_LEN, Message, WIRE_VERSION,
};
use crate::bundle::crc32::crc32;
use crate::frames::{CommandFrame, SensorFrame};

/// Why a frame could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is shorter than the encoded frame ([`super::MAX_ENCODED_LEN`] always
    /// suffices).
    BufferTooSmall,
    /// postcard could not write the payload into [`MAX_PAYLOAD_LEN`] bytes (not reachable for
    /// the frame types, whose `MaxSize` defines that bound).
    PayloadTooLarge,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall => f.write_str("output buffer too small for the encoded frame"),
            EncodeError::PayloadTooLarge => f.write_str("payload larger than the wire's maximum"),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Encodes a sensor frame with link sequence `sequence` into `out`; returns the bytes written.
pub fn encode_sensor(sequence: u32, frame: &SensorFrame, out: &mut [u8]) -> Result<usize, EncodeError> {
    encode_payload(Kind::Sensor, sequence, frame, out)
}

/// Encodes a command frame with link sequence `sequence` into `out`; returns the bytes written.
pub fn encode_command(sequence: u32, frame: &CommandFrame, out: &mut [u8]) -> Result<usize, EncodeError> {
    encode_payload(Kind::Command, sequence, frame, out)
}

/// Encodes a reset frame with link sequence `sequence` into `out`; returns the bytes written.
pub fn encode_reset(sequence: u32, out: &mut [u8]) -> Result<usize, EncodeError> {
    // postcard writes `()` as no bytes: the empty payload.
    encode_payload(Kind::Reset, sequence, &(), out)
}

/// Encodes any message; see [`encode_sensor`].
pub fn encode(sequence: u32, message: &Message, out: &mut [u8]) -> Result<usize, EncodeError> {
    match message {
        Message::Sensor(frame) => encode_sensor(sequence, frame, out),
        Message::Command(frame) => encode_command(sequence, frame, out),
        Message::Reset => encode_reset(sequence, out),
    }
}

fn encode_payload<T: Serialize + ?Sized>(
    kind: Kind,
    sequence: u32,
    payload: &T,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    // The unstuffed frame, on the stack (MAX_FRAME_LEN, 364 bytes).
    let mut raw = [0u8; MAX_FRAME_LEN];
    let [m0, m1] = MAGIC;
    let [s0, s1, s2, s3] = sequence.to_le_bytes();
    copy(&mut raw, &[m0, m1, WIRE_VERSION, kind.code(), s0, s1, s2, s3]);

    let body = raw.get_mut(HEADER_LEN..HEADER_LEN + MAX_PAYLOAD_LEN).ok_or(EncodeError::PayloadTooLarge)?;
    let payload_len = postcard::to_slice(payload, body).map_err(|_| EncodeError::PayloadTooLarge)?.len();
    let crc_at = HEADER_LEN + payload_len;
    let crc = crc32(raw.get(..crc_at).ok_or(EncodeError::PayloadTooLarge)?);
    let tail = raw.get_mut(crc_at..crc_at + CRC_LEN).ok_or(EncodeError::PayloadTooLarge)?;
    copy(tail, &crc.to_le_bytes());
    let unstuffed = raw.get(..crc_at + CRC_LEN).ok_or(EncodeError::PayloadTooLarge)?;

    // A delimiter before the frame too: noise on an idle line then ends as its own (dropped)
    // frame instead of corrupting this one; back to back, the receiver sees an empty frame.
    *out.first_mut().ok_or(EncodeError::BufferTooSmall)? = DELIMITER;
    let stuffed = out.get_mut(1..).ok_or(EncodeError::BufferTooSmall)?;
    let n = cobs::try_encode(unstuffed, stuffed).map_err(|_| EncodeError::BufferTooSmall)?;
    *out.get_mut(1 + n).ok_or(EncodeError::BufferTooSmall)? = DELIMITER;
    Ok(n + 2)
}

/// Copies `src` to the front of `dst` (as far as both reach; no length panic).
fn copy(dst: &mut [u8], src: &[u8]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}
