//! The two mps2-an386 peripherals `wire_loop` uses, polled (no interrupts): UART0 and TIMER0,
//! both from ARM's Cortex-M System Design Kit (QEMU's `cmsdk-apb-uart`, `cmsdk-apb-timer`).
//!
//! - UART0 at 0x4000_4000: DATA (+0x0; a read takes the received byte, a write sends one),
//!   STATE (+0x4; bit 0 TX buffer full, bit 1 RX buffer full), CTRL (+0x8; bit 0 TX enable,
//!   bit 1 RX enable), BAUDDIV (+0x10; core clock / baud, at least 16). No FIFO: one byte
//!   each way.
//! - TIMER0 at 0x4000_0000: CTRL (+0x0; bit 0 enable), VALUE (+0x4), RELOAD (+0x8); a 32-bit
//!   down-counter at the 25 MHz peripheral clock.
//!
//! All register access goes through [`Block::read`] and [`Block::write`], the only `unsafe`
//! here; [`Board::take`] hands the peripherals out once, so nothing else touches them.

use core::sync::atomic::{AtomicBool, Ordering};

const UART0_BASE: usize = 0x4000_4000;
const TIMER0_BASE: usize = 0x4000_0000;

const UART_DATA: usize = 0x0;
const UART_STATE: usize = 0x4;
const UART_CTRL: usize = 0x8;
const UART_BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_ENABLE: u32 = 1 << 0;
const CTRL_RX_ENABLE: u32 = 1 << 1;

const TIMER_CTRL: usize = 0x0;
const TIMER_VALUE: usize = 0x4;
const TIMER_RELOAD: usize = 0x8;
const TIMER_ENABLE: u32 = 1 << 0;

/// Polls of a full TX buffer before a byte is given up (QEMU drains it at once unless the
/// host end stops reading).
const TX_SPIN_LIMIT: u32 = 1_000_000;

static TAKEN: AtomicBool = AtomicBool::new(false);

/// One peripheral's 4 KiB register block.
struct Block {
    base: usize,
}

impl Block {
    #[allow(unsafe_code)]
    fn read(&self, offset: usize) -> u32 {
        // SAFETY: `base` is UART0's or TIMER0's block and `offset` one of its 32-bit registers
        // (the constants above: 4-byte aligned, inside the block): device memory, always mapped
        // on this board, never a Rust object. Volatile, so every poll reads the device. Only
        // UART DATA's read has a side effect (it takes the received byte), and only the one
        // `Uart` reads it.
        unsafe { core::ptr::read_volatile((self.base + offset) as *const u32) }
    }

    #[allow(unsafe_code)]
    fn write(&mut self, offset: usize, value: u32) {
        // SAFETY: as in `read`; `&mut self` is the block's only owner (see `Board::take`).
        unsafe { core::ptr::write_volatile((self.base + offset) as *mut u32, value) }
    }
}

/// The peripherals, owned.
pub struct Board {
    /// UART0 (QEMU's `-serial`).
    pub uart0: Uart,
    /// TIMER0.
    pub timer0: Timer,
}

impl Board {
    /// The peripherals, the first time; `None` after.
    pub fn take() -> Option<Board> {
        (!TAKEN.swap(true, Ordering::AcqRel)).then_some(Board {
            uart0: Uart { regs: Block { base: UART0_BASE } },
            timer0: Timer { regs: Block { base: TIMER0_BASE } },
        })
    }
}

/// A CMSDK UART, polled.
pub struct Uart {
    regs: Block,
}

impl Uart {
    /// Sets the baud divisor (`core_hz / baud`) and enables receive and transmit.
    pub fn enable(&mut self, bauddiv: u32) {
        self.regs.write(UART_BAUDDIV, bauddiv.max(16));
        self.regs.write(UART_CTRL, CTRL_TX_ENABLE | CTRL_RX_ENABLE);
    }

    /// The received byte, if one is waiting.
    pub fn try_read(&mut self) -> Option<u8> {
        (self.regs.read(UART_STATE) & STATE_RX_FULL != 0).then(|| (self.regs.read(UART_DATA) & 0xFF) as u8)
    }

    /// Sends `bytes`, waiting while the TX buffer is full; returns how many went out (fewer
    /// when the buffer stayed full for [`TX_SPIN_LIMIT`] polls: the rest are dropped, and the
    /// receiver's decoder drops the truncated frame).
    pub fn write_all(&mut self, bytes: &[u8]) -> usize {
        for (sent, &byte) in bytes.iter().enumerate() {
            let mut spins = 0u32;
            while self.regs.read(UART_STATE) & STATE_TX_FULL != 0 {
                spins += 1;
                if spins >= TX_SPIN_LIMIT {
                    return sent;
                }
            }
            self.regs.write(UART_DATA, u32::from(byte));
        }
        bytes.len()
    }
}

/// A CMSDK timer, free-running over 32 bits.
pub struct Timer {
    regs: Block,
}

impl Timer {
    /// Starts counting down from `u32::MAX`, reloading there (171 s per wrap at 25 MHz).
    pub fn start_free_running(&mut self) {
        self.regs.write(TIMER_CTRL, 0);
        self.regs.write(TIMER_RELOAD, u32::MAX);
        self.regs.write(TIMER_VALUE, u32::MAX);
        self.regs.write(TIMER_CTRL, TIMER_ENABLE);
    }

    /// Ticks so far, counting up (wraps at 2^32: take differences with `wrapping_sub`).
    pub fn now(&self) -> u32 {
        u32::MAX - self.regs.read(TIMER_VALUE)
    }
}
