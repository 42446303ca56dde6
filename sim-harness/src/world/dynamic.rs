//! The dynamic fidelity: PD joint servos integrated per physics substep, the robot's bodies as
//! kinematic bodies in rapier3d (through [`crate::physics`]) that push the dynamic objects, and
//! grasps as fixed joints.
//!
//! Why not rapier multibody arms: measured here, a multibody step of two 7-DOF arms costs about
//! 75 µs at 1/240 s (DESIGN.md), so a 0.1 s decision step would cost about 1.9 ms before any
//! object: under the 1,000 env steps/s the harness needs on two cores. The arms of an industrial
//! robot are stiff position-servoed chains; what matters to the tasks is how their joints follow
//! a command (lag, speed limits), and that the objects they touch move physically. So each
//! joint is a gravity-compensated PD servo (ω = 40 rad/s, critically damped, speed-limited
//! to the URDF's limit and acceleration-limited), and the links follow it as kinematic bodies:
//! contacts push objects but do not push the arm back (a link driven into a table penetrates;
//! the contact model counts that as a collision, as it should).
//!
//! The base (task 4) moves by the wheel-kinematics model (the controller's least-squares twist
//! of the wheel command), as a kinematic body too.

use marc_ik::{ARM_DOF, Pose};

use super::body::RobotPart;
use super::{ObjectState, RobotState, World};
use crate::physics::{BodyId, PhysicsConfig, PhysicsWorld};

/// Servo natural frequency, rad/s.
pub const SERVO_OMEGA_RAD_S: f64 = 40.0;
/// Servo acceleration limit, rad/s²: the fastest joint (2.36 rad/s) reaches its speed limit in
/// 40 ms, under half a decision step (at 20 rad/s² the learned policies, trained on the
/// kinematic model's instant speed changes, lagged their own commands by half a step).
pub const SERVO_MAX_ACCEL_RAD_S2: f64 = 60.0;
/// Physics substeps per control period (10 ms): 1/200 s each.
pub const SUBSTEPS_PER_PERIOD: u32 = 2;
/// Friction of the fixed bodies and objects.
const FRICTION: f64 = 0.8;

/// The physics side of a dynamic world.
#[derive(Clone)]
pub(crate) struct DynamicBackend {
    physics: PhysicsWorld,
    /// The world as built, never stepped: resets start from a copy of it, because rapier keeps
    /// contact history across a teleport and a reset must not depend on earlier episodes.
    pristine: PhysicsWorld,
    robot_bodies: Vec<BodyId>,
    objects: Vec<BodyId>,
    /// Per arm: the gripper body (the holder of grasp joints) and the bodies a held object may
    /// touch without a contact (fingers, gripper, last link).
    grippers: [Option<BodyId>; 2],
    hand_bodies: [Vec<BodyId>; 2],
}

impl std::fmt::Debug for DynamicBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamicBackend").field("bodies", &self.robot_bodies.len()).finish_non_exhaustive()
    }
}

impl DynamicBackend {
    pub(crate) fn new(world: &World) -> Result<Self, crate::physics::PhysicsError> {
        let config = PhysicsConfig {
            substep_s: super::CONTROL_DT_S / f64::from(SUBSTEPS_PER_PERIOD),
            ..PhysicsConfig::default()
        };
        let mut physics = PhysicsWorld::new(config)?;
        for f in &world.scene.fixed {
            physics.add_fixed(&[(f.geometry(), f.pose)], FRICTION)?;
        }
        let mut robot_bodies = Vec::new();
        let mut grippers = [None, None];
        let mut hand_bodies: [Vec<BodyId>; 2] = [Vec::new(), Vec::new()];
        for (body, pose) in world.geometry.bodies().iter().zip(&world.body_poses) {
            let id = physics.add_kinematic(&body.shapes, *pose)?;
            robot_bodies.push(id);
            match body.part {
                RobotPart::Gripper(a) => {
                    grippers[a] = Some(id);
                    hand_bodies[a].push(id);
                }
                RobotPart::Finger(a, _) | RobotPart::ArmLink(a, 7) => hand_bodies[a].push(id),
                _ => {}
            }
        }
        let mut objects = Vec::new();
        for (spec, state) in world.scene.objects.iter().zip(&world.objects) {
            objects.push(physics.add_dynamic(&spec.parts, spec.mass_kg, state.pose, FRICTION)?);
        }
        Ok(DynamicBackend {
            pristine: physics.clone(),
            physics,
            robot_bodies,
            objects,
            grippers,
            hand_bodies,
        })
    }

