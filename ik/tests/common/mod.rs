//! Shared helpers for the ik integration tests: a seeded RNG and pose comparisons.
#![allow(dead_code)]

use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, Pose, RIGHT_ARM, Real, pose};

/// SplitMix64: small, seeded, the same sequence everywhere.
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
    /// A configuration uniformly inside the joint limits of `arm`.
    pub fn config<T: Real>(&mut self, arm: &ArmModel<T>) -> [T; ARM_DOF] {
        let mut q = [T::zero(); ARM_DOF];
        for (x, (lo, hi)) in q.iter_mut().zip(arm.lower_limits().iter().zip(arm.upper_limits())) {
            *x = T::of(self.uniform(lo.to_f64(), hi.to_f64()));
        }
        q
    }
}

pub fn left<T: Real>() -> ArmModel<T> {
    ArmModel::new(&LEFT_ARM).expect("shipped left arm is SRS")
}

pub fn right<T: Real>() -> ArmModel<T> {
    ArmModel::new(&RIGHT_ARM).expect("shipped right arm is SRS")
}

/// (position error m, rotation error rad) between two poses.
pub fn pose_error<T: Real>(a: &Pose<T>, b: &Pose<T>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm().to_f64();
    let dr = pose::rotation_distance(a.rotation.matrix(), b.rotation.matrix()).to_f64();
    (dp, dr)
}

pub fn max_joint_diff<T: Real>(a: &[T; ARM_DOF], b: &[T; ARM_DOF]) -> f64 {
    a.iter().zip(b.iter()).map(|(&x, &y)| (x - y).abs().to_f64()).fold(0.0, f64::max)
}
