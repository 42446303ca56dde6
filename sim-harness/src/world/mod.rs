//! The simulated world: the robot, the scene's fixed bodies and its objects, in one of two
//! fidelities with the same API ([`Fidelity`]).
//!
//! - **Kinematic**: joints go to their commanded targets at their speed limits, objects are
//!   poses (a held object rides on its gripper, a released one stays where it was let go),
//!   contacts come from collision queries. This is for training throughput.
//! - **Dynamic**: the same joint commands drive a PD servo per joint (gravity-compensated,
//!   speed- and torque-limited, integrated per physics substep); the robot's links are
//!   kinematic bodies in rapier3d that push the objects, which are dynamic bodies with gravity,
//!   friction and contacts; a grasp is a fixed joint created when the gripper closes on an
//!   object and removed when it opens. This is for evaluation and HIL. Why not a rapier
//!   multibody arm: see `dynamic.rs`.
//!
//! Both fidelities classify contacts the same way ([`Contacts`]), from the same shapes.

mod body;
mod collide;
mod contacts;
mod dynamic;

use std::sync::Arc;

use marc_controller::base::twist_of;
use marc_ik::{ARM_DOF, Pose};
use nalgebra::{Point3, Vector3};

pub use body::{RobotBody, RobotGeometry, RobotPart, RobotState, ToolPoses};
pub use collide::{Posed, bounding_radius};
pub use contacts::{ContactModel, Contacts};

use crate::rng::Rng;
use crate::scene::{SceneSpec, TargetAnchor, pose_xyz_yaw};

/// How closely the world is simulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fidelity {
    /// Joints follow their targets exactly (within speed limits); contacts by queries.
    Kinematic,
    /// PD joint servos, rapier3d rigid-body physics for the objects.
    Dynamic,
}

impl Fidelity {
    /// The CLI name.
    pub const fn name(self) -> &'static str {
        match self {
            Fidelity::Kinematic => "kinematic",
            Fidelity::Dynamic => "dynamic",
        }
    }

    /// The fidelity with this CLI name.
    pub fn from_name(s: &str) -> Option<Fidelity> {
        [Fidelity::Kinematic, Fidelity::Dynamic].into_iter().find(|f| f.name() == s)
    }
}

/// What the robot is told to do, held for the next [`World::advance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint position targets, rad (left, right).
    pub arm_q_target: [[f64; ARM_DOF]; 2],
    /// Joint velocity feed-forward, rad/s (left, right): the speed at which the command means
    /// the joint to arrive at its target at the end of the period, as a drive's setpoint
    /// interpolator uses it. Zero for a plain position command. The kinematic fidelity does
    /// not need it (its joints reach a reachable target within the period anyway).
    pub arm_qdot_feedforward: [[f64; ARM_DOF]; 2],
    /// Close (true) or open each gripper.
    pub gripper_closed: [bool; 2],
    /// Wheel command: four steer angles (rad), four wheel speeds (rad/s); the base moves with
    /// the least-squares twist of these (the controller's wheel model).
    pub wheels: [f64; 8],
}

/// Control period of the world's inner loop, s (the controller's 100 Hz cycle).
pub const CONTROL_DT_S: f64 = 0.01;
/// Largest base speed, m/s (the safety filter's box).
pub const MAX_BASE_SPEED_M_S: f64 = 0.5;
/// Largest base turn rate, rad/s.
pub const MAX_BASE_TURN_RAD_S: f64 = 1.0;
/// A closing gripper captures an object when its fingertip centre is this close to the
/// object's grasp region, m (the fingers' 4 cm stroke centred on it).
pub const CAPTURE_DISTANCE_M: f64 = 0.015;

/// Most redraws of an identical pair drawn too close together (then the last draw stands).
const IDENTICAL_PAIR_REDRAWS: usize = 64;

/// `yaw` (rad) folded into `[-π/2, π/2)` by whole half turns: for a body that half a turn
/// leaves the same, the same body in the same place.
pub fn fold_half_turn(yaw: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    (yaw + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2
}

/// A grasp region of an object: a segment in its frame the fingertip centre may close on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspRegion {
    /// Segment ends in the object's frame, m.
    pub a: Vector3<f64>,
    /// See `a`.
    pub b: Vector3<f64>,
}

