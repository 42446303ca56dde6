//! The harness's dynamic fidelity: rigid-body contact physics with rapier3d 0.36.
//!
//! Three kinds of bodies share one [`PhysicsWorld`]:
//!
//! - **kinematic** ([`PhysicsWorld::add_kinematic`]): the robot's links, gripper bodies and
//!   fingers. The harness integrates its joint servos itself and gives every link its pose each
//!   substep ([`PhysicsWorld::set_kinematic_target`]); rapier turns the pose change into a
//!   velocity so contacts see the motion, and nothing pushes a kinematic body back;
//! - **dynamic** ([`PhysicsWorld::add_dynamic`]): the scene objects (bolts, plates, boxes), with
//!   gravity, friction and contacts;
//! - **fixed** ([`PhysicsWorld::add_fixed`]): tables, beams, platforms, the floor.
//!
//! A grasp is a fixed joint between a holder (a gripper body) and the object at their relative
//! pose when the grasp completes ([`PhysicsWorld::attach`]); contacts between the object and the
//! holder and fingers are off while it holds. An object may be held by two holders at once.
//!
//! # Conventions
//!
//! - Poses in and out are [`marc_ik::Pose<f64>`]; rapier runs in f32 (its default build), so every
//!   pose is rounded to f32 on the way in (about 0.06 µm at 1 m) and widened on the way out.
//! - Shapes are [`Geometry`] in the harness convention (cylinders and capsules along local z).
//! - Contacts are computed between a dynamic body and anything else; two non-dynamic bodies never
//!   generate contacts (rapier's default, and what keeps 40 moving robot links cheap).
//!   [`PhysicsWorld::touching`] is a geometric test and works for any pair.
//! - A pair's friction coefficient is the mean of its two bodies' (rapier's default combine rule);
//!   restitution is 0 unless set with [`PhysicsWorld::set_material`].
//! - rapier's other contact defaults are kept, contact recycling among them (a pair whose relative
//!   pose moved less than 5 cm and 11° keeps its contact points): measured, it is what keeps a
//!   slender bolt dropped 5 cm upright; with a 1 mm threshold, or none, it topples in most of the
//!   substep and iteration settings tried.
//!
//! # Determinism
//!
//! rapier is built without its `parallel` feature: one step is single-threaded and the same
//! sequence of calls gives bit-identical poses (tested, also across [`Clone`]). Cross-target bit
//! equality would need rapier's `enhanced-determinism` feature, which this crate does not enable.
//!
//! # Bad input
//!
//! Nothing here panics on input. Builders and mutators return a [`PhysicsError`] and leave the
//! world unchanged; queries on an unknown [`BodyId`] return `None` (or `false`). Non-finite state
//! that rapier itself detects during a step is quarantined by rapier (the body is disabled), see
//! [`PhysicsWorld::quarantined`].

mod convert;
mod shapes;

use std::fmt;

use marc_ik::Pose;
use rapier3d::math::{Pose as RPose, Vector};
use rapier3d::prelude::{
    ActiveHooks, CCDSolver, ColliderBuilder, ColliderHandle, ColliderSet, DefaultBroadPhase,
    FixedJointBuilder, ImpulseJointHandle, ImpulseJointSet, IntegrationParameters, IslandManager,
    MultibodyJointSet, NarrowPhase, PairFilterContext, PhysicsHooks, PhysicsPipeline, RigidBodyBuilder,
    RigidBodyHandle, RigidBodySet, SoftBodySet, SolverFlags, SpringCoefficients,
};

use crate::robot::Geometry;
use convert::{PoseProblem, from_rapier, to_rapier, vec_from_rapier};

/// Default substep, s: 1/240 s, 24 substeps per 0.1 s decision step.
///
/// Measured with `tests/physics.rs` (`substep_sweep`, `step_cost_of_the_robot_scene`): an
/// 8 mm-radius, 10 cm bolt dropped 5 cm, placed (released 1 mm above the table) or pressed 1 mm
/// into the table and released stays upright (tilt < 4 mrad after 1 s) at 1/60 s with ≥ 4
/// iterations, 1/120 s and 1/240 s with ≥ 2, 1/480 s with ≥ 1; with fewer it topples or rocks
/// (1/60 s × 2: 14 mrad after placing, the drop topples). 1/240 s × 4 keeps a margin of one
/// halving either way and costs about 0.3 ms (resting bolts) to 0.4 ms (one bolt held, one
/// pushed) per decision step for the two-arm scene with 40 moving kinematic bodies, one core.
pub const DEFAULT_SUBSTEP_S: f64 = 1.0 / 240.0;

