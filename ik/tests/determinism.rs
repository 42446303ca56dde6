//! Determinism: the same inputs give the same bits. A golden FNV-1a hash over FK, arm angle and
//! IK results pins the exact output; the firmware build must reproduce it (libm only, no FMA).

mod common;

use common::{Rng, left};
use marc_ik::{ARM_DOF, ArmModel, Real, ToolFrame};

struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}

fn digest<T: Real>(arm: &ArmModel<T>, to_bytes: impl Fn(T) -> Vec<u8>) -> u64 {
    let mut rng = Rng::new(0xD37E_0001);
    let mut h = Fnv::new();
    for _ in 0..2000 {
        let q: [T; ARM_DOF] = rng.config(arm);
        let target = arm.forward(&q, ToolFrame::Fingertips);
        for x in target.rotation.matrix().iter().chain(target.translation.vector.iter()) {
            h.bytes(&to_bytes(*x));
        }
        h.bytes(&to_bytes(arm.arm_angle(&q).expect("finite")));
        let start: [T; ARM_DOF] = rng.config(arm);
        match arm.solve_nearest(&target, ToolFrame::Fingertips, &start) {
            Ok(sol) => sol.q.iter().for_each(|x| h.bytes(&to_bytes(*x))),
            Err(e) => h.bytes(&[e as u8]),
        }
    }
    h.0
}

/// Recompute with `cargo test -p marc-ik --test determinism -- --nocapture` after an intended
/// change to the numerics, and say why in the commit.
const GOLDEN_F64: u64 = 0x4612_da56_f261_0c71;
const GOLDEN_F32: u64 = 0xea63_5460_112c_fd78;

#[test]
fn golden_hash_f64() {
    let h = digest(&left::<f64>(), |x| x.to_bits().to_le_bytes().to_vec());
    println!("f64 digest {h:#018x}");
    assert_eq!(h, GOLDEN_F64, "f64 digest changed: {h:#018x}");
}

#[test]
fn golden_hash_f32() {
    let h = digest(&left::<f32>(), |x| x.to_bits().to_le_bytes().to_vec());
    println!("f32 digest {h:#018x}");
    assert_eq!(h, GOLDEN_F32, "f32 digest changed: {h:#018x}");
}

#[test]
fn f32_and_f64_models_agree() {
    let a32 = left::<f32>();
    let a64 = left::<f64>();
    let mut rng = Rng::new(0xD37E_0002);
    for _ in 0..2000 {
        let q: [f64; ARM_DOF] = rng.config(&a64);
        let p64 = a64.forward(&q, ToolFrame::Fingertips);
        let p32 = a32.forward(&q.map(|x| x as f32), ToolFrame::Fingertips);
        let d = (p64.translation.vector - p32.translation.vector.map(|x| x as f64)).norm();
        assert!(d < 1e-5, "f32 FK differs by {d} m");
    }
}
