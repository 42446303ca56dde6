//! The controller's end of the wire in hardware-in-the-loop runs: bytes in, the streaming
//! [`Decoder`], `Controller::step` on each sensor frame, the encoded command frame out. The same
//! code answers in process, in the host's `marc hil-serve` and in the firmware's `wire_loop`.
//!
//! - a sensor frame: [`Controller::step`], answered with its command frame;
//! - a reset frame: [`Controller::reset`], answered with a reset frame of this side's own (the
//!   plant waits for it before the run's first sensor frame: lockstep across a reset too);
//! - a command frame (the other side's kind): ignored, counted in the decoder's stats;
//! - a dropped frame: nothing is sent (the decoder counts why).

use super::{Decoder, DropReason, EncodeError, LinkStats, Message, encode_command, encode_reset};
use crate::controller::Controller;
use crate::frames::{CommandFrame, Faults, SensorFrame};

/// What one pushed byte led to. The bytes to send, if any, are `out[..len]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Served {
    /// A sensor frame was stepped; `out[..len]` is its command frame.
    Command {
        /// Encoded bytes in `out`.
        len: usize,
        /// The command's fault bits.
        faults: Faults,
    },
    /// A reset frame: the controller was reset; `out[..len]` is the reset frame that says so.
    Reset {
        /// Encoded bytes in `out`.
        len: usize,
    },
    /// A decoded frame of a kind the controller does not take (a command frame); nothing sent.
    Ignored,
    /// A frame was dropped; nothing sent.
    Dropped(DropReason),
    /// The answer did not fit `out` ([`super::MAX_ENCODED_LEN`] always fits); nothing sent.
    EncodeFailed(EncodeError),
}

/// The controller side of a wire link: the decoder, this side's link sequence number and the
/// last sensor frame stepped (for [`Responder::hold`]). 820 bytes or so; no heap.
#[derive(Debug)]
pub struct Responder {
    decoder: Decoder,
    /// Link sequence number of the next frame this side sends.
    sequence: u32,
    /// The last sensor frame stepped since the last reset.
    last_frame: Option<SensorFrame>,
}

impl Default for Responder {
    fn default() -> Self {
        Self::new()
    }
}

impl Responder {
    /// A responder at power-up: the decoder hunting for a delimiter, nothing sent yet.
    pub const fn new() -> Self {
        Responder { decoder: Decoder::new(), sequence: 0, last_frame: None }
    }

    /// Feeds one received byte; at the end of a frame, serves it with `controller` and writes
    /// the answer into `out` (see [`Served`]). `None` while a frame is incomplete.
    pub fn push(&mut self, byte: u8, controller: &mut Controller<'_>, out: &mut [u8]) -> Option<Served> {
        let frame = match self.decoder.push(byte)? {
            Ok(frame) => frame,
            Err(reason) => return Some(Served::Dropped(reason)),
        };
        let served = match frame.message {
            Message::Sensor(sensor) => {
                let command = controller.step(&sensor);
                self.last_frame = Some(sensor);
                self.send_command(&command, out)
            }
            Message::Reset => {
                controller.reset();
                self.last_frame = None;
                match encode_reset(self.sequence, out) {
                    Ok(len) => {
                        self.sequence = self.sequence.wrapping_add(1);
                        Served::Reset { len }
                    }
                    Err(e) => Served::EncodeFailed(e),
                }
            }
            Message::Command(_) => Served::Ignored,
        };
        Some(served)
    }

    /// The hold command with `faults` for the last sensor frame stepped, encoded into `out`
    /// (a watchdog's answer when frames stop coming); `None` when none was stepped since the
    /// last reset (there is nothing to hold yet). The controller's state is not changed.
    pub fn hold(&mut self, controller: &Controller<'_>, faults: Faults, out: &mut [u8]) -> Option<Served> {
        let frame = self.last_frame.as_ref()?;
        let command = controller.hold(frame, faults);
        Some(self.send_command(&command, out))
    }

    /// What the decoder has seen.
    pub const fn stats(&self) -> &LinkStats {
        self.decoder.stats()
    }

    fn send_command(&mut self, command: &CommandFrame, out: &mut [u8]) -> Served {
        match encode_command(self.sequence, command, out) {
            Ok(len) => {
                self.sequence = self.sequence.wrapping_add(1);
                Served::Command { len, faults: command.status.faults }
            }
            Err(e) => Served::EncodeFailed(e),
        }
    }
}