/// Default solver iterations per substep: 4. In rapier 0.36 each iteration is a sub-substep
/// (the substep is divided by the count and positions are integrated in between), so this is
/// also the number of position updates per substep; see [`DEFAULT_SUBSTEP_S`] for the margins.
pub const DEFAULT_SOLVER_ITERATIONS: usize = 4;

/// Substeps after a release during which the object still ignores the bodies that held it
/// (10 at 1/200 s: 50 ms, the fingers' first 5 mm of opening). A grasp made at an offset leaves
/// a finger a few millimetres inside the object; contacts back at once would push it out at
/// up to 3 m/s and knock a just-placed bolt over (measured, dynamic mode).
pub const RELEASE_CLEAR_SUBSTEPS: u32 = 10;

/// Default grasp-joint natural frequency, Hz (critically damped): 100 Hz.
///
/// A rigid weld (rapier's joint default, 10⁶ Hz) between an infinitely stiff kinematic gripper
/// and an object pressed into a table stores the whole fight in the contacts' warm-start
/// impulses, and releasing the object then kicks it: a bolt carried 1 mm into the table topples
/// on release at 1/240 s with 4 iterations (`substep_sweep`, "press"). At 100 Hz the grip gives
/// like a real finger pad instead: the bolt lags its palm by 0.03 to 0.1 mm while carried at
/// 0.1 m/s (gravity sag alone g/ω² = 0.025 mm), pressing 1 or 3 mm into the table and releasing
/// leaves it upright at every substep from 1/60 s to 1/480 s, and a 5 kg box held by two such
/// joints sits 0.01 mm low.
pub const DEFAULT_GRASP_FREQUENCY_HZ: f64 = 100.0;

/// Standard gravity along −z, m/s².
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Separation below which [`PhysicsWorld::touching`] reports contact, m (0.5 mm: a resting bolt
/// sits about 20 µm into the table; a gap a finger could not feel is still "touching").
pub const TOUCH_DISTANCE_M: f64 = 5e-4;

/// Longest substep accepted, s (beyond 1/30 s a bolt falls through its own radius per step).
pub const MAX_SUBSTEP_S: f64 = 1.0 / 30.0;

/// Most solver iterations accepted per substep.
pub const MAX_SOLVER_ITERATIONS: usize = 64;

/// Sleep threshold of dynamic bodies, m/s: a body whose farthest point moves slower than this
/// for 0.5 s is put to sleep. rapier's default, 0.05 m/s, is reached by a 10 cm bolt rocking
/// on its rim at 0.5 rad/s, slow enough to freeze it tilted; 5 mm/s is not.
const SLEEP_SPEED_M_S: f32 = 0.005;

/// Parameters of a [`PhysicsWorld`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// Length of one [`PhysicsWorld::step`], s; in (0, [`MAX_SUBSTEP_S`]].
    pub substep_s: f64,
    /// Gravity, m/s², world frame.
    pub gravity: [f64; 3],
    /// Constraint-solver iterations per substep; in 1..=[`MAX_SOLVER_ITERATIONS`].
    pub solver_iterations: usize,
    /// Natural frequency of the grasp joints, Hz (critically damped); finite and > 0.
    pub grasp_frequency_hz: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            substep_s: DEFAULT_SUBSTEP_S,
            gravity: DEFAULT_GRAVITY,
            solver_iterations: DEFAULT_SOLVER_ITERATIONS,
            grasp_frequency_hz: DEFAULT_GRASP_FREQUENCY_HZ,
        }
    }
}

impl PhysicsConfig {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        if !(self.substep_s > 0.0 && self.substep_s <= MAX_SUBSTEP_S) {
            return Err(PhysicsError::BadConfig { field: "substep_s" });
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(PhysicsError::BadConfig { field: "gravity" });
        }
        if !(self.grasp_frequency_hz.is_finite() && self.grasp_frequency_hz > 0.0) {
            return Err(PhysicsError::BadConfig { field: "grasp_frequency_hz" });
        }
        if self.solver_iterations == 0 || self.solver_iterations > MAX_SOLVER_ITERATIONS {
            return Err(PhysicsError::BadConfig { field: "solver_iterations" });
        }
        Ok(())
    }
}

