//! Contact tests between posed primitive shapes: a bounding-sphere cull in f64, then parry's
//! exact intersection test (rapier's geometry library, through `rapier3d::parry`; f32, which
//! is ample for a yes/no contact answer at millimetre scale).

use marc_ik::Pose;
use nalgebra::Vector3;
use rapier3d::parry::math::{Pose as ParryPose, Rot3, Vec3};
use rapier3d::parry::query;
use rapier3d::parry::shape::{Ball, Capsule, Cuboid, Cylinder, Shape};

use crate::robot::Geometry;

/// A primitive as parry sees it.
#[derive(Clone, Debug)]
pub enum PrimitiveShape {
    /// A box.
    Cuboid(Cuboid),
    /// A cylinder along local z.
    Cylinder(Cylinder),
    /// A capsule along local z.
    Capsule(Capsule),
    /// A sphere.
    Ball(Ball),
}

impl PrimitiveShape {
    /// The parry shape of a [`Geometry`] (parry's cylinders and capsules run along y; ours along
    /// z, so those two get a quarter turn in [`PrimitiveShape::frame_fix`]).
    pub fn of(geometry: &Geometry) -> Self {
        match *geometry {
            Geometry::Box { size } => PrimitiveShape::Cuboid(Cuboid::new(Vec3::new(
                (size[0] / 2.0) as f32,
                (size[1] / 2.0) as f32,
                (size[2] / 2.0) as f32,
            ))),
            Geometry::Cylinder { radius, length } => {
                PrimitiveShape::Cylinder(Cylinder::new((length / 2.0) as f32, radius as f32))
            }
            Geometry::Capsule { radius, length } => {
                PrimitiveShape::Capsule(Capsule::new_z((length / 2.0) as f32, radius as f32))
            }
            Geometry::Sphere { radius } => PrimitiveShape::Ball(Ball::new(radius as f32)),
        }
    }

    fn shape(&self) -> &dyn Shape {
        match self {
            PrimitiveShape::Cuboid(s) => s,
            PrimitiveShape::Cylinder(s) => s,
            PrimitiveShape::Capsule(s) => s,
            PrimitiveShape::Ball(s) => s,
        }
    }

    /// parry's cylinder axis is its local y; ours is z: the rotation from ours to parry's.
    fn frame_fix(&self) -> Option<Rot3> {
        match self {
            PrimitiveShape::Cylinder(_) => Some(Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            _ => None,
        }
    }
}

/// Radius of the smallest sphere about the shape's origin that holds it, m.
pub fn bounding_radius(geometry: &Geometry) -> f64 {
    match *geometry {
        Geometry::Box { size } => 0.5 * (size[0] * size[0] + size[1] * size[1] + size[2] * size[2]).sqrt(),
        Geometry::Cylinder { radius, length } => (radius * radius + 0.25 * length * length).sqrt(),
        Geometry::Capsule { radius, length } => 0.5 * length + radius,
        Geometry::Sphere { radius } => radius,
    }
}

/// A shape at a world pose, ready for tests.
#[derive(Clone, Debug)]
pub struct Posed {
    shape: PrimitiveShape,
    pose: ParryPose,
    center: Vector3<f64>,
    radius: f64,
}

fn parry_pose(pose: &Pose<f64>, fix: Option<Rot3>) -> ParryPose {
    let r = pose.rotation.matrix();
    let m = rapier3d::parry::math::Mat3::from_cols(
        Vec3::new(r[(0, 0)] as f32, r[(1, 0)] as f32, r[(2, 0)] as f32),
        Vec3::new(r[(0, 1)] as f32, r[(1, 1)] as f32, r[(2, 1)] as f32),
        Vec3::new(r[(0, 2)] as f32, r[(1, 2)] as f32, r[(2, 2)] as f32),
    );
    let mut q = Rot3::from_mat3(&m).normalize();
    if let Some(f) = fix {
        q *= f;
    }
    let t = pose.translation.vector;
    ParryPose::from_parts(Vec3::new(t.x as f32, t.y as f32, t.z as f32), q)
}

impl Posed {
    /// `geometry` at world pose `pose`.
    pub fn new(geometry: &Geometry, pose: &Pose<f64>) -> Self {
        let shape = PrimitiveShape::of(geometry);
        let fix = shape.frame_fix();
        Posed {
            pose: parry_pose(pose, fix),
            center: pose.translation.vector,
            radius: bounding_radius(geometry),
            shape,
        }
    }

    /// Whether the two shapes overlap or are closer than `margin` (m).
    pub fn touches(&self, other: &Posed, margin: f64) -> bool {
        let reach = self.radius + other.radius + margin;
        if (self.center - other.center).norm_squared() > reach * reach {
            return false;
        }
        if margin > 0.0 {
            match query::distance(&self.pose, self.shape.shape(), &other.pose, other.shape.shape()) {
                Ok(d) => (d.distance as f64) < margin,
                Err(_) => false,
            }
        } else {
            query::intersection_test(&self.pose, self.shape.shape(), &other.pose, other.shape.shape())
                .is_ok_and(|i| i.intersecting)
        }
    }

    /// The bounding sphere's centre (world, m) and radius (m).
    pub fn bound(&self) -> (Vector3<f64>, f64) {
        (self.center, self.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::pose_xyz_yaw;

    #[test]
    fn cylinders_run_along_z_like_ours() {
        let bolt = Geometry::Cylinder { radius: 0.008, length: 0.10 };
        let a = Posed::new(&bolt, &pose_xyz_yaw([0.0, 0.0, 0.0], 0.0));
        // A ball 4.5 cm above the centre is inside a 10 cm cylinder along z...
        let ball = Geometry::Sphere { radius: 0.001 };
        assert!(a.touches(&Posed::new(&ball, &pose_xyz_yaw([0.0, 0.0, 0.045], 0.0)), 0.0));
        // ...and 4.5 cm to the side is not (it would be if the axis were y).
        assert!(!a.touches(&Posed::new(&ball, &pose_xyz_yaw([0.0, 0.045, 0.0], 0.0)), 0.0));
    }

    #[test]
    fn margin_counts_near_misses() {
        let b = Geometry::Box { size: [0.1, 0.1, 0.1] };
        let a = Posed::new(&b, &pose_xyz_yaw([0.0, 0.0, 0.0], 0.0));
        let c = Posed::new(&b, &pose_xyz_yaw([0.105, 0.0, 0.0], 0.3));
        let far = Posed::new(&b, &pose_xyz_yaw([0.2, 0.0, 0.0], 0.0));
        assert!(!a.touches(&far, 0.0));
        assert!(!a.touches(&far, 0.05));
        assert!(a.touches(&far, 0.11));
        // Rotated by 0.3 rad its corner reaches back past x = 0.05.
        assert!(a.touches(&c, 0.0));
    }
}
