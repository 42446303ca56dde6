//! Wire frames for hardware in the loop: sensor and command frames on a byte stream (a UART).
//!
//! On the wire a frame is `00 | COBS(header | postcard payload | CRC-32) | 00`: an 8-byte
//! header (magic `MW`, wire version, kind, the sender's u32 sequence number), the postcard
//! encoding of the frame, the CRC-32 of both, byte-stuffed with COBS so that the 0x00
//! delimiter occurs nowhere else. `controller/WIRE.md` is the specification.
//!
//! - [`encode`](mod@encode): [`encode_sensor`], [`encode_command`], [`encode_reset`] into a
//!   buffer the caller owns, sized by the constants below;
//! - [`decode`](mod@decode): [`parse`] of one unstuffed frame, the streaming [`Decoder`] fed
//!   a byte at a time, its [`DropReason`]s and [`LinkStats`];
//! - [`respond`](mod@respond): [`Responder`], the controller's end of a hardware-in-the-loop
//!   link (sensor frame → `Controller::step` → command frame; reset → `Controller::reset`).
//!
//! Nothing here allocates. The decoder cannot panic on any input: built into the firmware's
//! `panic_never` image at its settings (thumbv7em, opt-level "s", LTO), `Decoder::push` adds no
//! panic path. The encoder's one left is a bounds check inside postcard's varint writer that
//! the optimiser keeps and no value reaches (a u32 has at most five 7-bit groups).

pub mod decode;
pub mod encode;
pub mod respond;

#[cfg(test)]
mod tests;

pub use decode::{Decoder, DropReason, LinkStats, parse};
pub use encode::{EncodeError, encode, encode_command, encode_reset, encode_sensor};
pub use respond::{Responder, Served};

use crate::frames::{CommandFrame, SensorFrame};

/// First two header bytes: `MW` (MARC wire).
pub const MAGIC: [u8; 2] = *b"MW";
/// The wire version this code reads and writes. A change of the header, of the payload types'
/// layout or of their meaning bumps it.
pub const WIRE_VERSION: u8 = 1;
/// Header bytes: magic (2), version (1), kind (1), sequence (u32 little-endian, 4).
pub const HEADER_LEN: usize = 8;
/// CRC-32 bytes after the payload (little-endian).
pub const CRC_LEN: usize = 4;
/// The frame delimiter; COBS keeps it out of the stuffed bytes.
pub const DELIMITER: u8 = 0x00;

/// Largest payload of any kind, bytes (postcard `MaxSize` of the frame types).
pub const MAX_PAYLOAD_LEN: usize = max(SensorFrame::MAX_WIRE_SIZE, CommandFrame::MAX_WIRE_SIZE);
/// Largest unstuffed frame (header, payload, CRC), bytes: the decoder's buffer.
pub const MAX_FRAME_LEN: usize = HEADER_LEN + MAX_PAYLOAD_LEN + CRC_LEN;

/// Largest encoded frame (both delimiters included) for a payload of up to `payload_len`
/// bytes: COBS adds at most one byte per 254.
pub const fn max_encoded_len(payload_len: usize) -> usize {
    2 + cobs::max_encoding_length(HEADER_LEN + payload_len + CRC_LEN)
}

/// Largest encoded sensor frame, bytes.
pub const SENSOR_MAX_ENCODED_LEN: usize = max_encoded_len(SensorFrame::MAX_WIRE_SIZE);
/// Largest encoded command frame, bytes.
pub const COMMAND_MAX_ENCODED_LEN: usize = max_encoded_len(CommandFrame::MAX_WIRE_SIZE);
/// An encoded reset frame, bytes (its payload is empty).
pub const RESET_ENCODED_LEN: usize = max_encoded_len(0);
/// Largest encoded frame of any kind: a transmit buffer of this size always suffices.
pub const MAX_ENCODED_LEN: usize = max_encoded_len(MAX_PAYLOAD_LEN);

const fn max(a: usize, b: usize) -> usize {
    if a > b { a } else { b }
}

/// What a frame carries (header byte 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// A [`SensorFrame`] (host to controller).
    Sensor = 1,
    /// A [`CommandFrame`] (controller to host).
    Command = 2,
    /// A new run starts: the receiver forgets the sender's sequence history (and the
    /// controller side resets the controller). Empty payload.
    Reset = 3,
}

impl Kind {
    /// The header byte.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The kind of a header byte, if it is one.
    pub const fn from_code(code: u8) -> Option<Kind> {
        match code {
            1 => Some(Kind::Sensor),
            2 => Some(Kind::Command),
            3 => Some(Kind::Reset),
            _ => None,
        }
    }
}

/// A frame's content.
// No heap in no_std: the frames travel by value, as `Controller::step` takes and returns them.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    /// A sensor frame.
    Sensor(SensorFrame),
    /// A command frame.
    Command(CommandFrame),
    /// A reset.
    Reset,
}

impl Message {
    /// Its header kind.
    pub const fn kind(&self) -> Kind {
        match self {
            Message::Sensor(_) => Kind::Sensor,
            Message::Command(_) => Kind::Command,
            Message::Reset => Kind::Reset,
        }
    }
}

/// One decoded frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The sender's link sequence number (header), one more per frame sent, wrapping; not the
    /// payload's own `sequence`.
    pub sequence: u32,
    /// What it carries.
    pub message: Message,
}
