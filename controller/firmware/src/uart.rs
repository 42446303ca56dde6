//! The CMSDK APB UART of the mps2-an386 board (ARM's Cortex-M System Design Kit UART, QEMU's
//! `cmsdk-apb-uart`), polled: no interrupts, no FIFO (one byte each way).
//!
//! Registers, 32 bits each, at the UART's base: DATA (+0x0; a read takes the received byte, a
//! write sends one), STATE (+0x4; bit 0 TX buffer full, bit 1 RX buffer full), CTRL (+0x8;
//! bit 0 TX enable, bit 1 RX enable), BAUDDIV (+0x10; core clock / baud, at least 16).
//! All register access is in [`Uart::read`] and [`Uart::write`], the only `unsafe` here.

use core::sync::atomic::{AtomicBool, Ordering};

/// UART0's base address on mps2-an386 (QEMU connects it to `-serial`).
const UART0_BASE: usize = 0x4000_4000;

const DATA: usize = 0x0;
const STATE: usize = 0x4;
const CTRL: usize = 0x8;
const BAUDDIV: usize = 0x10;

const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_ENABLE: u32 = 1 << 0;
const CTRL_RX_ENABLE: u32 = 1 << 1;

/// Polls of a full TX buffer before a byte is given up (QEMU drains it at once unless the
/// host end stops reading).
const TX_SPIN_LIMIT: u32 = 1_000_000;

static TAKEN: AtomicBool = AtomicBool::new(false);

/// UART0, owned: [`Uart::uart0`] hands it out once, so no other code touches its registers.
pub struct Uart {
    base: usize,
}

impl Uart {
    /// UART0, the first time; `None` after.
    pub fn uart0() -> Option<Uart> {
        (!TAKEN.swap(true, Ordering::AcqRel)).then_some(Uart { base: UART0_BASE })
    }

    /// Sets the baud divisor (`core_hz / baud`) and enables receive and transmit.
    pub fn enable(&mut self, bauddiv: u32) {
        self.write(BAUDDIV, bauddiv.max(16));
        self.write(CTRL, CTRL_TX_ENABLE | CTRL_RX_ENABLE);
    }

    /// The received byte, if one is waiting.
    pub fn try_read(&mut self) -> Option<u8> {
        (self.read(STATE) & STATE_RX_FULL != 0).then(|| (self.read(DATA) & 0xFF) as u8)
    }

    /// Sends `bytes`, waiting while the TX buffer is full; returns how many went out (fewer
    /// when the buffer stayed full for [`TX_SPIN_LIMIT`] polls: the rest are dropped, and the
    /// receiver's decoder drops the truncated frame).
    pub fn write_all(&mut self, bytes: &[u8]) -> usize {
        for (sent, &byte) in bytes.iter().enumerate() {
            let mut spins = 0u32;
            while self.read(STATE) & STATE_TX_FULL != 0 {
                spins += 1;
                if spins >= TX_SPIN_LIMIT {
                    return sent;
                }
            }
            self.write(DATA, u32::from(byte));
        }
        bytes.len()
    }

    #[allow(unsafe_code)]
    fn read(&self, offset: usize) -> u32 {
        // SAFETY: `base + offset` is one of the UART's 32-bit registers (offsets above, all
        // 4-byte aligned, inside its 4 KiB block): device memory, always mapped on this board,
        // never a Rust object. Volatile, so every poll reads the device. Reads have no side
        // effect but DATA's (it takes the received byte), and only this `Uart`, of which there
        // is one, reads it.
        unsafe { core::ptr::read_volatile((self.base + offset) as *const u32) }
    }

    #[allow(unsafe_code)]
    fn write(&mut self, offset: usize, value: u32) {
        // SAFETY: as in `read`: an aligned register of this UART, which `&mut self` owns
        // alone; no Rust object lives at the address.
        unsafe { core::ptr::write_volatile((self.base + offset) as *mut u32, value) }
    }
}
