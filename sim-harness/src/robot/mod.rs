//! The robot, from its URDF: parsed with urdf-rs 0.9 (the version rapier3d-urdf 0.36 re-exports),
//! checked, and taken apart into what the harness and the IK need.
//!
//! [`RobotDescription::from_file`] (or `str::parse`) runs, in this order, and stops at the first
//! problem with a [`RobotError`] that names the joint or link:
//!
//! 1. parse (XML syntax, attributes, numbers);
//! 2. every link: inertial physical (mass > 0, tensor positive definite, principal moments
//!    satisfy the triangle inequality) or absent; collision shapes primitive and positive in size;
//! 3. every joint: finite origin and axis, a non-zero axis for moving joints;
//! 4. the tree: unique names, every joint's parent and child exist, one parent joint per link;
//! 5. the names the robot needs exist (see [Names](#names) below);
//! 6. exactly one root link, no cycles;
//! 7. each arm: fixed joints from the root to `<side>_link_0` (composed into the mount), the
//!    revolute joints `<side>_joint_1..7` in order with usable limits, the flange and the
//!    palm / fingertip frames fixed below it, the prismatic finger joints; then
//!    [`marc_ik::ArmModel::new`] checks the SRS structure;
//! 8. each wheel module: revolute steer joint on the base, continuous drive joint below it, a
//!    cylinder on the wheel link (its radius).
//!
//! # Names
//!
//! The loader finds the parts by name; the naming scheme is part of the robot's contract:
//!
//! | part | joints | links |
//! |---|---|---|
//! | arm ([`ArmSide`]: `left`, `right`) | `<side>_joint_1` .. `<side>_joint_7` (revolute), `<side>_flange_joint` (fixed) | `<side>_link_0` (arm base) .. `<side>_link_7`, `<side>_flange` |
//! | gripper | `<side>_finger_left_joint`, `<side>_finger_right_joint` (prismatic) | `<side>_palm_center`, `<side>_fingertip_center` (fixed below the flange) |
//! | wheel ([`WheelCorner`]: `front_left`, ...) | `<corner>_steer_joint` (revolute), `<corner>_drive_joint` (continuous) | the drive joint's child carries a cylinder |
//!
//! Links without inertial, visual or collision are named frames ([`LinkInfo::is_frame`]);
//! rapier3d-urdf merges them into their parents.
//!
//! Units everywhere: m, rad, kg, s (N and N·m for efforts).

mod error;
mod frames;
mod parts;
mod tree;
mod types;

use std::path::{Path, PathBuf};
use std::str::FromStr;

pub use error::{ElementKind, InertiaProblem, JointEnd, LimitProblem, RobotError};
pub use frames::{compose, frame_of_pose, pose_of, rpy_from_rotation};
pub use parts::{Arm, ArmSide, Finger, Gripper, Wheel, WheelCorner};
pub use types::{
    CollisionShape, Geometry, GeometryKind, Inertial, JointInfo, JointKind, JointLimits, LinkInfo,
};

use marc_ik::FrameSpec;
use tree::Tree;

/// File name of the shipped robot under `sim-harness/assets/`.
pub const SHIPPED_URDF_FILE: &str = "marc_robot.urdf";

/// Relative tolerance of the triangle-inequality check on principal moments (a flat plate meets
/// it with equality, so rounding must not fail it).
const TRIANGLE_TOLERANCE: f64 = 1e-9;

/// Path of the shipped URDF, `sim-harness/assets/marc_robot.urdf` (taken from
/// `CARGO_MANIFEST_DIR` at compile time, so it points into the source tree).
pub fn shipped_urdf_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(SHIPPED_URDF_FILE)
}

/// Loads and checks the shipped URDF ([`shipped_urdf_path`]).
pub fn load_shipped() -> Result<RobotDescription, RobotError> {
    RobotDescription::from_file(shipped_urdf_path())
}

/// A checked robot: the link/joint tree, every link's mass properties and collision shapes, the
/// two arms with their IK models, the grippers and the four wheel modules.
#[derive(Clone, Debug)]
pub struct RobotDescription {
    urdf: urdf_rs::Robot,
    tree: Tree,
    links: Vec<LinkInfo>,
    collisions: Vec<CollisionShape>,
    arms: [Arm; 2],
    wheels: [Wheel; 4],
}

