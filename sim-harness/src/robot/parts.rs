//! The robot's parts as the harness needs them: the two arms (an [`ArmSpec`] and its checked
//! [`ArmModel`]), their grippers, and the four wheel modules, extracted by name from the checked
//! tree (the names are listed in the [module docs](super#names)).

use std::fmt;

use marc_ik::{ARM_DOF, ArmModel, ArmSpec, FrameSpec, JointSpec, ModelError};

use super::error::{JointEnd, LimitProblem, RobotError};
use super::frames;
use super::tree::Tree;
use super::types::{CollisionShape, Geometry, GeometryKind, JointInfo, JointKind};

/// Which arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ArmSide {
    /// The left arm (+y of the base).
    Left,
    /// The right arm (-y of the base).
    Right,
}

impl ArmSide {
    /// Both sides, left first (the order of [`RobotDescription::arms`](super::RobotDescription::arms)).
    pub const ALL: [ArmSide; 2] = [ArmSide::Left, ArmSide::Right];

    /// The name prefix of the arm's joints and links: `"left"` or `"right"`.
    pub const fn prefix(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
        }
    }

    /// Position in [`ArmSide::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Self::Left => 0,
            Self::Right => 1,
        }
    }

    /// `<side>_joint_<k>` for k in 1..=7.
    pub fn joint_name(self, k: usize) -> String {
        format!("{}_joint_{k}", self.prefix())
    }

    /// `<side>_link_<k>` for k in 0..=7.
    pub fn link_name(self, k: usize) -> String {
        format!("{}_link_{k}", self.prefix())
    }
}

impl fmt::Display for ArmSide {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.prefix())
    }
}

/// One finger of a gripper.
#[derive(Clone, Debug, PartialEq)]
pub struct Finger {
    /// The prismatic finger joint (position 0 = closed, m; opens along its axis).
    pub joint: JointInfo,
    /// The finger joint's frame relative to the flange (m, rad).
    pub in_flange: FrameSpec,
}

/// A parallel two-finger gripper.
#[derive(Clone, Debug, PartialEq)]
pub struct Gripper {
    /// `<side>_finger_left_joint`.
    pub left: Finger,
    /// `<side>_finger_right_joint`.
    pub right: Finger,
}

/// One arm: its spec as the URDF gives it, the IK model built from it, and the names and limits
/// the simulator needs.
#[derive(Clone, Debug)]
pub struct Arm {
    side: ArmSide,
    spec: ArmSpec,
    model: ArmModel<f64>,
    joint_names: [String; ARM_DOF],
    link_names: [String; ARM_DOF + 1],
    effort: [f64; ARM_DOF],
    gripper: Gripper,
}

impl Arm {
    /// Which arm.
    pub fn side(&self) -> ArmSide {
        self.side
    }
    /// The arm as plain data (mount in the root frame, joints, flange, palm, fingertips).
    pub fn spec(&self) -> &ArmSpec {
        &self.spec
    }
    /// The checked kinematic model built from [`spec`](Self::spec).
    pub fn model(&self) -> &ArmModel<f64> {
        &self.model
    }
    /// URDF names of joints 1..7.
    pub fn joint_names(&self) -> &[String; ARM_DOF] {
        &self.joint_names
    }
    /// URDF names of links 0..7 (link 0 is the arm base, link i is moved by joints 1..=i).
    pub fn link_names(&self) -> &[String; ARM_DOF + 1] {
        &self.link_names
    }
    /// Joint torque limits (the URDF's `effort`), N·m.
    pub fn effort_limits(&self) -> &[f64; ARM_DOF] {
        &self.effort
    }
    /// The gripper on the flange.
    pub fn gripper(&self) -> &Gripper {
        &self.gripper
    }
}

/// A corner of the base, where a wheel module sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum WheelCorner {
    /// +x, +y.
    FrontLeft,
    /// +x, -y.
    FrontRight,
    /// -x, +y.
    RearLeft,
    /// -x, -y.
    RearRight,
}

impl WheelCorner {
    /// All corners, in the order of [`RobotDescription::wheels`](super::RobotDescription::wheels).
    pub const ALL: [WheelCorner; 4] =
        [WheelCorner::FrontLeft, WheelCorner::FrontRight, WheelCorner::RearLeft, WheelCorner::RearRight];

