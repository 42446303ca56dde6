//! [`Geometry`] to rapier colliders: checks, the z-axis convention, volumes for mass sharing.

use std::f64::consts::PI;

use rapier3d::math::{Pose as RPose, Rotation};
use rapier3d::prelude::SharedShape;

use crate::robot::Geometry;

/// A checked shape, ready to be built into a collider.
pub(crate) struct PreparedShape {
    /// The parry shape, in its own frame.
    pub shape: SharedShape,
    /// Pose of the parry shape in the harness's shape frame (identity, or the quarter turn that
    /// maps rapier's y-axis cylinder onto the harness's z axis).
    pub local: RPose,
    /// Volume, m³ (shares a body's mass between its shapes).
    pub volume: f64,
}

/// `true` for a usable size: finite and strictly positive.
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Checks one geometry and converts it; `None` when a size is not finite and positive (a capsule's
/// segment length may be zero: a sphere).
pub(crate) fn prepare(geometry: &Geometry) -> Option<PreparedShape> {
    match *geometry {
        Geometry::Box { size } => {
            if !size.iter().all(|&s| positive(s)) {
                return None;
            }
            Some(PreparedShape {
                shape: SharedShape::cuboid(
                    (size[0] / 2.0) as f32,
                    (size[1] / 2.0) as f32,
                    (size[2] / 2.0) as f32,
                ),
                local: RPose::IDENTITY,
                volume: size[0] * size[1] * size[2],
            })
        }
        Geometry::Cylinder { radius, length } => {
            if !positive(radius) || !positive(length) {
                return None;
            }
            // parry's cylinder runs along its local y; a +90° turn about x maps y onto z.
            Some(PreparedShape {
                shape: SharedShape::cylinder((length / 2.0) as f32, radius as f32),
                local: RPose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)),
                volume: PI * radius * radius * length,
            })
        }
        Geometry::Capsule { radius, length } => {
            if !(positive(radius) && length.is_finite() && length >= 0.0) {
                return None;
            }
            Some(PreparedShape {
                shape: SharedShape::capsule_z((length / 2.0) as f32, radius as f32),
                local: RPose::IDENTITY,
                volume: PI * radius * radius * length + 4.0 / 3.0 * PI * radius * radius * radius,
            })
        }
        Geometry::Sphere { radius } => {
            if !positive(radius) {
                return None;
            }
            Some(PreparedShape {
                shape: SharedShape::ball(radius as f32),
                local: RPose::IDENTITY,
                volume: 4.0 / 3.0 * PI * radius * radius * radius,
            })
        }
    }
}