/// One object's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectState {
    /// World pose of the object's frame.
    pub pose: Pose<f64>,
    /// For each arm holding it: the object's pose in that arm's fingertip frame.
    pub held: [Option<Pose<f64>>; 2],
}

impl ObjectState {
    /// Held by at least one arm.
    pub fn is_held(&self) -> bool {
        self.held.iter().any(Option::is_some)
    }
}

/// The world: robot state, objects, contacts, and the physics when dynamic.
#[derive(Clone)]
pub struct World {
    scene: Arc<SceneSpec>,
    geometry: Arc<RobotGeometry>,
    contact_model: Arc<ContactModel>,
    fidelity: Fidelity,
    robot: RobotState,
    /// Joint velocities (dynamic servo state), rad/s.
    arm_qdot: [[f64; ARM_DOF]; 2],
    command: Command,
    objects: Vec<ObjectState>,
    grasp_regions: Vec<Vec<GraspRegion>>,
    body_poses: Vec<Pose<f64>>,
    tools: ToolPoses,
    dynamic: Option<Box<dynamic::DynamicBackend>>,
    time_s: f64,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("task", &self.scene.task)
            .field("fidelity", &self.fidelity)
            .field("robot", &self.robot)
            .field("time_s", &self.time_s)
            .finish_non_exhaustive()
    }
}

/// The grasp regions of a scene's objects: a bolt along its axis (leaving room for the fingers
/// at both ends), the plate's handle bar, the box's two handle bars (the targets on it).
fn grasp_regions(scene: &SceneSpec) -> Vec<Vec<GraspRegion>> {
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let on_object: Vec<GraspRegion> = scene
                .targets
                .iter()
                .filter(|t| t.anchor == TargetAnchor::Object(i))
                .map(|t| {
                    let c = Vector3::from(t.position);
                    GraspRegion { a: c - Vector3::x() * 0.05, b: c + Vector3::x() * 0.05 }
                })
                .collect();
            if !on_object.is_empty() {
                return on_object;
            }
            match o.parts.first() {
                Some((crate::robot::Geometry::Cylinder { length, .. }, p)) if o.parts.len() == 1 => {
                    let c = p.translation.vector;
                    let half = (0.5 * length - 0.015).max(0.0);
                    vec![GraspRegion { a: c - Vector3::z() * half, b: c + Vector3::z() * half }]
                }
                _ => vec![GraspRegion { a: Vector3::x() * -0.03, b: Vector3::x() * 0.03 }],
            }
        })
        .collect()
}

/// Distance from `p` to the segment `a`-`b`, m.
pub fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * t)).norm()
}

impl World {
    /// A world for `scene`, reset to its unrandomised start.
    pub fn new(scene: Arc<SceneSpec>, geometry: Arc<RobotGeometry>, fidelity: Fidelity) -> Self {
        let contact_model = Arc::new(ContactModel::new(&geometry, &scene));
        let robot = RobotState {
            base: scene.robot.base,
            arm_q: scene.robot.arm_q,
            finger_opening: [geometry.finger_limit(); 2],
            steer: [0.0; 4],
            wheel_speed: [0.0; 4],
        };
        let command = Command {
            arm_q_target: robot.arm_q,
            arm_qdot_feedforward: [[0.0; ARM_DOF]; 2],
            gripper_closed: [false; 2],
            wheels: [0.0; 8],
        };
        let objects = scene
            .objects
            .iter()
            .map(|o| ObjectState { pose: pose_xyz_yaw(o.area_center, 0.0), held: [None; 2] })
            .collect();
        let grasp_regions = grasp_regions(&scene);
        let mut world = World {
            scene,
            geometry,
            contact_model,
            fidelity,
            robot,
            arm_qdot: [[0.0; ARM_DOF]; 2],
            command,
            objects,
            grasp_regions,
            body_poses: Vec::new(),
            tools: ToolPoses { fingertips: [Pose::identity(); 2], palms: [Pose::identity(); 2] },
            dynamic: None,
            time_s: 0.0,
        };
        world.refresh_poses();
        if fidelity == Fidelity::Dynamic {
            world.dynamic = dynamic::backend(&world).map(Box::new);
        }
        world
    }

