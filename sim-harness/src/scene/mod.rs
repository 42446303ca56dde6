//! Construction scenes as data: one TOML file per task in `sim-harness/assets/scenes/`, read
//! into a checked [`SceneSpec`].
//!
//! A scene holds the fixed bodies (floor, tables, UGV and platform, beam), the task's objects
//! with their shapes, masses and randomisation areas, the targets, and the robot's start. The
//! world frame is the robot's base frame at reset (x forward, y left, z up; m, rad, kg). The
//! object and target slots mean what the controller's observation layout says they mean
//! ([`marc_controller::task::observation`]).
//!
//! [`SceneSpec::from_toml`] refuses a malformed file with a [`SceneError`] that names the file,
//! the entry and the field: unknown keys, missing fields, non-positive sizes, slots out of range
//! or used twice, a target on an object that does not exist, and the like.

mod error;
mod raw;

use std::path::{Path, PathBuf};

use marc_controller::task::TaskId;
use marc_ik::{ARM_DOF, Pose};
use nalgebra::{Rotation3, Translation3, Vector3};

pub use error::SceneError;

use crate::robot::Geometry;

/// What a fixed body is, for collision bookkeeping and pictures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FixedRole {
    /// The ground plane (a large thin box).
    Floor,
    /// A work table objects lie on.
    Table,
    /// The UGV that carries the platform.
    Ugv,
    /// The platform with the bolt holes.
    Platform,
    /// The steel beam (and its column).
    Beam,
}

impl FixedRole {
    /// The name used in scene files.
    pub const fn name(self) -> &'static str {
        match self {
            FixedRole::Floor => "floor",
            FixedRole::Table => "table",
            FixedRole::Ugv => "ugv",
            FixedRole::Platform => "platform",
            FixedRole::Beam => "beam",
        }
    }

    fn from_name(s: &str) -> Option<FixedRole> {
        [FixedRole::Floor, FixedRole::Table, FixedRole::Ugv, FixedRole::Platform, FixedRole::Beam]
            .into_iter()
            .find(|r| r.name() == s)
    }
}

/// A fixed box in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedBody {
    /// Name for messages and pictures.
    pub name: String,
    /// What it is.
    pub role: FixedRole,
    /// Its pose in the world (centre, yaw about z).
    pub pose: Pose<f64>,
    /// Full side lengths, m.
    pub size: [f64; 3],
}

impl FixedBody {
    /// The box as a [`Geometry`].
    pub fn geometry(&self) -> Geometry {
        Geometry::Box { size: self.size }
    }
}

/// A task object: a rigid body made of primitive parts.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSpec {
    /// Name for messages and pictures.
    pub name: String,
    /// Its observation slot (0 or 1).
    pub slot: usize,
    /// Mass, kg.
    pub mass_kg: f64,
    /// The parts and their poses in the object's frame (the frame is the grasp point).
    pub parts: Vec<(Geometry, Pose<f64>)>,
    /// Centre of the randomisation area: the object frame's world position at reset before
    /// the random offset; its z is kept.
    pub area_center: [f64; 3],
    /// x and y extents of the uniform randomisation area, m (0 = not randomised).
    pub area_size: [f64; 2],
    /// Uniform yaw range at reset, rad.
    pub yaw_range: [f64; 2],
    /// The body is the same after half a turn about z (its parts map onto each other, and
    /// so do the two targets on it, checked at load): a yaw drawn anywhere in
    /// [`ObjectSpec::yaw_range`] is folded into `[-π/2, π/2)`, the same body in the same place
    /// with its two targets named by side (the box's handles: the left arm's is the one on
    /// the robot's left). The bodies' distribution is the one drawn.
    pub half_turn_symmetric: bool,
}

/// Two identical objects drawn in one shared area and named by side (task 1's bolts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdenticalPair {
    /// The two objects ([`SceneSpec::objects`] indices): after the draw the first is the one
    /// with the larger y (further left), so each arm's object is the one on its side.
    pub objects: [usize; 2],
    /// Smallest centre distance in the floor plane, m: closer draws are redrawn (bodies may
    /// not overlap).
    pub min_separation_m: f64,
}

/// Where a target is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TargetAnchor {
    /// Fixed in the world.
    World,
    /// Fixed in an object's frame (the box's handles): the index into [`SceneSpec::objects`].
    Object(usize),
}

/// A target point: where an object goes (tasks 1-3) or a grasp tag (task 4).
#[derive(Clone, Debug, PartialEq)]
pub struct TargetSpec {
    /// Name for messages and pictures.
    pub name: String,
    /// Its observation slot (0 or 1).
    pub slot: usize,
    /// What the position is relative to.
    pub anchor: TargetAnchor,
    /// Position in the anchor's frame, m.
    pub position: [f64; 3],
    /// The yaw the object must have there, rad (the plate; 0 otherwise).
    pub yaw: f64,
}

/// The robot at reset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotStart {
    /// Base pose in the world: x, y (m), yaw (rad).
    pub base: [f64; 3],
    /// Joint angles of the left and right arm, rad.
    pub arm_q: [[f64; ARM_DOF]; 2],
}

/// One task's scene, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    /// The task it is for.
    pub task: TaskId,
    /// Fixed bodies.
    pub fixed: Vec<FixedBody>,
    /// The task's objects (at most two).
    pub objects: Vec<ObjectSpec>,
    /// The task's targets (at most two).
    pub targets: Vec<TargetSpec>,
    /// The robot's start.
    pub robot: RobotStart,
    /// Identical objects named by side, if any.
    pub identical_pair: Option<IdenticalPair>,
}

/// The folder of the shipped scene files.
pub fn shipped_scene_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("scenes")
}

/// The shipped scene file of `task` (`assets/scenes/<task>.toml`).
pub fn shipped_scene_path(task: TaskId) -> PathBuf {
    shipped_scene_dir().join(format!("{}.toml", task.name()))
}

/// Reads the shipped scene of `task`.
pub fn load_shipped(task: TaskId) -> Result<SceneSpec, SceneError> {
    SceneSpec::from_file(shipped_scene_path(task))
}

/// A pose from a position and a yaw about z.
pub fn pose_xyz_yaw(p: [f64; 3], yaw: f64) -> Pose<f64> {
    Pose::from_parts(Translation3::new(p[0], p[1], p[2]), Rotation3::from_axis_angle(&Vector3::z_axis(), yaw))
}

impl SceneSpec {
    /// Reads and checks a scene file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::new(path, "", format!("cannot read the file: {e}")))?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks scene text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: impl AsRef<Path>) -> Result<Self, SceneError> {
        let origin = origin.as_ref();
        let raw: raw::RawScene =
            toml::from_str(text).map_err(|e| SceneError::new(origin, "", e.to_string()))?;
        raw.check(origin)
    }

    /// The object in observation slot `slot`, if any.
    pub fn object_in_slot(&self, slot: usize) -> Option<&ObjectSpec> {
        self.objects.iter().find(|o| o.slot == slot)
    }

    /// The target in observation slot `slot`, if any.
    pub fn target_in_slot(&self, slot: usize) -> Option<&TargetSpec> {
        self.targets.iter().find(|t| t.slot == slot)
    }
}

pub(crate) fn parse_role(s: &str) -> Option<FixedRole> {
    FixedRole::from_name(s)
}