    /// The name prefix of the module's joints: `"front_left"`, ...
    pub const fn prefix(self) -> &'static str {
        match self {
            Self::FrontLeft => "front_left",
            Self::FrontRight => "front_right",
            Self::RearLeft => "rear_left",
            Self::RearRight => "rear_right",
        }
    }

    /// Position in [`WheelCorner::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Self::FrontLeft => 0,
            Self::FrontRight => 1,
            Self::RearLeft => 2,
            Self::RearRight => 3,
        }
    }

    /// `<corner>_steer_joint`.
    pub fn steer_joint_name(self) -> String {
        format!("{}_steer_joint", self.prefix())
    }

    /// `<corner>_drive_joint`.
    pub fn drive_joint_name(self) -> String {
        format!("{}_drive_joint", self.prefix())
    }
}

impl fmt::Display for WheelCorner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.prefix())
    }
}

/// One steerable wheel module: a steer joint (revolute) carrying a drive joint (continuous).
#[derive(Clone, Debug, PartialEq)]
pub struct Wheel {
    /// Where it sits.
    pub corner: WheelCorner,
    /// The steer joint (rad, rad/s, N·m).
    pub steer: JointInfo,
    /// The drive joint (rad/s, N·m; no position limits).
    pub drive: JointInfo,
    /// The steer joint's frame in the root frame (m, rad): its origin is the steer axis's point
    /// at the steer joint, its z axis (in the shipped robot) the steer axis.
    pub steer_frame: FrameSpec,
    /// Wheel radius (the drive link's cylinder), m.
    pub radius: f64,
}

/// The joints the robot must have, in the order they are checked.
pub(crate) fn required_joints() -> Vec<String> {
    let mut names = Vec::new();
    for side in ArmSide::ALL {
        let p = side.prefix();
        names.extend((1..=ARM_DOF).map(|k| side.joint_name(k)));
        names.push(format!("{p}_flange_joint"));
        names.push(format!("{p}_finger_left_joint"));
        names.push(format!("{p}_finger_right_joint"));
    }
    for corner in WheelCorner::ALL {
        names.push(corner.steer_joint_name());
        names.push(corner.drive_joint_name());
    }
    names
}

/// The links the robot must have.
pub(crate) fn required_links() -> Vec<String> {
    let mut names = Vec::new();
    for side in ArmSide::ALL {
        let p = side.prefix();
        names.extend((0..=ARM_DOF).map(|k| side.link_name(k)));
        names.push(format!("{p}_flange"));
        names.push(format!("{p}_palm_center"));
        names.push(format!("{p}_fingertip_center"));
    }
    names
}

fn expect_kind(j: &JointInfo, expected: JointKind) -> Result<(), RobotError> {
    if j.kind == expected {
        Ok(())
    } else {
        Err(RobotError::WrongJointType { joint: j.name.clone(), expected, found: j.kind })
    }
}

fn expect_link(j: &JointInfo, end: JointEnd, expected: &str) -> Result<(), RobotError> {
    let found = match end {
        JointEnd::Parent => &j.parent,
        JointEnd::Child => &j.child,
    };
    if found == expected {
        Ok(())
    } else {
        Err(RobotError::NotAChain {
            joint: j.name.clone(),
            end,
            found: found.clone(),
            expected: expected.to_owned(),
        })
    }
}

/// How strictly [`check_limits`] looks at a joint.
#[derive(Clone, Copy, PartialEq, Eq)]
enum LimitUse {
    /// Continuous joint: effort and velocity only.
    SpeedOnly,
    /// Position limits too.
    Position,
    /// Position limits within [-π, π] (what the closed-form IK requires of arm joints).
    HalfTurn,
}

fn check_limits(j: &JointInfo, how: LimitUse) -> Result<(), RobotError> {
    let l = j.limits;
    let bad = |problem| RobotError::BadLimits { joint: j.name.clone(), problem, limits: l };
    let finite = [l.effort, l.velocity].iter().all(|x| x.is_finite())
        && (how == LimitUse::SpeedOnly || (l.lower.is_finite() && l.upper.is_finite()));
    if !finite {
        return Err(bad(LimitProblem::NonFinite));
    }
    if how != LimitUse::SpeedOnly && !(l.lower < l.upper) {
        return Err(bad(LimitProblem::LowerNotBelowUpper));
    }
    let pi = core::f64::consts::PI;
    if how == LimitUse::HalfTurn && !(l.lower >= -pi && l.upper <= pi) {
        return Err(bad(LimitProblem::BeyondHalfTurn));
    }
    if !(l.velocity > 0.0) {
        return Err(bad(LimitProblem::NonPositiveVelocity));
    }
    if !(l.effort > 0.0) {
        return Err(bad(LimitProblem::NonPositiveEffort));
    }
    Ok(())
}

