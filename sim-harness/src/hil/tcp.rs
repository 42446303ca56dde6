//! [`TcpLink`]: the plant's end over TCP; [`serve`]: the controller's end over TCP (the host's
//! `marc hil-serve`).

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use marc_controller::Controller;
use marc_controller::wire::{LinkStats, MAX_ENCODED_LEN, Responder, Served};

use super::{HilError, Link};

/// A TCP connection to a controller (`marc hil-serve`, or QEMU's serial port). Nagle's
/// algorithm is off: a frame goes out when it is written, not with the next one.
pub struct TcpLink {
    stream: TcpStream,
    peer: SocketAddr,
}

impl TcpLink {
    /// Connects to `addr`, waiting at most `timeout`.
    pub fn connect(addr: SocketAddr, timeout: Duration) -> Result<Self, HilError> {
        let stream = TcpStream::connect_timeout(&addr, timeout)
            .map_err(|source| HilError::Io { what: format!("connecting to {addr}"), source })?;
        Self::from_stream(stream)
    }

    /// The link over an accepted or connected stream.
    pub fn from_stream(stream: TcpStream) -> Result<Self, HilError> {
        let peer = stream.peer_addr().map_err(|source| HilError::Io { what: "a TCP peer".into(), source })?;
        stream
            .set_nodelay(true)
            .map_err(|source| HilError::Io { what: format!("TCP_NODELAY to {peer}"), source })?;
        Ok(TcpLink { stream, peer })
    }
}

impl Link for TcpLink {
    fn send(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        self.stream
            .write_all(bytes)
            .map_err(|source| HilError::Io { what: format!("sending to {}", self.peer), source })
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, HilError> {
        // A zero timeout means "block forever" to set_read_timeout: wait a microsecond at least.
        let timeout = timeout.max(Duration::from_micros(1));
        let io = |source| HilError::Io { what: format!("receiving from {}", self.peer), source };
        self.stream.set_read_timeout(Some(timeout)).map_err(io)?;
        match self.stream.read(buf) {
            Ok(0) => Err(HilError::Closed { peer: self.peer() }),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(io(e)),
        }
    }

    fn peer(&self) -> String {
        format!("tcp {}", self.peer)
    }
}

/// The controller's end of a link over `stream` until the peer closes it: every byte into a
/// [`Responder`], every answer written back at once. Returns what the controller's decoder saw.
pub fn serve(controller: &mut Controller<'_>, stream: &mut TcpStream) -> std::io::Result<LinkStats> {
    stream.set_nodelay(true)?;
    let mut responder = Responder::new();
    let mut buf = [0u8; 4096];
    let mut out = [0u8; MAX_ENCODED_LEN];
    loop {
        let n = match stream.read(&mut buf) {
            Ok(0) => return Ok(*responder.stats()),
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            // A peer that resets the connection ends the run as a close does.
            Err(e) if e.kind() == ErrorKind::ConnectionReset => return Ok(*responder.stats()),
            Err(e) => return Err(e),
        };
        for &byte in buf.get(..n).unwrap_or_default() {
            if let Some(Served::Command { len, .. } | Served::Reset { len }) =
                responder.push(byte, controller, &mut out)
            {
                stream.write_all(out.get(..len).unwrap_or_default())?;
            }
        }
    }
}
