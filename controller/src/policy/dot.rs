//! Dot products with a fixed set of partial sums: deterministic *and* vectorisable.
//!
//! A single running sum is one long dependency chain (latency-bound, and the compiler may not
//! reorder f32 additions to vectorise it). Here the summation order is part of the definition:
//!
//! ```text
//!   s[k] = Σ_{c = 0, 1, …} w[8c + k]·x[8c + k]     k = 0..8, each sum in increasing c,
//!                                                  starting from +0.0
//!   dot  = (((s0 + s4) + (s2 + s6)) + ((s1 + s5) + (s3 + s7))) + tail
//!   tail = Σ_{i ≥ 8·⌊n/8⌋} w[i]·x[i]               the last n mod 8 products, in order, from +0.0
//! ```
//!
//! Every product and sum is a separately rounded f32 operation (no fused multiply-add), so the
//! result has the same bits on every IEEE-754 target at every optimisation level. The eight
//! lanes map onto two 4-wide SSE/NEON registers on the host (or one AVX register) and onto eight
//! of the Cortex-M4F's 32 single-precision registers; the combination tree is the one a
//! horizontal SIMD reduction does (high half onto low half, twice).

/// Number of partial sums ([`dot`]).
pub const LANES: usize = 8;

/// A weight as stored: an `f32` (the trainer's own buffers) or its 4 little-endian bytes
/// (bundle bytes, zero-copy). Both read to the same value, so both paths give the same bits.
pub(crate) trait Weight: Copy {
    fn value(self) -> f32;
}

impl Weight for f32 {
    #[inline(always)]
    fn value(self) -> f32 {
        self
    }
}

impl Weight for [u8; 4] {
    #[inline(always)]
    fn value(self) -> f32 {
        f32::from_le_bytes(self)
    }
}

/// The partial sums of one dot product before they are combined: `lanes[k]` is `s[k]` of the
/// [module documentation](self), `tail` the sequential sum of the last `n mod 8` products.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Partial {
    pub(crate) lanes: [f32; LANES],
    pub(crate) tail: f32,
}

impl Partial {
    pub(crate) const ZERO: Self = Self { lanes: [0.0; LANES], tail: 0.0 };
}

/// The partial sums of `w · x` (equal lengths: callers guarantee it, [`dot`] truncates). Not
/// inlined: one copy of the unrolled loop for every layer (inlined into each, the firmware
/// grew about 1 KB at opt-level "s").
#[inline(never)]
pub(crate) fn partial<W: Weight>(w: &[W], x: &[f32]) -> Partial {
    let (w_lanes, w_tail) = w.as_chunks::<LANES>();
    let (x_lanes, x_tail) = x.as_chunks::<LANES>();
    // Eight named accumulators, not an array the loop indexes: at opt-level "s" the array stayed
    // on the stack (a load and a store per product, about 11 Thumb-2 instructions a product);
    // named, they live in FPU registers. The same products and sums in the same order.
    let [mut s0, mut s1, mut s2, mut s3, mut s4, mut s5, mut s6, mut s7] = [0.0f32; LANES];
    for (wc, xc) in w_lanes.iter().zip(x_lanes) {
        let [w0, w1, w2, w3, w4, w5, w6, w7] = *wc;
        let [x0, x1, x2, x3, x4, x5, x6, x7] = *xc;
        s0 += w0.value() * x0;
        s1 += w1.value() * x1;
        s2 += w2.value() * x2;
        s3 += w3.value() * x3;
        s4 += w4.value() * x4;
        s5 += w5.value() * x5;
        s6 += w6.value() * x6;
        s7 += w7.value() * x7;
    }
    let lanes = [s0, s1, s2, s3, s4, s5, s6, s7];
    let mut tail = 0.0f32;
    for (wv, xv) in w_tail.iter().zip(x_tail) {
        tail += wv.value() * *xv;
    }
    Partial { lanes, tail }
}

/// The fixed combination tree: what a horizontal SIMD reduction computes (high half onto low
/// half, twice), then the tail.
#[inline(always)]
pub(crate) fn combine(p: &Partial) -> f32 {
    let [s0, s1, s2, s3, s4, s5, s6, s7] = p.lanes;
    (((s0 + s4) + (s2 + s6)) + ((s1 + s5) + (s3 + s7))) + p.tail
}

/// `Σ w[i]·x[i]` over the first `min(w.len(), x.len())` entries, in the fixed order of the
/// [module documentation](self): the trainer calls this to reproduce deployment bit for bit.
pub fn dot(w: &[f32], x: &[f32]) -> f32 {
    let n = if w.len() < x.len() { w.len() } else { x.len() };
    match (w.get(..n), x.get(..n)) {
        (Some(w), Some(x)) => combine(&partial(w, x)),
        // Unreachable: `n` is at most either length.
        _ => 0.0,
    }
}
