//! The robot as a set of rigid bodies (one per URDF link with collision shapes) and where each
//! is for a given state: forward kinematics of the arms from the `ik` crate, fixed transforms
//! and the wheel and finger joints from the URDF.

use marc_ik::{ARM_DOF, Link, Pose, ToolFrame};
use nalgebra::{Rotation3, Translation3, Unit, Vector3};

use crate::robot::{ArmSide, Geometry, RobotDescription, RobotError, pose_of};
use crate::scene::pose_xyz_yaw;

/// Which part of the robot a body is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RobotPart {
    /// The wheeled base (`base_link`).
    Base,
    /// The torso column the arms are mounted on.
    Torso,
    /// A wheel (corner index 0-3: front left, front right, rear left, rear right).
    Wheel(usize),
    /// Arm link `k` (0 = the arm's base link, 7 = the last link) of arm 0 (left) or 1 (right).
    ArmLink(usize, usize),
    /// The gripper housing on the flange of arm 0 or 1.
    Gripper(usize),
    /// Finger 0 (`finger_left`) or 1 (`finger_right`) of arm 0 or 1.
    Finger(usize, usize),
}

impl RobotPart {
    /// The arm (0 left, 1 right) the part belongs to, if it is part of an arm.
    pub const fn arm(self) -> Option<usize> {
        match self {
            RobotPart::ArmLink(a, _) | RobotPart::Gripper(a) | RobotPart::Finger(a, _) => Some(a),
            _ => None,
        }
    }

    /// Part of the base, the torso or a wheel.
    pub const fn is_platform(self) -> bool {
        matches!(self, RobotPart::Base | RobotPart::Torso | RobotPart::Wheel(_))
    }
}

/// One rigid body of the robot: a URDF link and its collision shapes in the link frame.
#[derive(Clone, Debug)]
pub struct RobotBody {
    /// What it is.
    pub part: RobotPart,
    /// The URDF link name.
    pub link: String,
    /// Collision shapes, posed in the link frame.
    pub shapes: Vec<(Geometry, Pose<f64>)>,
}

/// The joint state of the whole robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// Base pose in the world: x, y (m), yaw (rad).
    pub base: [f64; 3],
    /// Arm joint angles, rad (left, right).
    pub arm_q: [[f64; ARM_DOF]; 2],
    /// Finger opening of each gripper: each finger's prismatic joint position, m (0 closed).
    pub finger_opening: [f64; 2],
    /// Steer angles of the four wheel modules, rad.
    pub steer: [f64; 4],
    /// Drive speeds of the four wheels, rad/s.
    pub wheel_speed: [f64; 4],
}

/// Everything needed to place the robot's bodies: built once from the robot description.
#[derive(Clone, Debug)]
pub struct RobotGeometry {
    bodies: Vec<RobotBody>,
    /// Fixed pose (root frame) of bodies that do not move relative to the base, or the
    /// joint-frame pose of wheels and fingers.
    placement: Vec<Placement>,
    arms: [marc_ik::ArmModel<f64>; 2],
    finger_limit: f64,
    finger_speed: f64,
}

#[derive(Clone, Debug)]
enum Placement {
    Fixed(Pose<f64>),
    Wheel { steer_frame: Pose<f64>, corner: usize },
    ArmLink { arm: usize, link: Link },
    Gripper { arm: usize },
    Finger { arm: usize, in_flange: Pose<f64>, axis: Unit<Vector3<f64>> },
}

/// The pose of a tool frame of both arms.
#[derive(Clone, Copy, Debug)]
pub struct ToolPoses {
    /// Fingertip-centre poses (left, right), world frame.
    pub fingertips: [Pose<f64>; 2],
    /// Palm-centre poses (left, right), world frame.
    pub palms: [Pose<f64>; 2],
}

