//! Plain-data copies of the URDF elements the harness uses: joints, links, inertials, collision
//! shapes. Converted once from urdf-rs, so the rest of the harness does not depend on its types.

use std::fmt;

use marc_ik::FrameSpec;
use nalgebra::Matrix3;

/// A URDF joint type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about the axis within `[lower, upper]`.
    Revolute,
    /// Rotation about the axis without position limits.
    Continuous,
    /// Translation along the axis within `[lower, upper]`.
    Prismatic,
    /// No motion.
    Fixed,
    /// Six degrees of freedom.
    Floating,
    /// Translation in the plane normal to the axis.
    Planar,
    /// Three rotational degrees of freedom.
    Spherical,
}

impl JointKind {
    pub(crate) fn from_urdf(kind: &urdf_rs::JointType) -> Self {
        match kind {
            urdf_rs::JointType::Revolute => Self::Revolute,
            urdf_rs::JointType::Continuous => Self::Continuous,
            urdf_rs::JointType::Prismatic => Self::Prismatic,
            urdf_rs::JointType::Fixed => Self::Fixed,
            urdf_rs::JointType::Floating => Self::Floating,
            urdf_rs::JointType::Planar => Self::Planar,
            urdf_rs::JointType::Spherical => Self::Spherical,
        }
    }

    /// The URDF `type` attribute.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Revolute => "revolute",
            Self::Continuous => "continuous",
            Self::Prismatic => "prismatic",
            Self::Fixed => "fixed",
            Self::Floating => "floating",
            Self::Planar => "planar",
            Self::Spherical => "spherical",
        }
    }
}

impl fmt::Display for JointKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A joint's `<limit>`. Units follow the joint type: rad and rad/s (N·m) for revolute and
/// continuous joints, m and m/s (N) for prismatic ones. A joint without `<limit>` reads as all
/// zeros; `lower` and `upper` mean nothing for continuous joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad or m.
    pub lower: f64,
    /// Upper position limit, rad or m.
    pub upper: f64,
    /// Largest force or torque, N or N·m.
    pub effort: f64,
    /// Largest speed, rad/s or m/s.
    pub velocity: f64,
}

/// One URDF joint.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// The joint's name.
    pub name: String,
    /// The joint type.
    pub kind: JointKind,
    /// The parent link's name.
    pub parent: String,
    /// The child link's name.
    pub child: String,
    /// The joint frame relative to the parent link's frame (m, rad).
    pub origin: FrameSpec,
    /// The joint axis in the joint frame, as written (unit length in the shipped URDF).
    pub axis: [f64; 3],
    /// The `<limit>` element (zeros when absent).
    pub limits: JointLimits,
}

impl JointInfo {
    pub(crate) fn from_urdf(j: &urdf_rs::Joint) -> Self {
        Self {
            name: j.name.clone(),
            kind: JointKind::from_urdf(&j.joint_type),
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: frame_of(&j.origin),
            axis: j.axis.xyz.0,
            limits: JointLimits {
                lower: j.limit.lower,
                upper: j.limit.upper,
                effort: j.limit.effort,
                velocity: j.limit.velocity,
            },
        }
    }
}

/// The kind of a collision [`Geometry`], without its sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GeometryKind {
    /// [`Geometry::Box`].
    Box,
    /// [`Geometry::Cylinder`].
    Cylinder,
    /// [`Geometry::Capsule`].
    Capsule,
    /// [`Geometry::Sphere`].
    Sphere,
}

impl fmt::Display for GeometryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Box => "box",
            Self::Cylinder => "cylinder",
            Self::Capsule => "capsule",
            Self::Sphere => "sphere",
        })
    }
}

/// A primitive collision shape, centred on its collision frame's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// A box with full side lengths along x, y, z, m.
    Box {
        /// Side lengths, m.
        size: [f64; 3],
    },
    /// A cylinder along the frame's z axis.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full length along z, m.
        length: f64,
    },
    /// A capsule along the frame's z axis: the points within `radius` of the segment from
    /// `z = -length/2` to `z = +length/2` (urdf-rs and rapier3d-urdf convention; the overall
    /// length is `length + 2 radius`).
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Length of the segment between the hemisphere centres, m.
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
}

impl Geometry {
    /// The kind of shape.
    pub const fn kind(&self) -> GeometryKind {
        match self {
            Self::Box { .. } => GeometryKind::Box,
            Self::Cylinder { .. } => GeometryKind::Cylinder,
            Self::Capsule { .. } => GeometryKind::Capsule,
            Self::Sphere { .. } => GeometryKind::Sphere,
        }
    }

    /// True when every size is finite and positive (a capsule's segment may have length 0).
    pub fn is_valid(&self) -> bool {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        match *self {
            Self::Box { size } => size.iter().all(|&s| pos(s)),
            Self::Cylinder { radius, length } => pos(radius) && pos(length),
            Self::Capsule { radius, length } => pos(radius) && length.is_finite() && length >= 0.0,
            Self::Sphere { radius } => pos(radius),
        }
    }
}

/// One `<collision>` element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionShape {
    /// The link it belongs to.
    pub link: String,
    /// The shape's frame relative to the link frame (m, rad).
    pub origin: FrameSpec,
    /// The shape.
    pub geometry: Geometry,
}

/// A link's `<inertial>`: mass, centre of mass and inertia tensor about the centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass, kg.
    pub mass: f64,
    /// The inertia frame (its origin is the centre of mass) relative to the link frame (m, rad).
    pub origin: FrameSpec,
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` in the inertia frame, kg·m².
    pub inertia: [f64; 6],
}

impl Inertial {
    /// The symmetric 3x3 inertia tensor, kg·m².
    pub fn tensor(&self) -> Matrix3<f64> {
        let [ixx, ixy, ixz, iyy, iyz, izz] = self.inertia;
        Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz)
    }

    /// The principal moments of inertia, ascending, kg·m².
    pub fn principal_moments(&self) -> [f64; 3] {
        let e = self.tensor().symmetric_eigenvalues();
        let mut m = [e[0], e[1], e[2]];
        m.sort_by(f64::total_cmp);
        m
    }
}

/// One URDF link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkInfo {
    /// The link's name.
    pub name: String,
    /// Mass properties; `None` for a massless frame (no `<inertial>`, or all zeros, the way
    /// rapier3d-urdf reads it).
    pub inertial: Option<Inertial>,
    /// True when the link has neither inertial, visual nor collision: a named frame, which
    /// rapier3d-urdf merges into its parent.
    pub is_frame: bool,
}

/// The [`FrameSpec`] of a urdf-rs pose.
pub(crate) fn frame_of(p: &urdf_rs::Pose) -> FrameSpec {
    FrameSpec { xyz: p.xyz.0, rpy: p.rpy.0 }
}