/// A body of one [`PhysicsWorld`] (and of its clones). Ids are dense, in insertion order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BodyId(u32);

impl BodyId {
    /// Position of the body in insertion order (0 for the first body added).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for BodyId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "body {}", self.0)
    }
}

/// How a body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// Never moves except by [`PhysicsWorld::teleport`].
    Fixed,
    /// Moved by the harness to a target pose each substep; infinitely massive in contacts.
    Kinematic,
    /// Moved by gravity, contacts and grasp joints.
    Dynamic,
}

impl fmt::Display for BodyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Fixed => "fixed",
            Self::Kinematic => "kinematic",
            Self::Dynamic => "dynamic",
        })
    }
}

/// Surface properties of a body's shapes (mass is given to [`PhysicsWorld::add_dynamic`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Coulomb friction coefficient, ≥ 0 (a pair uses the mean of its two bodies').
    pub friction: f64,
    /// Restitution in [0, 1] (a pair uses the mean of its two bodies'); 0: no bounce.
    pub restitution: f64,
}

impl Material {
    /// A material with the given friction and no bounce.
    pub fn with_friction(friction: f64) -> Self {
        Self { friction, restitution: 0.0 }
    }

    fn validate(&self) -> Result<(), PhysicsError> {
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(PhysicsError::BadMaterial);
        }
        if !(self.restitution >= 0.0 && self.restitution <= 1.0) {
            return Err(PhysicsError::BadMaterial);
        }
        Ok(())
    }
}

/// Why a [`PhysicsWorld`] call was refused. The world is unchanged after any error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PhysicsError {
    /// A [`PhysicsConfig`] field is out of its documented range.
    BadConfig {
        /// The field's name.
        field: &'static str,
    },
    /// The id does not belong to this world.
    UnknownBody(BodyId),
    /// A pose has a NaN or infinite entry.
    NonFinitePose,
    /// A pose's rotation is not a rotation (not orthonormal within 1e-6, or a reflection).
    NotARotation,
    /// A shape has a non-finite or non-positive size (or a non-finite pose).
    BadShape {
        /// Position of the shape in the slice given.
        index: usize,
    },
    /// A dynamic body needs at least one shape.
    NoShapes,
    /// A mass is not finite and positive.
    BadMass,
    /// Friction is not finite and ≥ 0, or restitution is outside [0, 1].
    BadMaterial,
    /// The call needs a body of another kind.
    WrongKind {
        /// The body given.
        body: BodyId,
        /// Its kind.
        is: BodyKind,
    },
    /// An object cannot hold itself.
    SelfAttachment,
    /// The world already holds 2³² − 1 bodies.
    TooManyBodies,
    /// The object is already attached to that holder.
    AlreadyAttached {
        /// The object.
        object: BodyId,
        /// The holder.
        holder: BodyId,
    },
}

impl fmt::Display for PhysicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadConfig { field } => write!(f, "physics config: {field} out of range"),
            Self::UnknownBody(id) => write!(f, "{id} is not in this world"),
            Self::NonFinitePose => f.write_str("pose has a NaN or infinite entry"),
            Self::NotARotation => f.write_str("pose rotation is not orthonormal with determinant +1"),
            Self::BadShape { index } => write!(f, "shape {index}: size or pose not finite and positive"),
            Self::NoShapes => f.write_str("a dynamic body needs at least one shape"),
            Self::BadMass => f.write_str("mass must be finite and positive"),
            Self::BadMaterial => f.write_str("friction must be finite and >= 0, restitution in [0, 1]"),
            Self::WrongKind { body, is } => write!(f, "{body} is {is}: not allowed here"),
            Self::SelfAttachment => f.write_str("an object cannot be attached to itself"),
            Self::TooManyBodies => f.write_str("too many bodies in one world"),
            Self::AlreadyAttached { object, holder } => {
                write!(f, "{object} is already attached to {holder}")
            }
        }
    }
}

