//! The one seeded RNG of the test suites and benches (SplitMix64: small, the same sequence on
//! every machine). Included with `#[path]` by `ik/tests/common`, `controller/tests/support` and
//! `benches/support`, so that no crate needs a dev-only dependency for it.
#![allow(dead_code)]

use marc_ik::{ARM_DOF, ArmModel, Real};

/// SplitMix64.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// A configuration uniformly inside the joint limits of `arm`.
    pub fn config<T: Real>(&mut self, arm: &ArmModel<T>) -> [T; ARM_DOF] {
        let mut q = [T::zero(); ARM_DOF];
        for (x, (lo, hi)) in q.iter_mut().zip(arm.lower_limits().iter().zip(arm.upper_limits())) {
            *x = T::of(self.uniform(lo.to_f64(), hi.to_f64()));
        }
        q
    }
}
