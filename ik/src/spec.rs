//! Plain-data arm descriptions (`f64`, `const`-constructible) and the shipped robot's two arms.
//!
//! A spec is exactly what the URDF says about one arm: the fixed transform from the robot base to
//! the arm's base link, seven revolute joints (origin, axis, limits), the flange and the two
//! gripper frames. The harness's URDF loader produces an [`ArmSpec`]; firmware uses the `const`
//! copies below, and a test checks that the two agree.

use core::f64::consts::PI;

/// A fixed transform in URDF convention: translate by `xyz` (m), then rotate by
/// `R = Rz(yaw) · Ry(pitch) · Rx(roll)` with `rpy = [roll, pitch, yaw]` (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSpec {
    /// Translation, m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f64; 3],
}

impl FrameSpec {
    /// The identity transform.
    pub const IDENTITY: Self = Self::translation(0.0, 0.0, 0.0);

    /// A pure translation, m.
    pub const fn translation(x: f64, y: f64, z: f64) -> Self {
        Self { xyz: [x, y, z], rpy: [0.0; 3] }
    }
}

/// One revolute joint of an arm, as the URDF `<joint type="revolute">` gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSpec {
    /// Joint frame relative to the parent link's frame.
    pub origin: FrameSpec,
    /// Rotation axis in the joint frame (need not be normalised; must not be zero).
    pub axis: [f64; 3],
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Speed limit, rad/s.
    pub velocity: f64,
}

/// Number of joints of one arm.
pub const ARM_DOF: usize = 7;

/// One 7-DOF arm with its gripper frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSpec {
    /// The arm's base link (parent of joint 1) in the robot base frame.
    pub mount: FrameSpec,
    /// Joints 1..7, base to wrist.
    pub joints: [JointSpec; ARM_DOF],
    /// The flange frame relative to link 7.
    pub flange: FrameSpec,
    /// Palm centre relative to the flange (the grasp alignment test uses it).
    pub palm: FrameSpec,
    /// Centre between the two fingertips relative to the flange: the grasp point.
    pub fingertips: FrameSpec,
}

const fn deg(d: f64) -> f64 {
    d * PI / 180.0
}

/// KUKA LBR iiwa 14 R820 joint limits, rad (±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175°).
pub const IIWA14_LIMITS: [f64; ARM_DOF] =
    [deg(170.0), deg(120.0), deg(170.0), deg(120.0), deg(170.0), deg(120.0), deg(175.0)];

/// KUKA LBR iiwa 14 R820 joint speed limits, rad/s (85, 85, 100, 75, 130, 135, 135 °/s).
pub const IIWA14_SPEEDS: [f64; ARM_DOF] =
    [deg(85.0), deg(85.0), deg(100.0), deg(75.0), deg(130.0), deg(135.0), deg(135.0)];

/// Joint origins of the iiwa 14 along the arm (z, m): d_bs = 0.1575 + 0.2025 = 0.360,
/// d_se = 0.2045 + 0.2155 = 0.420, d_ew = 0.1845 + 0.2155 = 0.400, d_wf = 0.081 + 0.045 = 0.126.
const IIWA14_JOINT_Z: [f64; ARM_DOF] = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081];
/// Joint axes of the iiwa 14 in their joint frames: z, y, z, -y, z, y, z.
const IIWA14_AXES: [[f64; 3]; ARM_DOF] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];
/// Flange to link-7 joint frame, m.
const IIWA14_FLANGE_Z: f64 = 0.045;

/// Palm centre: 0.06 m beyond the flange, on the tool axis (the gripper body's face).
pub const GRIPPER_PALM_Z: f64 = 0.060;
/// Fingertip centre: 0.155 m beyond the flange, on the tool axis (middle of the finger pads).
pub const GRIPPER_FINGERTIPS_Z: f64 = 0.155;

const fn iiwa14_joint(i: usize) -> JointSpec {
    JointSpec {
        origin: FrameSpec::translation(0.0, 0.0, IIWA14_JOINT_Z[i]),
        axis: IIWA14_AXES[i],
        lower: -IIWA14_LIMITS[i],
        upper: IIWA14_LIMITS[i],
        velocity: IIWA14_SPEEDS[i],
    }
}

const fn iiwa14_on(mount: FrameSpec) -> ArmSpec {
    ArmSpec {
        mount,
        joints: [
            iiwa14_joint(0),
            iiwa14_joint(1),
            iiwa14_joint(2),
            iiwa14_joint(3),
            iiwa14_joint(4),
            iiwa14_joint(5),
            iiwa14_joint(6),
        ],
        flange: FrameSpec::translation(0.0, 0.0, IIWA14_FLANGE_Z),
        palm: FrameSpec::translation(0.0, 0.0, GRIPPER_PALM_Z),
        fingertips: FrameSpec::translation(0.0, 0.0, GRIPPER_FINGERTIPS_Z),
    }
}

/// Height of the arm mounting plate above the floor (robot base frame origin), m.
pub const ARM_MOUNT_HEIGHT: f64 = 0.70;
/// Forward offset of the arm bases from the base centre, m.
pub const ARM_MOUNT_FORWARD: f64 = 0.25;
/// Lateral offset of each arm base from the centre line, m (left +y, right -y).
pub const ARM_MOUNT_LATERAL: f64 = 0.22;

/// The shipped robot's left arm (mounted upright at +y), as `sim-harness/assets/marc_robot.urdf`
/// describes it.
pub const LEFT_ARM: ArmSpec =
    iiwa14_on(FrameSpec::translation(ARM_MOUNT_FORWARD, ARM_MOUNT_LATERAL, ARM_MOUNT_HEIGHT));

/// The shipped robot's right arm (mounted upright at -y).
pub const RIGHT_ARM: ArmSpec =
    iiwa14_on(FrameSpec::translation(ARM_MOUNT_FORWARD, -ARM_MOUNT_LATERAL, ARM_MOUNT_HEIGHT));