    /// Puts the robot at its start and the objects at random places in their areas (uniform
    /// position and yaw, from `seed`).
    pub fn reset(&mut self, seed: u64) {
        let mut rng = Rng::new(seed);
        self.robot = RobotState {
            base: self.scene.robot.base,
            arm_q: self.scene.robot.arm_q,
            finger_opening: [self.geometry.finger_limit(); 2],
            steer: [0.0; 4],
            wheel_speed: [0.0; 4],
        };
        self.arm_qdot = [[0.0; ARM_DOF]; 2];
        self.command = Command {
            arm_q_target: self.robot.arm_q,
            arm_qdot_feedforward: [[0.0; ARM_DOF]; 2],
            gripper_closed: [false; 2],
            wheels: [0.0; 8],
        };
        let draw = |rng: &mut Rng, spec: &crate::scene::ObjectSpec| {
            let [cx, cy, cz] = spec.area_center;
            let x = cx + spec.area_size[0] * (rng.unit() - 0.5);
            let y = cy + spec.area_size[1] * (rng.unit() - 0.5);
            let mut yaw = rng.uniform(spec.yaw_range[0], spec.yaw_range[1]);
            if spec.half_turn_symmetric {
                yaw = fold_half_turn(yaw);
            }
            ObjectState { pose: pose_xyz_yaw([x, y, cz], yaw), held: [None; 2] }
        };
        for (state, spec) in self.objects.iter_mut().zip(self.scene.objects.iter()) {
            *state = draw(&mut rng, spec);
        }
        if let Some(pair) = self.scene.identical_pair {
            let [a, b] = pair.objects;
            let apart = |objects: &[ObjectState]| {
                let d = objects[a].pose.translation.vector - objects[b].pose.translation.vector;
                d.x.hypot(d.y) >= pair.min_separation_m
            };
            // The scene check keeps the separation under a quarter of the area's smaller side,
            // so a redraw is rare (each one < 20 %); the cap only bounds the loop.
            for _ in 0..IDENTICAL_PAIR_REDRAWS {
                if apart(&self.objects) {
                    break;
                }
                self.objects[a] = draw(&mut rng, &self.scene.objects[a]);
                self.objects[b] = draw(&mut rng, &self.scene.objects[b]);
            }
            // Named by side: the first of the pair is the one further left (larger y).
            if self.objects[a].pose.translation.vector.y < self.objects[b].pose.translation.vector.y {
                self.objects.swap(a, b);
            }
        }
        self.time_s = 0.0;
        self.refresh_poses();
        if let Some(d) = self.dynamic.as_mut() {
            d.reset(&self.robot, &self.body_poses, &self.objects);
        }
    }

    fn refresh_poses(&mut self) {
        let mut poses = std::mem::take(&mut self.body_poses);
        self.tools = self.geometry.poses(&self.robot, &mut poses);
        self.body_poses = poses;
    }

    /// The scene.
    pub fn scene(&self) -> &SceneSpec {
        &self.scene
    }
    /// The robot's bodies.
    pub fn geometry(&self) -> &RobotGeometry {
        &self.geometry
    }
    /// The fidelity.
    pub fn fidelity(&self) -> Fidelity {
        self.fidelity
    }
    /// The robot's joint state.
    pub fn robot(&self) -> &RobotState {
        &self.robot
    }
    /// Joint velocities, rad/s (the servo state in the dynamic mode; the last motion in the
    /// kinematic mode).
    pub fn arm_qdot(&self) -> &[[f64; ARM_DOF]; 2] {
        &self.arm_qdot
    }
    /// The objects, in scene order.
    pub fn objects(&self) -> &[ObjectState] {
        &self.objects
    }
    /// World poses of the robot's bodies ([`RobotGeometry::bodies`] order).
    pub fn body_poses(&self) -> &[Pose<f64>] {
        &self.body_poses
    }
    /// Fingertip and palm poses, world frame.
    pub fn tools(&self) -> &ToolPoses {
        &self.tools
    }
    /// Simulated time since reset, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// The base's pose in the world.
    pub fn base_pose(&self) -> Pose<f64> {
        RobotGeometry::base_pose(&self.robot)
    }
    /// True when the rigid-body physics runs (dynamic fidelity and a scene it accepted).
    pub fn physics_active(&self) -> bool {
        self.dynamic.is_some()
    }
    /// The command being executed.
    pub fn command(&self) -> &Command {
        &self.command
    }