impl std::error::Error for PhysicsError {}

impl From<PoseProblem> for PhysicsError {
    fn from(p: PoseProblem) -> Self {
        match p {
            PoseProblem::NonFinite => Self::NonFinitePose,
            PoseProblem::NotARotation => Self::NotARotation,
        }
    }
}

/// What the world keeps per body.
#[derive(Clone, Debug)]
struct BodyEntry {
    handle: RigidBodyHandle,
    kind: BodyKind,
    colliders: Vec<ColliderHandle>,
}

/// One grasp: a fixed joint from `holder` to `object` and the bodies it keeps out of contact.
#[derive(Clone, Debug)]
struct Attachment {
    object: BodyId,
    holder: BodyId,
    joint: ImpulseJointHandle,
    no_contact_with: Vec<BodyId>,
}

/// An unordered pair of rigid bodies, as a sortable key.
type PairKey = ((u32, u32), (u32, u32));

fn pair_key(a: RigidBodyHandle, b: RigidBodyHandle) -> PairKey {
    let (a, b) = (a.into_raw_parts(), b.into_raw_parts());
    if a <= b { (a, b) } else { (b, a) }
}

/// The contact filter handed to rapier each step: drops pairs listed by the attachments.
struct AttachmentFilter<'a> {
    /// Sorted, deduplicated.
    disabled: &'a [PairKey],
}

impl PhysicsHooks for AttachmentFilter<'_> {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        if let (Some(a), Some(b)) = (context.rigid_body1, context.rigid_body2)
            && self.disabled.binary_search(&pair_key(a, b)).is_ok()
        {
            return None;
        }
        Some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }
}

/// A rapier world with the harness's three kinds of bodies and grasp joints.
///
/// [`Clone`] copies the whole simulation state (bodies, contacts with their warm-start impulses,
/// islands, broad phase); only rapier's scratch buffers are rebuilt. A clone steps bit-identically
/// to its original, so resetting an episode by cloning a prepared world is exact and cheap.
pub struct PhysicsWorld {
    config: PhysicsConfig,
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
    entries: Vec<BodyEntry>,
    attachments: Vec<Attachment>,
    /// Objects just let go, with the bodies that held them and the substeps left before their
    /// contacts come back (see [`RELEASE_CLEAR_SUBSTEPS`]).
    releasing: Vec<(BodyId, Vec<BodyId>, u32)>,
    disabled_pairs: Vec<PairKey>,
    steps: u64,
}

impl Clone for PhysicsWorld {
    fn clone(&self) -> Self {
        Self {
            config: self.config,
            gravity: self.gravity,
            params: self.params,
            // Scratch buffers only (rapier's own docs); a fresh one invalidates its memos.
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            soft_bodies: self.soft_bodies.clone(),
            ccd_solver: self.ccd_solver.clone(),
            entries: self.entries.clone(),
            attachments: self.attachments.clone(),
            releasing: self.releasing.clone(),
            disabled_pairs: self.disabled_pairs.clone(),
            steps: self.steps,
        }
    }
}

impl fmt::Debug for PhysicsWorld {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PhysicsWorld")
            .field("config", &self.config)
            .field("bodies", &self.entries.len())
            .field("attachments", &self.attachments.len())
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

#[allow(dead_code)]
fn assert_send() {
    fn send<T: Send>() {}
    send::<PhysicsWorld>();
}

impl PhysicsWorld {
    /// An empty world.
    pub fn new(config: PhysicsConfig) -> Result<Self, PhysicsError> {
        config.validate()?;
        let params = IntegrationParameters {
            dt: config.substep_s as f32,
            num_solver_iterations: config.solver_iterations,
            ..IntegrationParameters::default()
        };
        let g = config.gravity;
        Ok(Self {
            config,
            gravity: Vector::new(g[0] as f32, g[1] as f32, g[2] as f32),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
            entries: Vec::new(),
            attachments: Vec::new(),
            releasing: Vec::new(),
            disabled_pairs: Vec::new(),
            steps: 0,
        })
    }

    /// The configuration the world was built with.
    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// Substeps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time so far, s (`steps × substep_s`).
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.config.substep_s
    }

    /// Number of bodies added.
    pub fn body_count(&self) -> usize {
        self.entries.len()
    }

