//! Fixed transforms: [`FrameSpec`] (URDF xyz + rpy) to and from [`Pose`] (rotation matrix +
//! translation), in `f64`.
//!
//! Poses are built with [`marc_ik::pose::pose_from_spec`], the same convention the IK model uses
//! (`R = Rz(yaw) · Ry(pitch) · Rx(roll)`), so a composed mount means the same thing on both sides.

use marc_ik::FrameSpec;
use marc_ik::pose::{self, Pose};
use nalgebra::Matrix3;

/// `|cos(pitch)|` below this is treated as gimbal lock (pitch = ±π/2).
const GIMBAL_EPS: f64 = 1e-12;

/// The pose of a URDF transform.
pub fn pose_of(frame: &FrameSpec) -> Pose<f64> {
    pose::pose_from_spec(frame)
}

/// Roll, pitch, yaw (rad) of a rotation matrix with `R = Rz(yaw) · Ry(pitch) · Rx(roll)`:
/// pitch in [-π/2, π/2], roll and yaw in (-π, π]. At gimbal lock (pitch = ±π/2) roll is 0 and
/// yaw takes the whole rotation about z.
///
/// Exact for the identity (and for any matrix whose off-diagonal entries are ±0 and diagonal 1):
/// it returns `[0.0, 0.0, 0.0]`, positive zeros.
pub fn rpy_from_rotation(r: &Matrix3<f64>) -> [f64; 3] {
    // R = [[cy cp, cy sp sr - sy cr, cy sp cr + sy sr],
    //      [sy cp, sy sp sr + cy cr, sy sp cr - cy sr],
    //      [ -sp,  cp sr,            cp cr          ]]
    let cp = (r[(0, 0)] * r[(0, 0)] + r[(1, 0)] * r[(1, 0)]).sqrt();
    let pitch = (-r[(2, 0)]).atan2(cp);
    let (roll, yaw) = if cp > GIMBAL_EPS {
        (r[(2, 1)].atan2(r[(2, 2)]), r[(1, 0)].atan2(r[(0, 0)]))
    } else {
        // sp = ±1: R[0][1] = -sy cr + cy sp sr; with roll = 0, R = Rz(yaw) Ry(±π/2):
        // R[0][1] = -sy, R[1][1] = cy.
        (0.0, (-r[(0, 1)]).atan2(r[(1, 1)]))
    };
    // Adding +0.0 turns -0.0 (atan2(-0, 1)) into +0.0 and changes nothing else.
    [roll + 0.0, pitch + 0.0, yaw + 0.0]
}

/// The URDF transform of a pose (the inverse of [`pose_of`] up to rounding; exact for pure
/// translations).
pub fn frame_of_pose(p: &Pose<f64>) -> FrameSpec {
    let t = p.translation.vector;
    FrameSpec { xyz: [t.x + 0.0, t.y + 0.0, t.z + 0.0], rpy: rpy_from_rotation(p.rotation.matrix()) }
}

/// Composes URDF transforms left to right (`a * b * ...`) into one.
///
/// A single transform is returned as it is (no round trip through a matrix).
pub fn compose(frames: &[FrameSpec]) -> FrameSpec {
    match frames {
        [] => FrameSpec::IDENTITY,
        [one] => *one,
        _ => {
            let p = frames.iter().fold(Pose::identity(), |acc, f| acc * pose_of(f));
            frame_of_pose(&p)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>) -> bool {
        (a - b).norm() < 1e-14
    }

    #[test]
    fn identity_is_exact() {
        let rpy = rpy_from_rotation(&Matrix3::identity());
        assert_eq!(rpy.map(f64::to_bits), [0.0f64; 3].map(f64::to_bits));
        // The matrix `pose_from_spec` builds for rpy = 0 has -0.0 entries.
        let p = pose_of(&FrameSpec::IDENTITY);
        let rpy = rpy_from_rotation(p.rotation.matrix());
        assert_eq!(rpy.map(f64::to_bits), [0.0f64; 3].map(f64::to_bits));
    }

    #[test]
    fn round_trip() {
        let cases = [
            [0.3, -0.4, 1.2],
            [-2.9, 1.4, -3.0],
            [3.1, 0.0, 0.5],
            [0.0, 0.0, core::f64::consts::PI],
            [0.2, -1.5, 0.1],
        ];
        for rpy in cases {
            let f = FrameSpec { xyz: [0.1, -0.2, 0.3], rpy };
            let back = frame_of_pose(&pose_of(&f));
            assert!(close(pose_of(&back).rotation.matrix(), pose_of(&f).rotation.matrix()), "{rpy:?}");
            for (a, b) in back.rpy.iter().zip(rpy.iter()) {
                assert!((a - b).abs() < 1e-12, "{rpy:?} -> {:?}", back.rpy);
            }
        }
    }

    #[test]
    fn gimbal_lock() {
        use core::f64::consts::FRAC_PI_2;
        for (pitch, yaw) in [(FRAC_PI_2, 0.7), (-FRAC_PI_2, -1.1)] {
            let f = FrameSpec { xyz: [0.0; 3], rpy: [0.0, pitch, yaw] };
            let r = pose_of(&f);
            let back = pose_of(&frame_of_pose(&r));
            assert!(close(back.rotation.matrix(), r.rotation.matrix()));
        }
    }

    #[test]
    fn translations_compose_exactly() {
        let a = FrameSpec::translation(0.25, 0.0, 0.40);
        let b = FrameSpec::translation(0.0, 0.22, 0.30);
        let c = compose(&[a, b]);
        assert_eq!(c, FrameSpec::translation(0.25, 0.22, 0.40 + 0.30));
        assert_eq!(c.xyz[2], 0.70);
    }
}