impl RobotDescription {
    /// Reads, parses and checks a URDF file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, RobotError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| RobotError::Read { path: path.to_owned(), source })?;
        let robot = urdf_rs::read_from_string(&text)
            .map_err(|e| RobotError::Parse { path: Some(path.to_owned()), message: e.to_string() })?;
        Self::from_urdf(robot)
    }

    /// Checks a robot that urdf-rs has already parsed (for example the one rapier3d-urdf loads,
    /// through its `urdf_rs` re-export).
    pub fn from_urdf(urdf: urdf_rs::Robot) -> Result<Self, RobotError> {
        let mut links = Vec::with_capacity(urdf.links.len());
        let mut collisions = Vec::new();
        for l in &urdf.links {
            links.push(link_info(l)?);
            for c in &l.collision {
                collisions.push(collision_shape(&l.name, c)?);
            }
        }
        let mut joints = Vec::with_capacity(urdf.joints.len());
        for j in &urdf.joints {
            let info = JointInfo::from_urdf(j);
            check_joint_frame(&info)?;
            joints.push(info);
        }
        let mut tree = Tree::new(links.iter().map(|l| l.name.clone()).collect(), joints)?;
        for name in parts::required_links() {
            if !tree.has_link(&name) {
                return Err(RobotError::MissingLink { name, referenced_by: None });
            }
        }
        for name in parts::required_joints() {
            tree.joint(&name)?;
        }
        tree.check_rooted()?;
        let arms = [parts::extract_arm(&tree, ArmSide::Left)?, parts::extract_arm(&tree, ArmSide::Right)?];
        let wheels = [
            parts::extract_wheel(&tree, &collisions, WheelCorner::FrontLeft)?,
            parts::extract_wheel(&tree, &collisions, WheelCorner::FrontRight)?,
            parts::extract_wheel(&tree, &collisions, WheelCorner::RearLeft)?,
            parts::extract_wheel(&tree, &collisions, WheelCorner::RearRight)?,
        ];
        Ok(Self { urdf, tree, links, collisions, arms, wheels })
    }

    /// The `<robot name>`.
    pub fn name(&self) -> &str {
        &self.urdf.name
    }

    /// The parsed URDF as urdf-rs gives it (hand it to rapier3d-urdf's `UrdfRobot::from_robot`).
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.urdf
    }

    /// The root link's name (`base_link` in the shipped robot).
    pub fn root_link(&self) -> &str {
        self.tree.root_name()
    }

    /// Every link, in document order.
    pub fn links(&self) -> &[LinkInfo] {
        &self.links
    }

    /// The link of that name.
    pub fn link(&self, name: &str) -> Option<&LinkInfo> {
        self.links.iter().find(|l| l.name == name)
    }

    /// Every joint, in document order.
    pub fn joints(&self) -> &[JointInfo] {
        &self.tree.joints
    }

    /// The joint of that name.
    pub fn joint(&self, name: &str) -> Option<&JointInfo> {
        self.tree.joint(name).ok()
    }

    /// The joint whose child `link` is (`None` for the root or an unknown link).
    pub fn parent_joint(&self, link: &str) -> Option<&JointInfo> {
        self.tree.parent_joint_of(link)
    }

    /// Every collision shape of every link, links in document order.
    pub fn collision_shapes(&self) -> &[CollisionShape] {
        &self.collisions
    }

    /// The collision shapes of one link (the items outlive `link`; the iterator does not).
    pub fn collision_shapes_of<'a>(&'a self, link: &str) -> impl Iterator<Item = &'a CollisionShape> {
        self.collisions.iter().filter(move |c| c.link == link)
    }

    /// One arm.
    pub fn arm(&self, side: ArmSide) -> &Arm {
        match side {
            ArmSide::Left => &self.arms[0],
            ArmSide::Right => &self.arms[1],
        }
    }

    /// Both arms, in [`ArmSide::ALL`] order.
    pub fn arms(&self) -> &[Arm; 2] {
        &self.arms
    }

    /// One wheel module.
    pub fn wheel(&self, corner: WheelCorner) -> &Wheel {
        match corner {
            WheelCorner::FrontLeft => &self.wheels[0],
            WheelCorner::FrontRight => &self.wheels[1],
            WheelCorner::RearLeft => &self.wheels[2],
            WheelCorner::RearRight => &self.wheels[3],
        }
    }

    /// All four wheel modules, in [`WheelCorner::ALL`] order.
    pub fn wheels(&self) -> &[Wheel; 4] {
        &self.wheels
    }

    /// The frame of `link` in the root frame with every joint at 0 (m, rad).
    pub fn zero_pose(&self, link: &str) -> Result<FrameSpec, RobotError> {
        self.tree.zero_pose(link)
    }

    /// The fixed transform from `ancestor` to `link`; every joint between them must be fixed.
    pub fn fixed_transform(&self, ancestor: &str, link: &str) -> Result<FrameSpec, RobotError> {
        self.tree.fixed_transform(ancestor, link)
    }
}