    /// The kind of a body; `None` for an id not in this world.
    pub fn kind(&self, id: BodyId) -> Option<BodyKind> {
        self.entries.get(id.index()).map(|e| e.kind)
    }

    /// Adds a fixed body; `shapes` are in the world frame (the body's own pose is the identity).
    /// An empty slice is allowed (a body with nothing to collide with).
    pub fn add_fixed(
        &mut self,
        shapes: &[(Geometry, Pose<f64>)],
        friction: f64,
    ) -> Result<BodyId, PhysicsError> {
        self.add_body(BodyKind::Fixed, shapes, None, &Pose::identity(), friction)
    }

    /// Adds a kinematic body at `pose`; `shapes` are in the body frame. An empty slice is allowed
    /// (an anchor to attach objects to). Its friction is 0.5; see [`Self::set_material`].
    pub fn add_kinematic(
        &mut self,
        shapes: &[(Geometry, Pose<f64>)],
        pose: Pose<f64>,
    ) -> Result<BodyId, PhysicsError> {
        self.add_body(BodyKind::Kinematic, shapes, None, &pose, 0.5)
    }

    /// Adds a dynamic body of total mass `mass_kg` at `pose`; `shapes` are in the body frame and
    /// share the mass in proportion to their volumes (uniform density; the centre of mass and
    /// inertia follow from the shapes).
    pub fn add_dynamic(
        &mut self,
        shapes: &[(Geometry, Pose<f64>)],
        mass_kg: f64,
        pose: Pose<f64>,
        friction: f64,
    ) -> Result<BodyId, PhysicsError> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(PhysicsError::BadMass);
        }
        if shapes.is_empty() {
            return Err(PhysicsError::NoShapes);
        }
        self.add_body(BodyKind::Dynamic, shapes, Some(mass_kg), &pose, friction)
    }

    fn add_body(
        &mut self,
        kind: BodyKind,
        shapes: &[(Geometry, Pose<f64>)],
        mass_kg: Option<f64>,
        pose: &Pose<f64>,
        friction: f64,
    ) -> Result<BodyId, PhysicsError> {
        Material::with_friction(friction).validate()?;
        let body_pose = to_rapier(pose)?;
        if self.entries.len() >= u32::MAX as usize {
            return Err(PhysicsError::TooManyBodies);
        }
        // Check everything before touching rapier, so an error leaves the world as it was.
        let mut prepared = Vec::with_capacity(shapes.len());
        for (index, (geometry, shape_pose)) in shapes.iter().enumerate() {
            let shape = shapes::prepare(geometry).ok_or(PhysicsError::BadShape { index })?;
            let at = to_rapier(shape_pose).map_err(|_| PhysicsError::BadShape { index })?;
            prepared.push((shape, at));
        }
        let total_volume: f64 = prepared.iter().map(|(s, _)| s.volume).sum();
        if mass_kg.is_some() && !(total_volume.is_finite() && total_volume > 0.0) {
            return Err(PhysicsError::BadMass);
        }

        let builder = match kind {
            BodyKind::Fixed => RigidBodyBuilder::fixed(),
            BodyKind::Kinematic => RigidBodyBuilder::kinematic_position_based(),
            BodyKind::Dynamic => RigidBodyBuilder::dynamic(),
        };
        let mut body = builder.pose(body_pose).build();
        if kind == BodyKind::Dynamic {
            body.activation_mut().normalized_linear_threshold = SLEEP_SPEED_M_S;
        }
        let handle = self.bodies.insert(body);
        let mut colliders = Vec::with_capacity(prepared.len());
        for (shape, at) in prepared {
            let mut collider = ColliderBuilder::new(shape.shape)
                .position(at * shape.local)
                .friction(friction as f32)
                .restitution(0.0);
            collider = match mass_kg {
                Some(m) => collider.mass((m * shape.volume / total_volume) as f32),
                None => collider.density(0.0),
            };
            colliders.push(self.colliders.insert_with_parent(collider.build(), handle, &mut self.bodies));
        }
        let id = BodyId(self.entries.len() as u32);
        self.entries.push(BodyEntry { handle, kind, colliders });
        Ok(id)
    }

    fn entry(&self, id: BodyId) -> Result<&BodyEntry, PhysicsError> {
        self.entries.get(id.index()).ok_or(PhysicsError::UnknownBody(id))
    }

    /// Sets the friction and restitution of every shape of a body.
    pub fn set_material(&mut self, id: BodyId, material: Material) -> Result<(), PhysicsError> {
        material.validate()?;
        let entry = self.entries.get(id.index()).ok_or(PhysicsError::UnknownBody(id))?;
        for &c in &entry.colliders {
            if let Some(collider) = self.colliders.get_mut(c) {
                collider.set_friction(material.friction as f32);
                collider.set_restitution(material.restitution as f32);
            }
        }
        Ok(())
    }

    /// Sets where a kinematic body will be at the end of the next [`Self::step`]. rapier moves it
    /// there at the constant velocity that covers the distance in one substep, and contacts use
    /// that velocity. Without a new target the body stays where it is (zero velocity).
    ///
    /// Errors (the previous target stays): unknown id, not kinematic, non-finite or improper
    /// pose.
    pub fn set_kinematic_target(&mut self, id: BodyId, pose: Pose<f64>) -> Result<(), PhysicsError> {
        let entry = self.entry(id)?;
        if entry.kind != BodyKind::Kinematic {
            return Err(PhysicsError::WrongKind { body: id, is: entry.kind });
        }
        let target = to_rapier(&pose)?;
        if let Some(body) = self.bodies.get_mut(entry.handle) {
            body.set_next_kinematic_position(target);
        }
        Ok(())
    }

    /// Puts a body (of any kind) at `pose` now, with zero velocity and no pending kinematic
    /// motion. A fixed body's shapes move with it (its pose starts as the identity). An attached
    /// object's grasp joint pulls it back towards its holder on the next step: detach first.
    ///
    /// rapier keeps its contact history (warm-start impulses) across a teleport, so a world reset
    /// by teleporting is close to, not bit-identical with, a fresh one: clone a prepared world
    /// for exact resets.
    pub fn teleport(&mut self, id: BodyId, pose: Pose<f64>) -> Result<(), PhysicsError> {
        let entry = self.entry(id)?;
        let at = to_rapier(&pose)?;
        if let Some(body) = self.bodies.get_mut(entry.handle) {
            body.set_position(at, true);
            body.set_linvel(Vector::ZERO, true);
            body.set_angvel(Vector::ZERO, true);
            body.reset_forces(true);
            body.reset_torques(true);
        }
        Ok(())
    }

    /// Welds `object` (dynamic) to `holder` (any other body) at their current relative pose: a
    /// fixed joint from then on. Contacts between the object and the holder, and between the
    /// object and every body in `no_contact_with` (the fingers), are off until it is detached.
    /// Attach the same object to a second holder to hold it with two grippers.
    ///
    /// The joint is a critically damped spring of [`PhysicsConfig::grasp_frequency_hz`] in all six
    /// directions (see [`DEFAULT_GRASP_FREQUENCY_HZ`] for why not a rigid weld): at 100 Hz a held
    /// object lags its holder by under 0.1 mm and 1 mrad (the bolt carried at 0.1 m/s, the 5 kg
    /// box lifted by two holders; see the tests). The frequency is read when the joint is made.
    pub fn attach(
        &mut self,
        object: BodyId,
        holder: BodyId,
        no_contact_with: &[BodyId],
    ) -> Result<(), PhysicsError> {
        let obj = self.entry(object)?;
        let hold = self.entry(holder)?;
        for &other in no_contact_with {
            self.entry(other)?;
        }
        if obj.kind != BodyKind::Dynamic {
            return Err(PhysicsError::WrongKind { body: object, is: obj.kind });
        }
        if object == holder {
            return Err(PhysicsError::SelfAttachment);
        }
        if self.attachments.iter().any(|a| a.object == object && a.holder == holder) {
            return Err(PhysicsError::AlreadyAttached { object, holder });
        }
        let (obj_handle, hold_handle) = (obj.handle, hold.handle);
        let (Some(obj_body), Some(hold_body)) = (self.bodies.get(obj_handle), self.bodies.get(hold_handle))
        else {
            return Err(PhysicsError::UnknownBody(object));
        };
        let relative = hold_body.position().inv_mul(obj_body.position());
        let joint = FixedJointBuilder::new()
            .local_frame1(relative)
            .local_frame2(RPose::IDENTITY)
            .softness(SpringCoefficients::new(self.config.grasp_frequency_hz as f32, 1.0))
            .contacts_enabled(false);
        let joint = self.impulse_joints.insert(hold_handle, obj_handle, joint, true);
        self.attachments.push(Attachment {
            object,
            holder,
            joint,
            no_contact_with: no_contact_with.iter().copied().filter(|&b| b != object).collect(),
        });
        self.refresh_contact_filter();
        Ok(())
    }

    /// Removes every grasp joint of `object` and turns its contacts with the holders and fingers
    /// back on (fingers still pressing into it push it out, at most at rapier's 3 m/s corrective
    /// speed: open them first or at once). Returns how many joints were removed (0 for an unknown
    /// id or an object that was not attached).
    pub fn detach(&mut self, object: BodyId) -> usize {
        self.detach_where(|a| a.object == object)
    }

    /// Removes only the grasp joint between `object` and `holder` (a hand-over: the other holder
    /// keeps it). Returns whether there was one.
    pub fn detach_from(&mut self, object: BodyId, holder: BodyId) -> bool {
        self.detach_where(|a| a.object == object && a.holder == holder) > 0
    }

    fn detach_where(&mut self, mut matches: impl FnMut(&Attachment) -> bool) -> usize {
        let mut removed = 0;
        let mut kept = Vec::with_capacity(self.attachments.len());
        for attachment in std::mem::take(&mut self.attachments) {
            if matches(&attachment) {
                self.impulse_joints.remove(attachment.joint, true);
                // Wake the object: it may have been resting in its holder's grip.
                if let Some(entry) = self.entries.get(attachment.object.index())
                    && let Some(body) = self.bodies.get_mut(entry.handle)
                {
                    body.wake_up(true);
                }
                let mut bodies = attachment.no_contact_with.clone();
                bodies.push(attachment.holder);
                self.releasing.push((attachment.object, bodies, RELEASE_CLEAR_SUBSTEPS));
                removed += 1;
            } else {
                kept.push(attachment);
            }
        }
        self.attachments = kept;
        if removed > 0 {
            self.refresh_contact_filter();
        }
        removed
    }

    /// The holders `object` is attached to, in attachment order (empty for an unknown id).
    pub fn holders_of(&self, object: BodyId) -> Vec<BodyId> {
        self.attachments.iter().filter(|a| a.object == object).map(|a| a.holder).collect()
    }

    /// Rebuilds the disabled-pair list and the hook flags of attached objects' colliders.
    fn refresh_contact_filter(&mut self) {
        let mut pairs = Vec::new();
        // Held objects ignore their holders and fingers; just released ones still do.
        let held = self.attachments.iter().map(|a| (a.object, a.no_contact_with.iter().chain([&a.holder])));
        let released = self.releasing.iter().map(|(object, bodies, _)| (*object, bodies.iter().chain([])));
        for (object, others) in
            held.map(|(o, b)| (o, b.collect::<Vec<_>>())).chain(released.map(|(o, b)| (o, b.collect())))
        {
            let Some(obj) = self.entries.get(object.index()) else { continue };
            for other in others {
                if let Some(e) = self.entries.get(other.index()) {
                    pairs.push(pair_key(obj.handle, e.handle));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        self.disabled_pairs = pairs;
        // Only attached objects' colliders ask for the filter: rapier then never recycles their
        // contacts (a pair's filtering is re-evaluated every step), everyone else keeps recycling.
        for (index, entry) in self.entries.iter().enumerate() {
            if entry.kind != BodyKind::Dynamic {
                continue;
            }
            let attached = self.attachments.iter().any(|a| a.object.index() == index)
                || self.releasing.iter().any(|(o, _, _)| o.index() == index);
            let hooks = if attached { ActiveHooks::FILTER_CONTACT_PAIRS } else { ActiveHooks::empty() };
            for &c in &entry.colliders {
                if let Some(collider) = self.colliders.get_mut(c)
                    && collider.active_hooks() != hooks
                {
                    collider.set_active_hooks(hooks);
                }
            }
        }
    }

    /// Advances the simulation by one substep ([`PhysicsConfig::substep_s`]).
    pub fn step(&mut self) {
        let filter = AttachmentFilter { disabled: &self.disabled_pairs };
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &filter,
            &(),
        );
        self.steps += 1;
        if !self.releasing.is_empty() {
            for r in &mut self.releasing {
                r.2 = r.2.saturating_sub(1);
            }
            let before = self.releasing.len();
            self.releasing.retain(|r| r.2 > 0);
            if self.releasing.len() != before {
                self.refresh_contact_filter();
            }
        }
    }

    /// A body's pose (its frame, not its centre of mass); `None` for an unknown id. A fixed body's
    /// pose is the identity unless it was teleported.
    pub fn pose(&self, id: BodyId) -> Option<Pose<f64>> {
        let entry = self.entries.get(id.index())?;
        self.bodies.get(entry.handle).map(|b| from_rapier(b.position()))
    }

    /// A body's linear velocity (of its centre of mass), m/s; `None` for an unknown id. A
    /// kinematic body reports the velocity of its last substep's motion.
    pub fn linear_velocity(&self, id: BodyId) -> Option<[f64; 3]> {
        let entry = self.entries.get(id.index())?;
        self.bodies.get(entry.handle).map(|b| vec_from_rapier(b.linvel()))
    }

    /// A body's angular velocity, rad/s, world frame; `None` for an unknown id.
    pub fn angular_velocity(&self, id: BodyId) -> Option<[f64; 3]> {
        let entry = self.entries.get(id.index())?;
        self.bodies.get(entry.handle).map(|b| vec_from_rapier(b.angvel()))
    }

    /// Whether two bodies' shapes overlap or are within [`TOUCH_DISTANCE_M`], at their current
    /// poses. Geometric: it works for any pair of kinds and ignores contact filtering (a held
    /// bolt touches its fingers). `false` for an unknown id or the same id twice.
    pub fn touching(&self, a: BodyId, b: BodyId) -> bool {
        self.distance(a, b).is_some_and(|d| d <= TOUCH_DISTANCE_M)
    }

    /// Smallest distance between two bodies' shapes, m (0 when they overlap); `None` for an
    /// unknown id, the same id twice, or a body without shapes.
    pub fn distance(&self, a: BodyId, b: BodyId) -> Option<f64> {
        if a == b {
            return None;
        }
        let (ea, eb) = (self.entries.get(a.index())?, self.entries.get(b.index())?);
        let (ba, bb) = (self.bodies.get(ea.handle)?, self.bodies.get(eb.handle)?);
        // Collider poses from the body poses: right after a teleport, before the next step syncs
        // rapier's own collider poses.
        let world = |body: &rapier3d::prelude::RigidBody, c: &rapier3d::prelude::Collider| {
            c.position_wrt_parent().map_or(*c.position(), |local| *body.position() * *local)
        };
        let mut best: Option<f32> = None;
        for &ca in &ea.colliders {
            let Some(ca) = self.colliders.get(ca) else { continue };
            let pa = world(ba, ca);
            for &cb in &eb.colliders {
                let Some(cb) = self.colliders.get(cb) else { continue };
                let pb = world(bb, cb);
                let Ok(d) = rapier3d::parry::query::distance(&pa, ca.shape(), &pb, cb.shape()) else {
                    continue;
                };
                best = Some(best.map_or(d.distance, |m: f32| m.min(d.distance)));
            }
        }
        best.map(f64::from)
    }

    /// Whether a dynamic body is asleep (at rest, skipped by the solver until something touches
    /// it); `None` for an unknown id.
    pub fn is_sleeping(&self, id: BodyId) -> Option<bool> {
        let entry = self.entries.get(id.index())?;
        self.bodies.get(entry.handle).map(|b| b.is_sleeping())
    }

    /// Bodies rapier disabled during the last step because their state became non-finite (cannot
    /// happen through this API's checked inputs; a guard against solver blow-ups).
    pub fn quarantined(&self) -> Vec<BodyId> {
        let quarantine = self.pipeline.quarantine();
        self.entries
            .iter()
            .enumerate()
            .filter(|(_, e)| quarantine.bodies().contains(&e.handle))
            .map(|(i, _)| BodyId(i as u32))
            .collect()
    }
}
