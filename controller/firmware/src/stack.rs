//! Stack measurement by painting: fill the free stack with a pattern, run, find the lowest word
//! that was overwritten. Shared by the images (`#[path]`); its `unsafe` is scoped, each block
//! with its `// SAFETY:` comment.
#![allow(dead_code)] // each image uses part of it

/// The paint: a word the controller is unlikely to leave on the stack by chance (it is not a
/// small integer, not a plausible address in this memory map, and as an `f32` a NaN).
const PAINT: u32 = 0xFFC0_5AFE;

/// How much stack a call used.
#[derive(Clone, Copy, Debug)]
pub struct StackUse {
    /// Bytes below the caller's stack pointer that the call overwrote (its frame and every
    /// callee's: the high-water mark of the measured call).
    pub used: usize,
    /// Bytes from the top of the stack (`_stack_start`) down to the lowest overwritten word:
    /// everything, including `main`'s frame and the runtime's.
    pub from_top: usize,
    /// Bytes that were painted (the free stack at the time of the call).
    pub painted: usize,
}

/// The painted part of the stack: `[bottom, bottom + 4 · words)`, below the stack pointer
/// `sp` of the function that called [`paint`].
#[derive(Clone, Copy, Debug)]
pub struct Painted {
    top: usize,
    bottom: usize,
    sp: usize,
    words: usize,
}

/// The caller's stack pointer (inlined, so it is the caller's, not a frame of its own).
#[inline(always)]
pub fn sp() -> usize {
    cortex_m::register::msp::read() as usize & !3
}

/// Paints the free stack below `caller_sp` (the caller's [`sp`]; this function's own frame,
/// below it, is left out). Call [`Painted::scan`] after the measured calls.
#[allow(unsafe_code)]
#[inline(never)]
pub fn paint(caller_sp: usize) -> Painted {
    unsafe extern "C" {
        // cortex-m-rt 0.7's link.x: the initial stack pointer (top of RAM) and the stack's
        // lower end (the end of .bss/.uninit, 4-byte aligned; the same as `__sheap`).
        static _stack_start: u32;
        static _stack_end: u32;
    }
    let top = (&raw const _stack_start) as usize;
    let bottom = (&raw const _stack_end) as usize;
    let words = sp().min(caller_sp).saturating_sub(bottom) / 4;
    let base = bottom as *mut u32;
    // SAFETY: every word written is in [_stack_end, sp) for this frame's stack pointer: the
    // part of the stack region below the current stack pointer. cortex-m-rt's linker script
    // places no section there (it is what is left of RAM after .data/.bss/.uninit, which end
    // at `_stack_end`), nothing holds a reference into it (no Rust object lives below the
    // stack pointer, and this firmware has no heap), and it is free in the AAPCS sense: no
    // red zone, so no frame, this one included, keeps data below sp. No interrupt is
    // enabled, so no handler runs on this stack while we write; an exception frame pushed
    // there later would only overwrite paint (which the scan counts as used, never
    // unsound). The pointer is in bounds, 4-byte aligned (both ends are), and volatile
    // writes keep the compiler from eliding stores it cannot see read back through Rust
    // objects.
    for i in 0..words {
        unsafe { base.add(i).write_volatile(PAINT) };
    }
    Painted { top, bottom, sp: caller_sp, words }
}

impl Painted {
    /// The stack used below the painting caller's stack pointer since [`paint`]: the
    /// lowest overwritten word. Inlined into the function that called [`paint`], after the
    /// measured calls returned, so every painted word is below its stack pointer again.
    #[allow(unsafe_code)]
    #[inline(always)]
    pub fn scan(&self) -> StackUse {
        let base = self.bottom as *mut u32;
        // SAFETY: the words `paint` wrote, read back in the frame that painted them after
        // the measured calls returned: they are below its stack pointer, where no live
        // object is (those frames are gone); in bounds and 4-byte aligned; plain `u32`s
        // (any bit pattern is valid).
        let lowest = (0..self.words)
            .find(|&i| unsafe { base.add(i).read_volatile() } != PAINT)
            .map_or(self.sp, |i| self.bottom + 4 * i);
        StackUse {
            used: self.sp.saturating_sub(lowest),
            from_top: self.top - lowest,
            painted: self.words * 4,
        }
    }
}

/// Runs `f(arg)` with the free stack painted and returns its result and the stack it used.
///
/// `f` is called through `black_box`, so it is not inlined into this frame: all of its
/// locals live below the stack pointer read here, in the painted region. The result is
/// returned into this frame (one copy of it, above the painted region), then into the
/// caller's.
#[inline(never)]
pub fn measure<A, R>(f: fn(A) -> R, arg: A) -> (R, StackUse) {
    let painted = paint(sp());
    let result = core::hint::black_box(f)(arg);
    (result, painted.scan())
}
