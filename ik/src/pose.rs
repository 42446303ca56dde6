//! Poses and elementary rotations, built with this crate's deterministic maths.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

use crate::real::{self, Real};
use crate::spec::FrameSpec;

/// A rigid transform stored as a rotation matrix and a translation (m).
///
/// A matrix rather than a quaternion: the kinematics compose and read rotation entries directly,
/// and no conversion (with its own rounding) sits between the chain and the closed-form solver.
pub type Pose<T> = IsometryMatrix3<T>;

/// Rotation about the z axis by `a` rad.
pub fn rot_z<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = real::sin_cos(a);
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(c, -s, o, s, c, o, o, o, l)
}

/// Rotation about the y axis by `a` rad.
pub fn rot_y<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = real::sin_cos(a);
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(c, o, s, o, l, o, -s, o, c)
}

/// Rotation about the x axis by `a` rad.
pub fn rot_x<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = real::sin_cos(a);
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(l, o, o, o, c, -s, o, s, c)
}

/// Rotation about the unit axis `k` by `a` rad (Rodrigues' formula).
pub fn rot_axis<T: Real>(k: &Vector3<T>, a: T) -> Matrix3<T> {
    let (s, c) = real::sin_cos(a);
    let v = T::one() - c;
    let (x, y, z) = (k.x, k.y, k.z);
    Matrix3::new(
        c + x * x * v,
        x * y * v - z * s,
        x * z * v + y * s,
        y * x * v + z * s,
        c + y * y * v,
        y * z * v - x * s,
        z * x * v - y * s,
        z * y * v + x * s,
        c + z * z * v,
    )
}

/// The skew-symmetric cross-product matrix `[v]×`, so that `[v]× w = v × w`.
pub fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let o = T::zero();
    Matrix3::new(o, -v.z, v.y, v.z, o, -v.x, -v.y, v.x, o)
}

/// A pose from a rotation matrix (assumed orthonormal) and a translation, m.
pub fn pose<T: Real>(rotation: Matrix3<T>, translation: Vector3<T>) -> Pose<T> {
    IsometryMatrix3::from_parts(Translation3::from(translation), Rotation3::from_matrix_unchecked(rotation))
}

/// The URDF transform of a [`FrameSpec`], computed in `f64` and then rounded to `T`, so that the
/// `f32` model is the rounded `f64` model.
pub fn pose_from_spec<T: Real>(frame: &FrameSpec) -> Pose<T> {
    let [roll, pitch, yaw] = frame.rpy;
    let r = rot_z(yaw) * rot_y(pitch) * rot_x(roll);
    let t = Vector3::new(frame.xyz[0], frame.xyz[1], frame.xyz[2]);
    pose(r.map(T::of), t.map(T::of))
}

/// Converts a pose between scalar types (rounding to nearest when narrowing).
pub fn convert_pose<A: Real, B: Real>(p: &Pose<A>) -> Pose<B> {
    pose(p.rotation.matrix().map(|x| B::of(x.to_f64())), p.translation.vector.map(|x| B::of(x.to_f64())))
}

/// The angle (rad) of the rotation that takes `a` to `b`, accurate near zero:
/// `‖A − B‖_F = 2√2 · sin(θ/2)`.
pub fn rotation_distance<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>) -> T {
    let d = (a - b).norm();
    let two = T::one() + T::one();
    let half = real::asin_clamped(d / (two * real::sqrt(two)));
    two * half
}

/// True when every entry of the pose is finite.
pub fn pose_is_finite<T: Real>(p: &Pose<T>) -> bool {
    p.rotation.matrix().iter().all(|&x| real::is_finite(x))
        && p.translation.vector.iter().all(|&x| real::is_finite(x))
}