    /// World position of target `slot` (targets on an object move with it).
    pub fn target_position(&self, slot: usize) -> Option<Point3<f64>> {
        let t = self.scene.target_in_slot(slot)?;
        let p = Point3::from(t.position);
        Some(match t.anchor {
            TargetAnchor::World => p,
            TargetAnchor::Object(i) => self.objects.get(i)?.pose * p,
        })
    }

    /// Which object arm `arm` holds, if any.
    pub fn held_by(&self, arm: usize) -> Option<usize> {
        self.objects.iter().position(|o| o.held.get(arm).is_some_and(Option::is_some))
    }

    /// The grasp regions of object `i`, object frame.
    pub fn grasp_regions(&self, i: usize) -> &[GraspRegion] {
        self.grasp_regions.get(i).map_or(&[], Vec::as_slice)
    }

    /// Distance from arm `arm`'s fingertip centre to object `i`'s nearest grasp region, m.
    pub fn grasp_distance(&self, arm: usize, i: usize) -> f64 {
        let (Some(o), Some(tip)) = (self.objects.get(i), self.tools.fingertips.get(arm)) else {
            return f64::INFINITY;
        };
        let local = o.pose.inverse() * Point3::from(tip.translation.vector);
        self.grasp_regions(i)
            .iter()
            .map(|r| point_segment_distance(&local.coords, &r.a, &r.b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Contacts in the current configuration.
    pub fn contacts(&self) -> Contacts {
        self.contact_model.classify(&self.body_poses, &self.objects)
    }

    /// Names of the robot bodies in self-collision now (diagnostics).
    pub fn self_collision_pairs(&self) -> Vec<(String, String)> {
        let b = self.geometry.bodies();
        self.contact_model
            .touching_self_pairs(&self.body_poses)
            .into_iter()
            .map(|(i, j)| (b[i].link.clone(), b[j].link.clone()))
            .collect()
    }

    /// Sets the command executed by the next [`World::advance`] calls.
    pub fn set_command(&mut self, command: Command) {
        self.command = command;
    }

    /// Runs the world for `duration_s` (rounded to whole control periods, at least one).
    pub fn advance(&mut self, duration_s: f64) {
        let periods = (duration_s / CONTROL_DT_S).round().max(1.0) as u32;
        for _ in 0..periods {
            self.control_period();
        }
        // The kinematic periods only kept the tool frames current.
        if self.fidelity == Fidelity::Kinematic {
            self.refresh_poses();
        }
    }

    fn control_period(&mut self) {
        let dt = CONTROL_DT_S;
        // Grippers: open or close at the finger speed; a closing gripper captures what is
        // between its fingers, an opening one lets go.
        for arm in 0..2 {
            let closed = self.command.gripper_closed[arm];
            let holding = self.held_by(arm);
            if closed && holding.is_none() {
                let captured = (0..self.objects.len())
                    .filter(|&i| self.grasp_distance(arm, i) < CAPTURE_DISTANCE_M)
                    .min_by(|&a, &b| self.grasp_distance(arm, a).total_cmp(&self.grasp_distance(arm, b)));
                if let Some(i) = captured {
                    self.attach(arm, i);
                }
            } else if !closed && let Some(i) = holding {
                self.release(arm, i);
            }
            let stop = if self.held_by(arm).is_some() { 0.008 } else { 0.0 };
            let goal = if closed { stop } else { self.geometry.finger_limit() };
            let step = self.geometry.finger_speed() * dt;
            let open = &mut self.robot.finger_opening[arm];
            *open += (goal - *open).clamp(-step, step);
        }
        match self.fidelity {
            Fidelity::Kinematic => self.kinematic_period(dt),
            Fidelity::Dynamic => {
                if let Some(mut d) = self.dynamic.take() {
                    d.period(self, dt);
                    self.dynamic = Some(d);
                }
            }
        }
        self.time_s += dt;
    }

    fn move_base(&mut self, dt: f64) {
        let wheels: [f32; 8] = self.command.wheels.map(|w| w as f32);
        let [vx, vy, w] = twist_of(&marc_controller::base::SHIPPED_WHEELS, &wheels).map(f64::from);
        let speed = (vx * vx + vy * vy).sqrt();
        let scale = if speed > MAX_BASE_SPEED_M_S { MAX_BASE_SPEED_M_S / speed } else { 1.0 };
        let (vx, vy, w) = (vx * scale, vy * scale, w.clamp(-MAX_BASE_TURN_RAD_S, MAX_BASE_TURN_RAD_S));
        let [x, y, yaw] = self.robot.base;
        let (s, c) = yaw.sin_cos();
        self.robot.base = [x + (c * vx - s * vy) * dt, y + (s * vx + c * vy) * dt, yaw + w * dt];
        for k in 0..4 {
            self.robot.steer[k] = self.command.wheels[k];
            self.robot.wheel_speed[k] = self.command.wheels[4 + k];
        }
    }

    fn kinematic_period(&mut self, dt: f64) {
        self.move_base(dt);
        for arm in 0..2 {
            let model = &self.geometry.arms()[arm];
            let (lo, hi, vmax) = (model.lower_limits(), model.upper_limits(), model.speed_limits());
            for j in 0..ARM_DOF {
                let target = self.command.arm_q_target[arm][j].clamp(lo[j], hi[j]);
                let q = self.robot.arm_q[arm][j];
                let step = (target - q).clamp(-vmax[j] * dt, vmax[j] * dt);
                let step = if step.is_finite() { step } else { 0.0 };
                self.robot.arm_q[arm][j] = q + step;
                self.arm_qdot[arm][j] = step / dt;
            }
        }
        self.tools = self.geometry.tool_poses(&self.robot);
        self.carry_held();
    }

    /// Moves held objects with their grippers (a box held by both arms follows the left).
    fn carry_held(&mut self) {
        for o in &mut self.objects {
            if let Some((arm, rel)) = o.held.iter().enumerate().find_map(|(a, h)| h.map(|r| (a, r))) {
                o.pose = self.tools.fingertips[arm] * rel;
            }
        }
    }

    /// Arm `arm` takes object `i` where it is now (the grasp of the gripper closing on it).
    pub fn attach(&mut self, arm: usize, i: usize) {
        let tip = self.tools.fingertips[arm];
        if let Some(o) = self.objects.get_mut(i) {
            o.held[arm] = Some(tip.inverse() * o.pose);
        }
        if let Some(d) = self.dynamic.as_mut() {
            d.attach(arm, i);
        }
    }

    /// Arm `arm` lets go of object `i`.
    pub fn release(&mut self, arm: usize, i: usize) {
        if let Some(o) = self.objects.get_mut(i) {
            o.held[arm] = None;
        }
        if let Some(d) = self.dynamic.as_mut() {
            d.detach(arm, i);
        }
    }

    /// Training shortcut (the paper grants grasps without running IK): object `i` jumps into
    /// arm `arm`'s gripper (its frame `ahead` m beyond the fingertip centre along the gripper
    /// axis, its rotation kept) and is held.
    pub fn grant_grasp(&mut self, arm: usize, i: usize, ahead: f64) {
        let tip = self.tools.fingertips[arm];
        if let Some(o) = self.objects.get_mut(i) {
            let axis = tip.rotation.matrix().column(2).into_owned();
            o.pose.translation.vector = tip.translation.vector + axis * ahead;
            o.held[arm] = Some(tip.inverse() * o.pose);
        }
        self.robot.finger_opening[arm] = 0.008;
        self.command.gripper_closed[arm] = true;
        if let Some(d) = self.dynamic.as_mut() {
            d.sync_objects(&self.objects);
            d.attach(arm, i);
        }
    }

    /// Training shortcut: object `i` is put at `pose` and let go by every arm.
    pub fn grant_place(&mut self, i: usize, pose: Pose<f64>) {
        if let Some(o) = self.objects.get_mut(i) {
            o.pose = pose;
            o.held = [None; 2];
        }
        for arm in 0..2 {
            if let Some(d) = self.dynamic.as_mut() {
                d.detach(arm, i);
            }
        }
        if let Some(d) = self.dynamic.as_mut() {
            d.sync_objects(&self.objects);
        }
    }
}