impl FromStr for RobotDescription {
    type Err = RobotError;

    /// Parses and checks URDF text.
    fn from_str(xml: &str) -> Result<Self, RobotError> {
        let robot = urdf_rs::read_from_string(xml)
            .map_err(|e| RobotError::Parse { path: None, message: e.to_string() })?;
        Self::from_urdf(robot)
    }
}

fn finite_frame(f: &FrameSpec) -> bool {
    f.xyz.iter().chain(f.rpy.iter()).all(|x| x.is_finite())
}

/// A link's mass properties, checked.
fn link_info(l: &urdf_rs::Link) -> Result<LinkInfo, RobotError> {
    let i = &l.inertial.inertia;
    let inertia = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    let mass = l.inertial.mass.value;
    let inertial = if mass == 0.0 && inertia.iter().all(|&x| x == 0.0) {
        None
    } else {
        let inertial = Inertial { mass, origin: types::frame_of(&l.inertial.origin), inertia };
        check_inertial(&l.name, &inertial)?;
        Some(inertial)
    };
    let is_frame = inertial.is_none() && l.visual.is_empty() && l.collision.is_empty();
    Ok(LinkInfo { name: l.name.clone(), inertial, is_frame })
}

fn check_inertial(link: &str, m: &Inertial) -> Result<(), RobotError> {
    let bad = |problem| RobotError::BadInertia { link: link.to_owned(), problem };
    if !(m.mass.is_finite() && m.inertia.iter().all(|x| x.is_finite()) && finite_frame(&m.origin)) {
        return Err(bad(InertiaProblem::NonFinite));
    }
    if !(m.mass > 0.0) {
        return Err(bad(InertiaProblem::NonPositiveMass));
    }
    // Sylvester's criterion: all leading principal minors positive.
    let t = m.tensor();
    let minor2 = t[(0, 0)] * t[(1, 1)] - t[(0, 1)] * t[(1, 0)];
    if !(t[(0, 0)] > 0.0 && minor2 > 0.0 && t.determinant() > 0.0) {
        return Err(bad(InertiaProblem::NotPositiveDefinite));
    }
    let [a, b, c] = m.principal_moments();
    if !(a > 0.0) {
        return Err(bad(InertiaProblem::NotPositiveDefinite));
    }
    if a + b < c * (1.0 - TRIANGLE_TOLERANCE) {
        return Err(bad(InertiaProblem::TriangleInequality));
    }
    Ok(())
}

/// A `<collision>` element as a primitive shape, checked.
fn collision_shape(link: &str, c: &urdf_rs::Collision) -> Result<CollisionShape, RobotError> {
    let geometry = match c.geometry {
        urdf_rs::Geometry::Box { size } => Geometry::Box { size: size.0 },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder { radius, length },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule { radius, length },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius },
        urdf_rs::Geometry::Mesh { .. } => {
            return Err(RobotError::UnsupportedGeometry { link: link.to_owned() });
        }
    };
    let origin = types::frame_of(&c.origin);
    if !(geometry.is_valid() && finite_frame(&origin)) {
        return Err(RobotError::BadGeometry { link: link.to_owned() });
    }
    Ok(CollisionShape { link: link.to_owned(), origin, geometry })
}

/// A joint's origin and axis are finite; a moving joint's axis is not zero.
fn check_joint_frame(j: &JointInfo) -> Result<(), RobotError> {
    let finite = finite_frame(&j.origin) && j.axis.iter().all(|x| x.is_finite());
    let norm2: f64 = j.axis.iter().map(|a| a * a).sum();
    let needs_axis = !matches!(j.kind, JointKind::Fixed | JointKind::Floating);
    if !finite || (needs_axis && !(norm2 > 1e-24)) {
        return Err(RobotError::BadJointFrame { joint: j.name.clone() });
    }
    Ok(())
}