impl RobotGeometry {
    /// The robot's bodies from its description (every link with a collision shape).
    pub fn from_description(robot: &RobotDescription) -> Result<Self, RobotError> {
        let mut bodies = Vec::new();
        let mut placement = Vec::new();
        let root = robot.root_link().to_string();
        let arms = [robot.arm(ArmSide::Left).model().clone(), robot.arm(ArmSide::Right).model().clone()];
        let mut finger_limit = f64::INFINITY;
        let mut finger_speed = f64::INFINITY;
        for link in robot.links() {
            let shapes: Vec<(Geometry, Pose<f64>)> =
                robot.collision_shapes_of(&link.name).map(|c| (c.geometry, pose_of(&c.origin))).collect();
            if shapes.is_empty() {
                continue;
            }
            let name = link.name.as_str();
            let (part, place) = if name == root {
                (RobotPart::Base, Placement::Fixed(Pose::identity()))
            } else if let Some((arm, k)) = arm_link(robot, name) {
                let place = Placement::ArmLink { arm, link: Link::ALL[k] };
                (RobotPart::ArmLink(arm, k), place)
            } else if let Some(arm) =
                ArmSide::ALL.iter().position(|s| name == format!("{}_gripper", s.prefix()))
            {
                (RobotPart::Gripper(arm), Placement::Gripper { arm })
            } else if let Some((arm, which, finger)) = finger_of(robot, name) {
                finger_limit = finger_limit.min(finger.joint.limits.upper);
                finger_speed = finger_speed.min(finger.joint.limits.velocity);
                let axis = Unit::new_normalize(Vector3::from(finger.joint.axis));
                (
                    RobotPart::Finger(arm, which),
                    Placement::Finger { arm, in_flange: pose_of(&finger.in_flange), axis },
                )
            } else if let Some(corner) = robot.wheels().iter().position(|w| w.drive.child == name) {
                let w = &robot.wheels()[corner];
                (RobotPart::Wheel(corner), Placement::Wheel { steer_frame: pose_of(&w.steer_frame), corner })
            } else {
                let fixed = robot.fixed_transform(&root, name)?;
                (RobotPart::Torso, Placement::Fixed(pose_of(&fixed)))
            };
            bodies.push(RobotBody { part, link: link.name.clone(), shapes });
            placement.push(place);
        }
        Ok(RobotGeometry { bodies, placement, arms, finger_limit, finger_speed })
    }

    /// The bodies, in a fixed order ([`RobotGeometry::poses`] follows it).
    pub fn bodies(&self) -> &[RobotBody] {
        &self.bodies
    }

    /// The arms' kinematic models (left, right), in the base frame.
    pub fn arms(&self) -> &[marc_ik::ArmModel<f64>; 2] {
        &self.arms
    }

    /// The fingers' largest opening, m.
    pub fn finger_limit(&self) -> f64 {
        self.finger_limit
    }

    /// The fingers' speed limit, m/s.
    pub fn finger_speed(&self) -> f64 {
        self.finger_speed
    }

    /// The base's pose in the world.
    pub fn base_pose(state: &RobotState) -> Pose<f64> {
        pose_xyz_yaw([state.base[0], state.base[1], 0.0], state.base[2])
    }

    /// The tool frames of both arms only (world frame): the cheap part of [`Self::poses`].
    pub fn tool_poses(&self, state: &RobotState) -> ToolPoses {
        let base = Self::base_pose(state);
        let tool = |a: usize, f: ToolFrame| base * self.arms[a].forward(&state.arm_q[a], f);
        ToolPoses {
            fingertips: [tool(0, ToolFrame::Fingertips), tool(1, ToolFrame::Fingertips)],
            palms: [tool(0, ToolFrame::Palm), tool(1, ToolFrame::Palm)],
        }
    }

    /// World poses of every body's link frame, in [`RobotGeometry::bodies`] order, and the tool
    /// frames of both arms.
    pub fn poses(&self, state: &RobotState, out: &mut Vec<Pose<f64>>) -> ToolPoses {
        let base = Self::base_pose(state);
        let frames = [self.arms[0].frames(&state.arm_q[0]), self.arms[1].frames(&state.arm_q[1])];
        out.clear();
        for place in &self.placement {
            let in_root = match place {
                Placement::Fixed(p) => *p,
                Placement::Wheel { steer_frame, corner } => {
                    let steer = state.steer.get(*corner).copied().unwrap_or(0.0);
                    steer_frame * Rotation3::from_axis_angle(&Vector3::z_axis(), steer)
                }
                Placement::ArmLink { arm, link } => *frames[*arm].link(*link),
                Placement::Gripper { arm } => frames[*arm].tool(ToolFrame::Flange),
                Placement::Finger { arm, in_flange, axis } => {
                    let open = state.finger_opening[*arm];
                    let slide = Translation3::from(axis.into_inner() * open);
                    frames[*arm].tool(ToolFrame::Flange) * in_flange * slide
                }
            };
            out.push(base * in_root);
        }
        ToolPoses {
            fingertips: [0, 1].map(|a| base * frames[a].tool(ToolFrame::Fingertips)),
            palms: [0, 1].map(|a| base * frames[a].tool(ToolFrame::Palm)),
        }
    }
}

fn arm_link(robot: &RobotDescription, name: &str) -> Option<(usize, usize)> {
    ArmSide::ALL
        .iter()
        .enumerate()
        .find_map(|(a, side)| robot.arm(*side).link_names().iter().position(|l| l == name).map(|k| (a, k)))
}

fn finger_of<'r>(
    robot: &'r RobotDescription,
    name: &str,
) -> Option<(usize, usize, &'r crate::robot::Finger)> {
    ArmSide::ALL.iter().enumerate().find_map(|(a, side)| {
        let g = robot.arm(*side).gripper();
        if g.left.joint.child == name {
            Some((a, 0, &g.left))
        } else if g.right.joint.child == name {
            Some((a, 1, &g.right))
        } else {
            None
        }
    })
}