/// The URDF joint a model error points at.
fn joint_of_cause(names: &[String; ARM_DOF], cause: &ModelError) -> Option<String> {
    let k = match *cause {
        ModelError::NonFinite { joint }
        | ModelError::ZeroAxis { joint }
        | ModelError::BadLimits { joint }
        | ModelError::AxisNotSrs { joint } => joint,
        ModelError::ElbowNotOnArmLine => 4,
        _ => 0,
    };
    usize::from(k).checked_sub(1).and_then(|i| names.get(i)).cloned()
}

/// Extracts and checks one arm.
pub(crate) fn extract_arm(tree: &Tree, side: ArmSide) -> Result<Arm, RobotError> {
    let p = side.prefix();
    let link_names: [String; ARM_DOF + 1] = core::array::from_fn(|k| side.link_name(k));
    let joint_names: [String; ARM_DOF] = core::array::from_fn(|i| side.joint_name(i + 1));

    // Root → link 0: fixed joints only.
    let mount = tree.fixed_transform(tree.root_name(), &link_names[0])?;

    // Joints 1..7: revolute, each hanging from the previous one's child, link k its child.
    let mut joints =
        [JointSpec { origin: FrameSpec::IDENTITY, axis: [0.0; 3], lower: 0.0, upper: 0.0, velocity: 0.0 };
            ARM_DOF];
    let mut effort = [0.0; ARM_DOF];
    for i in 0..ARM_DOF {
        let j = tree.joint(&joint_names[i])?;
        expect_kind(j, JointKind::Revolute)?;
        expect_link(j, JointEnd::Parent, &link_names[i])?;
        expect_link(j, JointEnd::Child, &link_names[i + 1])?;
        check_limits(j, LimitUse::HalfTurn)?;
        joints[i] = JointSpec {
            origin: j.origin,
            axis: j.axis,
            lower: j.limits.lower,
            upper: j.limits.upper,
            velocity: j.limits.velocity,
        };
        effort[i] = j.limits.effort;
    }

    // Flange and the named gripper frames.
    let flange_link = format!("{p}_flange");
    let fj = tree.joint(&format!("{p}_flange_joint"))?;
    expect_kind(fj, JointKind::Fixed)?;
    expect_link(fj, JointEnd::Parent, &link_names[ARM_DOF])?;
    expect_link(fj, JointEnd::Child, &flange_link)?;
    let palm = tree.fixed_transform(&flange_link, &format!("{p}_palm_center"))?;
    let fingertips = tree.fixed_transform(&flange_link, &format!("{p}_fingertip_center"))?;

    let finger = |which: &str| -> Result<Finger, RobotError> {
        let j = tree.joint(&format!("{p}_finger_{which}_joint"))?;
        expect_kind(j, JointKind::Prismatic)?;
        check_limits(j, LimitUse::Position)?;
        // The finger's base must be rigidly attached to the flange.
        let base = tree.fixed_transform(&flange_link, &j.parent)?;
        let in_flange = frames::compose(&[base, j.origin]);
        Ok(Finger { joint: j.clone(), in_flange })
    };
    let gripper = Gripper { left: finger("left")?, right: finger("right")? };

    let spec = ArmSpec { mount, joints, flange: fj.origin, palm, fingertips };
    let model = ArmModel::<f64>::new(&spec).map_err(|cause| RobotError::NotSrs {
        side,
        joint: joint_of_cause(&joint_names, &cause),
        cause,
    })?;
    Ok(Arm { side, spec, model, joint_names, link_names, effort, gripper })
}

/// Extracts and checks one wheel module.
pub(crate) fn extract_wheel(
    tree: &Tree,
    shapes: &[CollisionShape],
    corner: WheelCorner,
) -> Result<Wheel, RobotError> {
    let steer = tree.joint(&corner.steer_joint_name())?;
    expect_kind(steer, JointKind::Revolute)?;
    check_limits(steer, LimitUse::Position)?;
    let drive = tree.joint(&corner.drive_joint_name())?;
    expect_kind(drive, JointKind::Continuous)?;
    expect_link(drive, JointEnd::Parent, &steer.child)?;
    check_limits(drive, LimitUse::SpeedOnly)?;
    // The steer joint must sit on the base (rigidly attached to the root).
    let base = tree.fixed_transform(tree.root_name(), &steer.parent)?;
    let steer_frame = frames::compose(&[base, steer.origin]);
    let radius = shapes
        .iter()
        .filter(|s| s.link == drive.child)
        .find_map(|s| match s.geometry {
            Geometry::Cylinder { radius, .. } => Some(radius),
            _ => None,
        })
        .ok_or_else(|| RobotError::MissingShape {
            link: drive.child.clone(),
            expected: GeometryKind::Cylinder,
        })?;
    Ok(Wheel { corner, steer: steer.clone(), drive: drive.clone(), steer_frame, radius })
}
