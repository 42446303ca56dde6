//! [`InProcess`]: the controller in this process, every byte through the wire codec in memory.

use std::collections::VecDeque;
use std::time::Duration;

use marc_controller::Controller;
use marc_controller::wire::{LinkStats, MAX_ENCODED_LEN, Responder, Served};

use super::{HilError, Link};

/// A link to a [`Controller`] in this process: the plant's bytes go to a [`Responder`] as they
/// are sent (decoded byte by byte, stepped, encoded), and its answers wait in an inbox. The
/// frames are the bytes a remote link carries; only the transport is missing.
pub struct InProcess<'a> {
    controller: Controller<'a>,
    responder: Responder,
    inbox: VecDeque<u8>,
    out: [u8; MAX_ENCODED_LEN],
}

impl<'a> InProcess<'a> {
    /// A link to `controller`.
    pub fn new(controller: Controller<'a>) -> Self {
        InProcess {
            controller,
            responder: Responder::new(),
            inbox: VecDeque::new(),
            out: [0; MAX_ENCODED_LEN],
        }
    }

    /// The controller's decoder: what it received.
    pub fn controller_stats(&self) -> &LinkStats {
        self.responder.stats()
    }
}

impl Link for InProcess<'_> {
    fn send(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        for &byte in bytes {
            if let Some(Served::Command { len, .. } | Served::Reset { len }) =
                self.responder.push(byte, &mut self.controller, &mut self.out)
            {
                self.inbox.extend(self.out.get(..len).unwrap_or_default());
            }
        }
        Ok(())
    }

    /// What the controller answered so far; `Ok(0)` at once when nothing (the controller runs
    /// inside [`Link::send`]: see [`Link::answers_at_once`]).
    fn recv(&mut self, buf: &mut [u8], _timeout: Duration) -> Result<usize, HilError> {
        let n = buf.len().min(self.inbox.len());
        for (slot, byte) in buf.iter_mut().zip(self.inbox.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }

    fn peer(&self) -> String {
        "the in-process controller".into()
    }

    fn answers_at_once(&self) -> bool {
        true
    }

    /// As at power-up: the controller reset, a fresh responder (its decoder and sequence
    /// numbers from zero).
    fn restart_remote(&mut self) -> bool {
        self.controller.reset();
        self.responder = Responder::new();
        true
    }

    fn remote_stats(&self) -> Option<LinkStats> {
        Some(*self.responder.stats())
    }
}
