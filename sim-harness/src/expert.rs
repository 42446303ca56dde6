//! The scripted expert: no learning, analytic IK along straight Cartesian segments between
//! collision-free waypoints (above the object, down to its grasp point, close, up, over the
//! target, down, open, up). It proves every task can be done in our scenes and is the upper
//! reference for the learned policies.
//!
//! Each arm runs a small stage machine; a stage's goal is computed from the world when the
//! stage starts (where the object really is, how it sits in the gripper), so the same script
//! works in both fidelities. In the box task the base first drives to the box (a saturated
//! P-controller on the base pose, turned into wheel commands by the controller's wheel model).

use marc_controller::base::{SHIPPED_WHEELS, wheels_for};
use marc_controller::phase::Side;
use marc_controller::task::TaskId;
use marc_ik::path::interpolate_pose;
use marc_ik::{ARM_DOF, Pose, ToolFrame};
use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};

use crate::outcome::{EpisodeOutcome, Monitor};
use crate::scene::pose_xyz_yaw;
use crate::world::{CONTROL_DT_S, Command, World};

/// Free-space speed of the fingertips, m/s.
pub const TRAVEL_SPEED_M_S: f64 = 0.30;
/// Speed near objects (the last 10 cm), m/s.
pub const APPROACH_SPEED_M_S: f64 = 0.10;
/// Time given to a gripper to close or open, s (the fingers' 4 cm stroke at 0.1 m/s is 0.4 s).
pub const GRIP_TIME_S: f64 = 0.45;
/// Height of the via points above grasp and place poses, m.
pub const CLEARANCE_M: f64 = 0.12;
/// Where the box should be in the base frame before the arms reach for it, m.
pub const BOX_IN_BASE: [f64; 2] = [0.72, 0.0];