    pub(crate) fn reset(&mut self, _robot: &RobotState, bodies: &[Pose<f64>], objects: &[ObjectState]) {
        self.physics = self.pristine.clone();
        for (&id, pose) in self.robot_bodies.iter().zip(bodies) {
            let _ = self.physics.teleport(id, *pose);
        }
        self.sync_objects(objects);
    }

    /// Puts the physics objects where the world's objects are (resets, training grants).
    pub(crate) fn sync_objects(&mut self, objects: &[ObjectState]) {
        for (&id, o) in self.objects.iter().zip(objects) {
            let _ = self.physics.teleport(id, o.pose);
        }
    }

    pub(crate) fn attach(&mut self, arm: usize, i: usize) {
        if let (Some(&object), Some(holder)) = (self.objects.get(i), self.grippers[arm]) {
            // Both hands' bodies: a box held by two grippers touches both.
            let others: Vec<BodyId> =
                self.hand_bodies.iter().flatten().copied().filter(|&b| b != holder).collect();
            let _ = self.physics.attach(object, holder, &others);
        }
    }

    pub(crate) fn detach(&mut self, arm: usize, i: usize) {
        if let (Some(&object), Some(holder)) = (self.objects.get(i), self.grippers[arm]) {
            self.physics.detach_from(object, holder);
        }
    }

    /// One control period: the base, the joint servos and the physics, substep by substep.
    pub(crate) fn period(&mut self, world: &mut World, dt: f64) {
        let h = dt / f64::from(SUBSTEPS_PER_PERIOD);
        let (kp, kd) = (SERVO_OMEGA_RAD_S * SERVO_OMEGA_RAD_S, 2.0 * SERVO_OMEGA_RAD_S);
        for substep in 0..SUBSTEPS_PER_PERIOD {
            // Time left until the command's target is due, s.
            let remaining = dt - f64::from(substep) * h;
            world.move_base(h);
            for arm in 0..2 {
                let model = &world.geometry.arms()[arm];
                let (lo, hi, vmax) = (model.lower_limits(), model.upper_limits(), model.speed_limits());
                for j in 0..ARM_DOF {
                    let target = world.command.arm_q_target[arm][j].clamp(lo[j], hi[j]);
                    let target = if target.is_finite() { target } else { world.robot.arm_q[arm][j] };
                    let feedforward = world.command.arm_qdot_feedforward[arm][j];
                    let feedforward =
                        if feedforward.is_finite() { feedforward.clamp(-vmax[j], vmax[j]) } else { 0.0 };
                    // The drive's interpolated setpoint: on the way to the target, arriving at
                    // the end of the period at the feed-forward speed (the target itself for a
                    // plain position command). Without it a command that moves the target
                    // along with the joint (q + q̇·dt) would only reach kp·dt/kd = 20 % of q̇.
                    let setpoint = target - feedforward * remaining;
                    let (q, v) = (world.robot.arm_q[arm][j], world.arm_qdot[arm][j]);
                    let accel = (kp * (setpoint - q) + kd * (feedforward - v))
                        .clamp(-SERVO_MAX_ACCEL_RAD_S2, SERVO_MAX_ACCEL_RAD_S2);
                    let v = (v + accel * h).clamp(-vmax[j], vmax[j]);
                    let q = q + v * h;
                    // A joint at its limit stops there.
                    let (q, v) = if q < lo[j] || q > hi[j] { (q.clamp(lo[j], hi[j]), 0.0) } else { (q, v) };
                    world.robot.arm_q[arm][j] = q;
                    world.arm_qdot[arm][j] = v;
                }
            }
            world.refresh_poses();
            for (&id, pose) in self.robot_bodies.iter().zip(&world.body_poses) {
                let _ = self.physics.set_kinematic_target(id, *pose);
            }
            self.physics.step();
        }
        for (state, &id) in world.objects.iter_mut().zip(&self.objects) {
            if let Some(p) = self.physics.pose(id) {
                state.pose = p;
            }
        }
    }
}

/// Builds the dynamic backend of `world`, `None` (kinematic behaviour) if the physics refused
/// the scene (a shape or pose it cannot take; the scene loader's checks make that a bug).
pub(crate) fn backend(world: &World) -> Option<DynamicBackend> {
    match DynamicBackend::new(world) {
        Ok(b) => Some(b),
        Err(e) => {
            eprintln!("dynamic world refused: {e:?}");
            None
        }
    }
}
