//! The boundary between the harness's nalgebra f64 poses and rapier's glam f32 poses.
//!
//! rapier3d 0.36 is built with its default `f32` feature and its public math types are glam
//! ([`Vector`] = `glam::Vec3`, [`RPose`] = `glamx::Pose3`, rotations `glam::Quat`). Everything the
//! harness hands in is checked here once (finite, a proper rotation) and rounded to f32; what comes
//! back is widened to f64 and re-orthonormalised through a unit quaternion.

use marc_ik::Pose;
use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

/// Largest entry of `RᵀR − I` accepted for a pose's rotation (a rotation matrix rebuilt from f64
/// quaternions or Euler angles is far inside; a scaled or sheared matrix is far outside).
const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

/// Why a pose was refused at the boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PoseProblem {
    /// A translation or rotation entry is NaN or infinite.
    NonFinite,
    /// The rotation matrix is not orthonormal with determinant +1.
    NotARotation,
}

/// Checks `pose` and converts it to rapier's f32 pose.
pub(crate) fn to_rapier(pose: &Pose<f64>) -> Result<RPose, PoseProblem> {
    let t = pose.translation.vector;
    let r = pose.rotation.matrix();
    if !t.iter().chain(r.iter()).all(|v| v.is_finite()) {
        return Err(PoseProblem::NonFinite);
    }
    let gram = r.transpose() * r;
    let mut worst = 0.0_f64;
    for i in 0..3 {
        for j in 0..3 {
            let ideal = if i == j { 1.0 } else { 0.0 };
            worst = worst.max((gram[(i, j)] - ideal).abs());
        }
    }
    if !(worst <= ORTHONORMAL_TOLERANCE) || !(r.determinant() > 0.0) {
        return Err(PoseProblem::NotARotation);
    }
    let q = UnitQuaternion::from_rotation_matrix(&pose.rotation);
    let rotation = Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize();
    Ok(RPose::from_parts(Vector::new(t.x as f32, t.y as f32, t.z as f32), rotation))
}

/// Converts a rapier pose back to the harness's pose type (f64, rotation matrix).
pub(crate) fn from_rapier(pose: &RPose) -> Pose<f64> {
    let q = pose.rotation;
    let unit = UnitQuaternion::new_normalize(Quaternion::new(
        f64::from(q.w),
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
    ));
    let t = pose.translation;
    Pose::from_parts(
        Translation3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)),
        unit.to_rotation_matrix(),
    )
}

/// Converts a rapier vector to an f64 array.
pub(crate) fn vec_from_rapier(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}