/// What an arm does in one stage.
#[derive(Clone, Copy, Debug)]
enum Action {
    /// Move the fingertip frame in a straight line to a world pose.
    Move { goal: Pose<f64>, speed: f64 },
    /// Set the gripper and wait.
    Grip { closed: bool, time_s: f64 },
    /// Hold still until a condition holds.
    Wait(Condition),
    /// Nothing left to do.
    Idle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Condition {
    /// Task 2: the plate lies on the beam and the left gripper has let go.
    PlatePlaced,
    /// Task 3: the left gripper holds the bolt at the hand-over point.
    LeftAtHandover,
    /// Task 3: the right gripper holds the bolt.
    RightHolds,
    /// Task 4: the base is at the box.
    BaseArrived,
    /// Task 4: both grippers hold the box.
    BothHold,
    /// Task 2: the left arm is done and parked.
    LeftParked,
}

#[derive(Clone, Copy, Debug)]
struct ArmRun {
    stage: usize,
    action: Action,
    /// The commanded fingertip pose (world) at the start of the current move.
    start: Pose<f64>,
    /// Progress along the current move, 0..1, or the time spent gripping, s.
    progress: f64,
    gripper_closed: bool,
    q_target: [f64; ARM_DOF],
    ik_failures: u32,
    /// The fingertip pose at the start (world): where the arm parks when done.
    home: Pose<f64>,
}

/// Step `step` (0-3) of setting a held object down at the fingertip pose `place`: over it at the
/// clearance height, down to 3 mm above it (where the gripper lets go), open, up 10 cm.
fn set_down(world: &World, arm: usize, step: usize, place: Option<Pose<f64>>) -> Action {
    match (step, place) {
        (0, Some(p)) => Action::Move { goal: raised(&p, CLEARANCE_M), speed: TRAVEL_SPEED_M_S },
        (1, Some(p)) => Action::Move { goal: raised(&p, 0.003), speed: APPROACH_SPEED_M_S },
        (2, _) => Action::Grip { closed: false, time_s: GRIP_TIME_S },
        (3, _) => {
            Action::Move { goal: raised(&world.tools().fingertips[arm], 0.10), speed: APPROACH_SPEED_M_S }
        }
        _ => Action::Idle,
    }
}

/// A gripper pointing straight down, its x axis at `yaw` (rad) about world z.
pub fn down(yaw: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// A gripper pointing horizontally along world `+y` (`sign` 1) or `−y` (`sign` −1), its x
/// axis along world x.
pub fn sideways(sign: f64) -> Rotation3<f64> {
    let z = Vector3::new(0.0, sign, 0.0);
    let x = Vector3::x();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

fn at(p: Vector3<f64>, r: Rotation3<f64>) -> Pose<f64> {
    Pose::from_parts(Translation3::from(p), r)
}

fn yaw_of(r: &Rotation3<f64>) -> f64 {
    let m = r.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

fn raised(p: &Pose<f64>, h: f64) -> Pose<f64> {
    Translation3::new(0.0, 0.0, h) * p
}

/// The scripted expert for one task.
#[derive(Clone, Debug)]
pub struct Expert {
    task: TaskId,
    arms: [ArmRun; 2],
    /// Task 3: how far ahead of the fingertip centre the bolt's centre is held, along the
    /// gripper axis (each gripper takes one end), m.
    handover_offset: f64,
}

impl Expert {
    /// An expert for `world`'s task, starting from its current state.
    pub fn new(world: &World) -> Self {
        let arm = |a: usize| ArmRun {
            stage: 0,
            action: Action::Idle,
            start: world.tools().fingertips[a],
            progress: 0.0,
            gripper_closed: false,
            q_target: world.robot().arm_q[a],
            ik_failures: 0,
            home: world.tools().fingertips[a],
        };
        let mut e = Expert { task: world.scene().task, arms: [arm(0), arm(1)], handover_offset: 0.025 };
        for a in 0..2 {
            e.arms[a].action = e.plan(world, a, 0);
        }
        e
    }

    /// IK failures so far (a goal the arm could not take; it held instead).
    pub fn ik_failures(&self) -> u32 {
        self.arms[0].ik_failures + self.arms[1].ik_failures
    }

    fn object_of(&self, world: &World, slot: usize) -> usize {
        world.scene().objects.iter().position(|o| o.slot == slot).unwrap_or(0)
    }

    /// The fingertip pose that puts held object `i` at `target` (world), given how arm `arm`
    /// holds it.
    fn tip_for_object_at(world: &World, arm: usize, i: usize, target: &Pose<f64>) -> Option<Pose<f64>> {
        let rel = world.objects().get(i)?.held[arm]?;
        Some(target * rel.inverse())
    }

    /// Arm `arm`'s action for stage `stage`, from the world as it is now.
    fn plan(&self, world: &World, arm: usize, stage: usize) -> Action {
        let spec = self.task.spec().arm(Side::from_index(arm));
        let rules = spec.rules;
        if rules.lifts_with_partner {
            self.plan_box(world, arm, stage)
        } else if rules.offers_to_partner || rules.receives_from_partner {
            self.plan_handover(world, arm, stage)
        } else {
            let wait = rules.places_after_partner.then_some(Condition::PlatePlaced);
            self.plan_pick_place(world, arm, stage, spec.object_slot, spec.target_slot, wait)
        }
    }

    /// Tasks 1-2 (and the pick of task 3): pick object `slot`, put it at target `target_slot`;
    /// `wait` is checked before the final descent.
    fn plan_pick_place(
        &self,
        world: &World,
        arm: usize,
        stage: usize,
        slot: usize,
        target_slot: usize,
        wait: Option<Condition>,
    ) -> Action {
        let i = self.object_of(world, slot);
        let object = world.objects()[i].pose;
        // Grasp from above with the fingers across the object's x axis (the plate's handle
        // runs along it; a bolt does not care).
        let yaw = yaw_of(&object.rotation);
        let grasp =
            at(object.translation.vector + Vector3::new(0.0, 0.0, 0.02 * self.is_bolt(world, i)), down(yaw));
        let target = world.target_position(target_slot).map(|p| p.coords).unwrap_or_default();
        let target_yaw = world.scene().target_in_slot(target_slot).map_or(0.0, |t| t.yaw);
        let place = Self::tip_for_object_at(world, arm, i, &pose_xyz_yaw(target.into(), target_yaw));
        // Without a wait the two waiting stages are skipped.
        let s = if wait.is_none() && stage >= 4 { stage + 2 } else { stage };
        match s {
            0 => Action::Move { goal: raised(&grasp, CLEARANCE_M), speed: TRAVEL_SPEED_M_S },
            1 => Action::Move { goal: grasp, speed: APPROACH_SPEED_M_S },
            2 => Action::Grip { closed: true, time_s: GRIP_TIME_S },
            3 => Action::Move {
                goal: raised(&world.tools().fingertips[arm], CLEARANCE_M),
                speed: APPROACH_SPEED_M_S,
            },
            // With a wait (task 2's bolt): stay above the own table until the plate lies on the
            // beam and the left arm has parked, since both targets are close together.
            4 => Action::Wait(Condition::PlatePlaced),
            5 => Action::Wait(Condition::LeftParked),
            6..=9 => set_down(world, arm, s - 6, place),
            10 => Action::Move { goal: self.arms[arm].home, speed: TRAVEL_SPEED_M_S },
            _ => Action::Idle,
        }
    }

    fn is_bolt(&self, world: &World, i: usize) -> f64 {
        match world.scene().objects.get(i).map(|o| o.parts.as_slice()) {
            Some([(crate::robot::Geometry::Cylinder { .. }, _)]) => 1.0,
            _ => 0.0,
        }
    }

    /// Task 3: the left arm picks the bolt (at its upper end), turns it towards the right arm
    /// at the hand-over point; the right arm takes the other end, the left lets go, the right
    /// installs it.
    fn plan_handover(&self, world: &World, arm: usize, stage: usize) -> Action {
        let i = self.object_of(world, 0);
        let bolt = world.objects()[i].pose;
        let handover = world.target_position(0).map(|p| p.coords).unwrap_or_default();
        let off = self.handover_offset;
        if arm == 0 {
            let grasp = at(bolt.translation.vector + Vector3::new(0.0, 0.0, off), down(0.0));
            // Pointing at the right arm (−y), the bolt's centre `off` ahead of the fingertips.
            let give = at(handover + Vector3::new(0.0, off, 0.0), sideways(-1.0));
            match stage {
                0 => Action::Move { goal: raised(&grasp, CLEARANCE_M), speed: TRAVEL_SPEED_M_S },
                1 => Action::Move { goal: grasp, speed: APPROACH_SPEED_M_S },
                2 => Action::Grip { closed: true, time_s: GRIP_TIME_S },
                3 => Action::Move {
                    goal: raised(&world.tools().fingertips[0], CLEARANCE_M),
                    speed: APPROACH_SPEED_M_S,
                },
                4 => Action::Move {
                    goal: at(give.translation.vector + Vector3::new(0.0, 0.08, 0.0), sideways(-1.0)),
                    speed: TRAVEL_SPEED_M_S,
                },
                5 => Action::Move { goal: give, speed: APPROACH_SPEED_M_S },
                6 => Action::Wait(Condition::RightHolds),
                7 => Action::Grip { closed: false, time_s: GRIP_TIME_S },
                8 => {
                    let tip = world.tools().fingertips[0];
                    Action::Move {
                        goal: at(tip.translation.vector + Vector3::new(0.0, 0.10, 0.05), tip.rotation),
                        speed: APPROACH_SPEED_M_S,
                    }
                }
                _ => Action::Idle,
            }
        } else {
            // The bolt's other end, pointing at the left arm (+y).
            let take = at(handover - Vector3::new(0.0, off, 0.0), sideways(1.0));
            let target = world.target_position(1).map(|p| p.coords).unwrap_or_default();
            // The right gripper holds the bolt by the end that stood on the table, so the
            // bolt goes in the other way up (a bolt here is a symmetric cylinder).
            let flipped = Pose::from_parts(
                Translation3::from(target),
                Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            );
            let place = Self::tip_for_object_at(world, 1, i, &flipped);
            match stage {
                0 => Action::Move {
                    goal: at(take.translation.vector - Vector3::new(0.0, 0.10, 0.0), sideways(1.0)),
                    speed: TRAVEL_SPEED_M_S,
                },
                1 => Action::Wait(Condition::LeftAtHandover),
                2 => Action::Move { goal: take, speed: APPROACH_SPEED_M_S },
                3 => Action::Grip { closed: true, time_s: GRIP_TIME_S },
                // Wait for the left gripper to open, then back out along −y.
                4 => Action::Grip { closed: true, time_s: GRIP_TIME_S + 0.1 },
                5 => {
                    let tip = world.tools().fingertips[1];
                    Action::Move {
                        goal: at(tip.translation.vector - Vector3::new(0.0, 0.08, 0.0), tip.rotation),
                        speed: APPROACH_SPEED_M_S,
                    }
                }
                6..=9 => set_down(world, 1, stage - 6, place),
                _ => Action::Idle,
            }
        }
    }

    /// Task 4: wait for the base, reach the handle's tag from above, close, wait for the other
    /// arm, lift 0.10 m.
    fn plan_box(&self, world: &World, arm: usize, stage: usize) -> Action {
        let tag = world.target_position(arm).map(|p| p.coords).unwrap_or_default();
        let base_yaw = world.robot().base[2];
        let grasp = at(tag + Vector3::new(0.0, 0.0, 0.005), down(base_yaw));
        match stage {
            0 => Action::Wait(Condition::BaseArrived),
            1 => Action::Move { goal: raised(&grasp, 0.10), speed: TRAVEL_SPEED_M_S },
            2 => Action::Move { goal: grasp, speed: APPROACH_SPEED_M_S },
            3 => Action::Grip { closed: true, time_s: GRIP_TIME_S },
            4 => Action::Wait(Condition::BothHold),
            5 => {
                Action::Move { goal: raised(&world.tools().fingertips[arm], 0.10), speed: APPROACH_SPEED_M_S }
            }
            _ => Action::Idle,
        }
    }

    fn holds(&self, world: &World, condition: Condition) -> bool {
        match condition {
            Condition::PlatePlaced => {
                let plate = world.scene().objects.iter().position(|o| o.slot == 0).unwrap_or(0);
                world.held_by(0).is_none()
                    && world.objects()[plate].pose.translation.vector.z < 0.65
                    && world.target_position(0).is_some_and(|t| {
                        (world.objects()[plate].pose.translation.vector - t.coords).norm() < 0.03
                    })
            }
            Condition::LeftAtHandover => {
                let bolt = world.scene().objects.iter().position(|o| o.slot == 0).unwrap_or(0);
                world.held_by(0) == Some(bolt)
                    && world.target_position(0).is_some_and(|t| {
                        (world.objects()[bolt].pose.translation.vector - t.coords).norm() < 0.01
                    })
            }
            Condition::RightHolds => world.held_by(1).is_some(),
            Condition::BaseArrived => base_error(world).0 < 0.01 && base_error(world).1.abs() < 0.02,
            Condition::BothHold => world.held_by(0).is_some() && world.held_by(1).is_some(),
            Condition::LeftParked => matches!(self.arms[0].action, Action::Idle),
        }
    }

    /// One control period: advances each arm's stage machine and returns the command.
    pub fn control(&mut self, world: &World) -> Command {
        let mut command = *world.command();
        let base = world.base_pose();
        let to_base = base.inverse();
        for a in 0..2 {
            // Finish stages that are done (a few per period at most: waits that already hold).
            for _ in 0..4 {
                let run = self.arms[a];
                let done = match run.action {
                    Action::Move { .. } => run.progress >= 1.0,
                    Action::Grip { time_s, .. } => run.progress >= time_s,
                    Action::Wait(c) => self.holds(world, c),
                    Action::Idle => false,
                };
                if !done {
                    break;
                }
                let next = self.plan(world, a, run.stage + 1);
                let start = world.base_pose() * self.commanded_tip(world, a);
                let r = &mut self.arms[a];
                r.stage += 1;
                r.action = next;
                r.progress = 0.0;
                r.start = start;
            }
            let r = &mut self.arms[a];
            match r.action {
                Action::Move { goal, speed } => {
                    let length = (goal.translation.vector - r.start.translation.vector).norm();
                    let turn = rotation_angle(&(r.start.rotation.inverse() * goal.rotation));
                    // Turning at most 1 rad/s keeps the wrist within its speed limits.
                    let duration = (length / speed).max(turn / 1.0).max(CONTROL_DT_S);
                    r.progress = (r.progress + CONTROL_DT_S / duration).min(1.0);
                    let pose_world = interpolate_pose(&r.start, &goal, r.progress);
                    let pose = to_base * pose_world;
                    let model = &world.geometry().arms()[a];
                    match model.solve_nearest(&pose, ToolFrame::Fingertips, &r.q_target) {
                        Ok(sol) if sol.within_limits => r.q_target = sol.q,
                        _ => r.ik_failures += 1,
                    }
                }
                Action::Grip { closed, .. } => {
                    r.gripper_closed = closed;
                    r.progress += CONTROL_DT_S;
                }
                Action::Wait(_) | Action::Idle => {}
            }
            command.arm_q_target[a] = r.q_target;
            command.gripper_closed[a] = r.gripper_closed;
        }
        command.wheels = [0.0; 8];
        if self.task.spec().base_drives() {
            command.wheels = drive_to_box(world);
        }
        command
    }

    /// The fingertip pose of the commanded joint targets, base frame.
    fn commanded_tip(&self, world: &World, a: usize) -> Pose<f64> {
        world.geometry().arms()[a].forward(&self.arms[a].q_target, ToolFrame::Fingertips)
    }

    /// Runs a whole episode from the world's current state, at most `max_s` simulated
    /// seconds, and says how it went.
    pub fn run(world: &mut World, max_s: f64) -> (EpisodeOutcome, Expert) {
        let mut expert = Expert::new(world);
        let mut monitor = Monitor::new(world);
        let periods = (max_s / CONTROL_DT_S).ceil() as u32;
        for _ in 0..periods {
            let command = expert.control(world);
            world.set_command(command);
            world.advance(CONTROL_DT_S);
            monitor.observe(world);
            if monitor.finished(world) {
                break;
            }
        }
        (monitor.outcome(world), expert)
    }
}

fn rotation_angle(r: &Rotation3<f64>) -> f64 {
    ((r.matrix().trace() - 1.0) * 0.5).clamp(-1.0, 1.0).acos()
}

/// Distance (m) and yaw error (rad) of the base from where it should be to reach the box.
fn base_error(world: &World) -> (f64, f64) {
    let Some(goal) = base_goal(world) else { return (0.0, 0.0) };
    let [x, y, yaw] = world.robot().base;
    (((goal[0] - x).powi(2) + (goal[1] - y).powi(2)).sqrt(), goal[2] - yaw)
}

/// Where the base should stand so the box is at [`BOX_IN_BASE`] in the base frame, the base
/// turned as the box is (its handles then to the left and right; the scene draws the box at
/// any yaw and names the handles by side, so the turn is at most a quarter).
fn base_goal(world: &World) -> Option<[f64; 3]> {
    base_goal_back(world, 0.0)
}

/// [`base_goal`] moved `back` m further from the box along its axis.
fn base_goal_back(world: &World, back: f64) -> Option<[f64; 3]> {
    let i = world.scene().objects.iter().position(|o| o.slot == 0)?;
    let pose = world.objects().get(i)?.pose;
    let p = pose.translation.vector;
    let yaw = yaw_of(&pose.rotation);
    let (s, c) = yaw.sin_cos();
    let [bx, by] = BOX_IN_BASE;
    let bx = bx + back;
    Some([p.x - (c * bx - s * by), p.y - (s * bx + c * by), yaw])
}

/// How far back from its goal the base first goes while it still turns, m: driving straight at
/// a box turned far from the robot, the turning base's corner met the box and pushed it away
/// (measured: 11 of 100 dynamic seeds, all with the box turned more than 1.1 rad).
const BOX_STANDOFF_M: f64 = 0.6;
/// The base turns towards the box's axis at the standoff until within this, rad.
const BOX_ALIGNED_RAD: f64 = 0.05;

/// The wheel command that drives the base towards [`base_goal`]: a P-controller on the pose
/// error (gain 2/s), saturated at 0.45 m/s, stopped once within 5 mm.
fn drive_to_box(world: &World) -> [f64; 8] {
    let Some(aligned) = base_goal(world) else { return [0.0; 8] };
    let turning = (aligned[2] - world.robot().base[2]).abs() > BOX_ALIGNED_RAD;
    let Some(goal) = (if turning { base_goal_back(world, BOX_STANDOFF_M) } else { Some(aligned) }) else {
        return [0.0; 8];
    };
    let [x, y, yaw] = world.robot().base;
    let (ex, ey) = (goal[0] - x, goal[1] - y);
    let (s, c) = yaw.sin_cos();
    // Error in the base frame.
    let (bx, by) = (c * ex + s * ey, -s * ex + c * ey);
    let gain = 2.0;
    let (mut vx, mut vy) = (gain * bx, gain * by);
    let speed = (vx * vx + vy * vy).sqrt();
    if speed > 0.45 {
        vx *= 0.45 / speed;
        vy *= 0.45 / speed;
    }
    if (bx * bx + by * by).sqrt() < 0.005 {
        vx = 0.0;
        vy = 0.0;
    }
    let omega = (gain * (goal[2] - yaw)).clamp(-0.5, 0.5);
    let steer = world.robot().steer.map(|v| v as f32);
    wheels_for(&SHIPPED_WHEELS, &[vx as f32, vy as f32, omega as f32], &steer).map(f64::from)
}
