//! The four tasks as multi-agent environments for training (paper section 4):
//! [`TaskEnv::reset`] gives each agent its observation, [`TaskEnv::step`] applies one decision
//! step (0.1 s) of all agents' actions and returns observations, per-agent rewards (Eq. 6-11,
//! [`rewards`]), done flags and what happened ([`StepInfo`]).
//!
//! As in the paper's training, the analytic IK is not run: when an arm meets the hand-over
//! condition (the controller's [`ready_for_ik`]: within 0.10 m and aligned) its grasp is granted
//! at once, and when it brings a held object within 0.10 m of its target the placement is
//! granted. Observations are built by the controller's own builder from f32 data in the base
//! frame, with the controller's f32 arm models, so training sees the bytes deployment sees.
//!
//! Agents are in the task's bundle order ([`TaskId::agents`]): left, right; or wheels, left,
//! right. Actions are physical: an arm's joint increments (rad per decision step, clipped to
//! the joint speed limits), the wheels' steer angles (rad) and wheel speeds (rad/s).

pub mod rewards;
pub mod safety;

use std::sync::Arc;

use marc_controller::RobotArms;
use marc_controller::bundle::PhaseParams;
use marc_controller::phase::Side;
use marc_controller::task::bolt_handover::receive_rotation;
use marc_controller::task::observation::{
    LastActions, ObservationInputs, PoseObs, build_observation, quaternion_of,
};
use marc_controller::task::predicates::{bar_grasp_rotation, ready_for_ik, yaw_of};
use marc_controller::task::spec::{ArmSpec, GraspStyle};
use marc_controller::task::{AgentRole, MAX_AGENTS, OBS_DIM, TaskId, WHEEL_ACTION_DIM};
use marc_ik::{ARM_DOF, Pose, ToolFrame};
use nalgebra::{Matrix3, Point3, Vector3};

use crate::world::{Command, Contacts, Fidelity, RobotGeometry, World};
use rewards::{ArmTerms, BoxTerms, SixthTerm, TaskRewards};

/// One decision step, s (the paper's 25 substeps of 1/240 s).
pub const DECISION_DT_S: f64 = 0.1;
/// The plate's placement needs its yaw within this of the target's, rad.
pub const PLATE_YAW_TOLERANCE_RAD: f64 = 0.15;

/// Observations of all agents (only the first `agents` rows are meaningful).
pub type Observations = [[f32; OBS_DIM]; MAX_AGENTS];

/// What happened in a step, and so far in the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Each arm holds or has held its object (tasks 1-3; task 3's right: it received the bolt).
    pub picked: [bool; 2],
    /// Each arm's placement is done (task 3's left: the hand-over is done).
    pub placed: [bool; 2],
    /// Task 3: the bolt went from the left gripper to the right one.
    pub handed_over: bool,
    /// Task 4: both grippers reached their handles (the lift condition).
    pub lifted: bool,
    /// Self-collision pairs touching at the end of this step.
    pub self_collisions: u32,
    /// Arms touching an object they do not hold or a fixed body at the end of this step.
    pub object_collisions: [bool; 2],
    /// The base touched the box or a fixed body (task 4).
    pub base_collision: bool,
    /// Decision steps done in the episode.
    pub steps: u32,
}

/// The result of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Each agent's next observation.
    pub observations: Observations,
    /// Each agent's reward.
    pub rewards: [f32; MAX_AGENTS],
    /// Each agent's part is over (its job is done, or the episode ended).
    pub done: [bool; MAX_AGENTS],
    /// The episode is over (all done, or the step limit).
    pub episode_done: bool,
    /// What happened.
    pub info: StepInfo,
}

/// A task environment.
#[derive(Clone, Debug)]
pub struct TaskEnv {
    task: TaskId,
    world: World,
    arms32: Arc<RobotArms<f32>>,
    params: PhaseParams,
    info: StepInfo,
    last: LastActions,
    agent_done: [bool; MAX_AGENTS],
    max_steps: u32,
    /// The controller's safety filter between the actions and the world, if switched on.
    safety: Option<safety::TrainingFilter>,
}

/// The object (index into the scene's objects) in observation slot `slot`.
fn object_of_slot(world: &World, slot: usize) -> Option<usize> {
    world.scene().objects.iter().position(|o| o.slot == slot)
}

/// Rotation angle of `r`, rad in [0, π].
fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0).acos()
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 1e-12 { v / n } else { Vector3::zeros() }
}

fn p3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

impl TaskEnv {
    /// A new environment for `world`'s task (the episode length is the paper's).
    pub fn new(world: World) -> Result<Self, crate::Error> {
        let task = world.scene().task;
        let arms32 = Arc::new(RobotArms::shipped().map_err(crate::Error::ArmModel)?);
        Ok(TaskEnv {
            task,
            world,
            arms32,
            params: PhaseParams::DEFAULT,
            info: StepInfo::default(),
            last: LastActions::default(),
            agent_done: [false; MAX_AGENTS],
            max_steps: task.episode_steps(),
            safety: None,
        })
    }

    /// Loads the shipped robot and the task's shipped scene.
    pub fn shipped(task: TaskId, fidelity: Fidelity) -> Result<Self, crate::Error> {
        TaskEnv::with_scene(crate::scene::load_shipped(task)?, fidelity)
    }

    /// The shipped robot in `scene` (a variant, say: `assets/scenes/variants/`).
    pub fn with_scene(scene: crate::scene::SceneSpec, fidelity: Fidelity) -> Result<Self, crate::Error> {
        let robot = crate::robot::load_shipped()?;
        let geometry = Arc::new(RobotGeometry::from_description(&robot)?);
        TaskEnv::new(World::new(Arc::new(scene), geometry, fidelity))
    }

    /// Puts the controller's safety filter between the actions and the world (every 10 ms
    /// control period, as deployed), or takes it out. Returns whether it is on.
    pub fn set_safety_filter(&mut self, on: bool) -> bool {
        self.safety = if on { safety::TrainingFilter::new(self.world.scene()) } else { None };
        self.safety.is_some()
    }

    /// The task.
    pub fn task(&self) -> TaskId {
        self.task
    }
    /// Number of agents.
    pub fn agents(&self) -> usize {
        self.task.agents().len()
    }
    /// The world (for pictures and checks).
    pub fn world(&self) -> &World {
        &self.world
    }
    /// Decision steps per episode.
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }
    /// Sets the decision steps per episode (at least 1), from the next reset on.
    pub fn set_max_steps(&mut self, steps: u32) {
        self.max_steps = steps.max(1);
    }
    /// Episode facts so far.
    pub fn info(&self) -> &StepInfo {
        &self.info
    }

    /// Starts an episode with the objects randomised from `seed`.
    pub fn reset(&mut self, seed: u64) -> Observations {
        self.world.reset(seed);
        if let Some(f) = self.safety.as_mut() {
            f.reset();
        }
        self.info = StepInfo::default();
        self.last = LastActions::default();
        self.agent_done = [false; MAX_AGENTS];
        self.observations()
    }

    /// The arm index (0 left, 1 right) of agent `k`, or `None` for the wheels.
    fn arm_of_agent(&self, k: usize) -> Option<usize> {
        match self.task.agents().get(k) {
            Some(AgentRole::LeftArm) => Some(0),
            Some(AgentRole::RightArm) => Some(1),
            _ => None,
        }
    }

    fn agent_of_arm(&self, arm: usize) -> usize {
        let role = if arm == 0 { AgentRole::LeftArm } else { AgentRole::RightArm };
        self.task.agents().iter().position(|r| *r == role).unwrap_or(arm)
    }

    /// The observation inputs in the base frame, f32, as a sensor frame would carry them.
    pub fn observation_inputs(&self) -> ObservationInputs {
        let w = &self.world;
        let to_base = w.base_pose().inverse();
        let arm_q = w.robot().arm_q.map(|q| q.map(|v| v as f32));
        let models = [&self.arms32.left, &self.arms32.right];
        let grippers = [0, 1].map(|a| {
            let t = models[a].forward(&arm_q[a], ToolFrame::Fingertips);
            let v = t.translation.vector;
            PoseObs { position: [v.x, v.y, v.z], rotation: quaternion_of(t.rotation.matrix()) }
        });
        let objects = [0, 1].map(|slot| match object_of_slot(w, slot) {
            Some(i) => {
                let p = to_base * w.objects()[i].pose;
                let r = p.rotation.matrix().map(|x| x as f32);
                PoseObs { position: p3(&p.translation.vector), rotation: quaternion_of(&r) }
            }
            None => PoseObs::default(),
        });
        let targets = [0, 1].map(|slot| match w.target_position(slot) {
            Some(p) => p3(&(to_base * p).coords),
            None => [0.0; 3],
        });
        let mut wheels = [0.0f32; WHEEL_ACTION_DIM];
        for k in 0..4 {
            wheels[k] = w.robot().steer[k] as f32;
            wheels[4 + k] = w.robot().wheel_speed[k] as f32;
        }
        let holding = [0, 1].map(|a| w.held_by(a).is_some());
        ObservationInputs { arm_q, wheels, grippers, objects, targets, actions: self.last, holding }
    }

    /// Every agent's observation now.
    pub fn observations(&self) -> Observations {
        let inputs = self.observation_inputs();
        let mut out = [[0.0f32; OBS_DIM]; MAX_AGENTS];
        for (o, role) in out.iter_mut().zip(self.task.agents()) {
            *o = build_observation(*role, &inputs);
        }
        out
    }

    /// Arm `arm`'s part in the task (the controller's task spec).
    fn arm_spec(&self, arm: usize) -> &'static ArmSpec {
        self.task.spec().arm(Side::from_index(arm))
    }

    /// The object (index into the world's objects) arm `arm` works on.
    fn own_object(&self, arm: usize) -> Option<usize> {
        object_of_slot(&self.world, self.arm_spec(arm).object_slot)
    }

    /// Where arm `arm` takes its object (task 3's giver: the hand-over point), world, m.
    fn own_target(&self, arm: usize) -> Point3<f64> {
        self.target_point(self.arm_spec(arm).target_slot)
    }

    fn target_point(&self, slot: usize) -> Point3<f64> {
        self.world.target_position(slot).unwrap_or(Point3::origin())
    }

    /// Applies one decision step of `actions` (one slice per agent, bundle order; missing
    /// or short slices count as zeros, non-finite entries as zero).
    pub fn step(&mut self, actions: &[&[f32]]) -> StepOutcome {
        let mut command = *self.world.command();
        let mut last = self.last;
        let giver_holds = self.hand_over_hold();
        for k in 0..self.agents() {
            // The giver in the hand-over hold is still, as if its part were done.
            let still = self.agent_done[k] || (giver_holds.is_some() && self.arm_of_agent(k) == giver_holds);
            let a = actions.get(k).copied().unwrap_or(&[]);
            let value = |j: usize| a.get(j).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
            match self.arm_of_agent(k) {
                Some(arm) if !still => {
                    let vmax = *self.world.geometry().arms()[arm].speed_limits();
                    let mut inc = [0.0f32; ARM_DOF];
                    for j in 0..ARM_DOF {
                        let limit = (vmax[j] * DECISION_DT_S) as f32;
                        inc[j] = value(j).clamp(-limit, limit);
                        command.arm_q_target[arm][j] = self.world.robot().arm_q[arm][j] + inc[j] as f64;
                    }
                    if arm == 0 { last.left = inc } else { last.right = inc }
                }
                Some(arm) => {
                    command.arm_q_target[arm] = self.world.robot().arm_q[arm];
                    if arm == 0 { last.left = [0.0; ARM_DOF] } else { last.right = [0.0; ARM_DOF] }
                }
                None => {
                    let mut wheels = [0.0f32; WHEEL_ACTION_DIM];
                    if !self.agent_done[k] {
                        for (j, w) in wheels.iter_mut().enumerate() {
                            *w = value(j);
                        }
                    }
                    command.wheels = wheels.map(f64::from);
                    last.wheels = wheels;
                }
            }
        }
        for arm in 0..2 {
            command.gripper_closed[arm] = self.world.held_by(arm).is_some();
        }
        self.last = last;
        let box_before = self.own_object(0).map(|i| self.world.objects()[i].pose.translation.vector);
        match self.safety.as_mut() {
            None => {
                self.world.set_command(command);
                self.world.advance(DECISION_DT_S);
            }
            Some(filter) => {
                // The decision step's increment as a constant velocity proposal, filtered
                // every control period.
                let periods = (DECISION_DT_S / crate::world::CONTROL_DT_S).round() as u32;
                let q0 = self.world.robot().arm_q;
                let mut qdot_ref = [[0.0f32; ARM_DOF]; 2];
                for arm in 0..2 {
                    for j in 0..ARM_DOF {
                        qdot_ref[arm][j] =
                            ((command.arm_q_target[arm][j] - q0[arm][j]) / DECISION_DT_S) as f32;
                    }
                }
                let holding = [0, 1].map(|a| self.world.held_by(a).is_some());
                for _ in 0..periods {
                    let q = self.world.robot().arm_q;
                    let qdot = filter.filter(&q, &qdot_ref, holding);
                    let mut c = command;
                    for arm in 0..2 {
                        for j in 0..ARM_DOF {
                            c.arm_q_target[arm][j] =
                                q[arm][j] + f64::from(qdot[arm][j]) * crate::world::CONTROL_DT_S;
                            c.arm_qdot_feedforward[arm][j] = f64::from(qdot[arm][j]);
                        }
                    }
                    self.world.set_command(c);
                    self.world.advance(crate::world::CONTROL_DT_S);
                }
            }
        }
        self.info.steps += 1;

        let contacts = self.world.contacts();
        self.info.self_collisions = contacts.self_pairs;
        self.info.object_collisions = contacts.arm_object;
        self.info.base_collision = contacts.base_object;
        let rewards = match TaskRewards::of(self.task) {
            TaskRewards::Box => self.box_rewards(box_before, &contacts),
            TaskRewards::Arms { equations, alignment_as_penalty, sixth } => {
                self.arm_rewards(&contacts, equations, alignment_as_penalty, sixth)
            }
        };
        let out_of_time = self.info.steps >= self.max_steps;
        let n = self.agents();
        let episode_done = out_of_time || self.agent_done.iter().take(n).all(|d| *d);
        let mut done = self.agent_done;
        if episode_done {
            done = [true; MAX_AGENTS];
        }
        StepOutcome { observations: self.observations(), rewards, done, episode_done, info: self.info }
    }

    /// The hand-over hold (task 3): the giver's gripper holds the object within the hand-over
    /// distance of the hand-over point, where the controller's HandOver phase holds that arm
    /// still until the other one has the object; training holds it still there too (its
    /// actions are ignored), so the taker learns to take the object from a gripper that waits,
    /// as deployed. The giver's arm index, or `None`.
    pub fn hand_over_hold(&self) -> Option<usize> {
        let giver = self.task.spec().exchange?.giver.index();
        let holds = self.own_object(giver).is_some_and(|i| self.world.held_by(giver) == Some(i));
        let tip = self.world.tools().fingertips[giver].translation.vector;
        let near = (tip - self.own_target(giver).coords).norm() < f64::from(self.params.handover_distance_m);
        (holds && near).then_some(giver)
    }

    /// The grasp is granted when the arm is ready for IK on its grasp point.
    fn try_grasp(&mut self, arm: usize, object: usize) -> bool {
        let w = &self.world;
        let tip = w.tools().fingertips[arm].translation.vector;
        let palm = w.tools().palms[arm].translation.vector;
        let grasp = self.grasp_point(arm);
        let ok = ready_for_ik(
            &p3(&palm),
            &p3(&tip),
            &p3(&grasp),
            self.params.handover_distance_m,
            self.params.alignment_tolerance_m,
        );
        let ok = ok && self.grasp_reachable(arm, grasp);
        if ok {
            // Held where the controller's grasp point is (task 3: by one half of the bolt).
            let ahead = self.arm_spec(arm).held_centre_ahead_m();
            self.world.grant_grasp(arm, object, f64::from(ahead));
        }
        ok
    }

    /// Where arm `arm`'s gripper closes on its object (world frame, m): the controller's grasp
    /// point ([`marc_controller::task::spec::GraspPoint::locate`]) from the f32 base-frame data a sensor frame carries.
    fn grasp_point(&self, arm: usize) -> Vector3<f64> {
        let inputs = self.observation_inputs();
        let objects = inputs.objects.map(|o| (o.position, o.rotation));
        let partner_tip = inputs.grippers[1 - arm].position;
        let point = self.arm_spec(arm).grasp_point.locate(&objects, &inputs.targets, partner_tip);
        let base = self.world.base_pose();
        (base * Point3::from(Vector3::from(point.map(f64::from)))).coords
    }

    /// The controller's grasp line of arm `arm` can end at `point` (world frame, m) within the
    /// joint limits, with the gripper turned as the arm's grasp style turns it: straight down
    /// across the bar of its object (the plate's handle, the box's bars), rolled about its axis
    /// to close across the bolt (task 3's receive), or keeping its rotation (a bolt). An
    /// instant grant must not promise what the IK phase cannot do: measured, box-transport
    /// policies trained without this check stretched both arms to 10 cm short of handles out
    /// of their reach, and with the controller in the loop every grasp line failed its IK.
    fn grasp_reachable(&self, arm: usize, point: Vector3<f64>) -> bool {
        let w = &self.world;
        let spec = self.arm_spec(arm);
        let to_base = w.base_pose().inverse();
        let tip = to_base * w.tools().fingertips[arm];
        let object = self.own_object(arm).and_then(|i| w.objects().get(i));
        let rotation = match (spec.grasp, object) {
            (GraspStyle::AcrossBar, Some(o)) => {
                let r = (to_base * o.pose).rotation;
                let bar_yaw = yaw_of(quaternion_of(&r.matrix().cast::<f32>()));
                let x = tip.rotation.matrix().column(0);
                bar_grasp_rotation(bar_yaw, x.y.atan2(x.x) as f32).cast::<f64>()
            }
            // The controller's receive line rolls the gripper about its axis so that the
            // fingers close across the bolt.
            (_, Some(o)) if spec.rules.receives_from_partner => {
                let bolt = (to_base * o.pose).rotation.matrix().cast::<f32>();
                let r = receive_rotation(&tip.rotation.matrix().cast::<f32>(), quaternion_of(&bolt));
                nalgebra::Rotation3::from_matrix_unchecked(r.cast::<f64>())
            }
            _ => tip.rotation,
        };
        let goal = Pose::from_parts((to_base * Point3::from(point)).into(), rotation);
        w.geometry().arms()[arm]
            .solve_nearest(&goal, ToolFrame::Fingertips, &w.robot().arm_q[arm])
            .is_ok_and(|s| s.within_limits)
    }

    fn arm_rewards(
        &mut self,
        c: &Contacts,
        equations: [fn(&ArmTerms) -> f64; 2],
        alignment_as_penalty: bool,
        sixth: [SixthTerm; 2],
    ) -> [f32; MAX_AGENTS] {
        let tips = self.world.tools().fingertips.map(|t| t.translation.vector);
        let palms = self.world.tools().palms.map(|t| t.translation.vector);
        let mut terms = [ArmTerms::default(); 2];
        for ((t, &hit), &held_hit) in terms.iter_mut().zip(&c.arm_object).zip(&c.held_object) {
            t.self_collision = c.self_collision();
            // c_o: the arm, or the object it carries, touches what it should not.
            t.object_collision = hit || held_hit;
        }
        // Grants first (this step's r_O and r_T), then the distances of the new state.
        for arm in 0..2 {
            if self.agent_done[self.agent_of_arm(arm)] {
                continue;
            }
            let Some(object) = self.own_object(arm) else { continue };
            let rules = self.arm_spec(arm).rules;
            let partner = 1 - arm;
            if self.world.held_by(arm) != Some(object) {
                if rules.receives_from_partner {
                    // The arm takes the object from the other gripper.
                    if self.world.held_by(partner) == Some(object) && self.try_grasp(arm, object) {
                        self.world.release(partner, object);
                        self.info.picked[arm] = true;
                        self.info.handed_over = true;
                        self.info.placed[partner] = true;
                        terms[arm].picked_now = true;
                        terms[partner].placed_now = true;
                        let giver = self.agent_of_arm(partner);
                        self.agent_done[giver] = true;
                    }
                } else {
                    // The giver picks its object once (then its part is the hand-over).
                    let may_pick = !(rules.offers_to_partner && self.info.picked[arm]);
                    if may_pick && self.try_grasp(arm, object) {
                        self.info.picked[arm] = true;
                        terms[arm].picked_now = true;
                    }
                }
            } else if !rules.offers_to_partner {
                let target = self.own_target(arm);
                let pos = self.world.objects()[object].pose.translation.vector;
                let near = (pos - target.coords).norm() < f64::from(self.params.handover_distance_m);
                let yaw_ok =
                    !self.arm_spec(arm).places_at_set_yaw() || self.yaw_error(arm) < PLATE_YAW_TOLERANCE_RAD;
                // Task 2's bolt goes into the plate's hole: the plate must be there first (the
                // task spec's rule, which the controller's phase machine follows too).
                let order_ok = !rules.places_after_partner || self.info.placed[partner];
                if near && yaw_ok && order_ok {
                    let slot = self.arm_spec(arm).target_slot;
                    let yaw = self.world.scene().target_in_slot(slot).map_or(0.0, |t| t.yaw);
                    self.world.grant_place(object, crate::scene::pose_xyz_yaw(target.coords.into(), yaw));
                    self.info.placed[arm] = true;
                    terms[arm].placed_now = true;
                    let agent = self.agent_of_arm(arm);
                    self.agent_done[agent] = true;
                }
            }
        }
        let exchange = self.task.spec().exchange;
        for arm in 0..2 {
            let Some(object) = self.own_object(arm) else { continue };
            let holds = self.world.held_by(arm) == Some(object);
            let obj = self.world.objects()[object].pose.translation.vector;
            if self.agent_done[self.agent_of_arm(arm)] {
                continue;
            }
            let rules = self.arm_spec(arm).rules;
            let partner = 1 - arm;
            let t = &mut terms[arm];
            if !holds {
                // The taker: before the receipt it goes for its half of the object in the
                // giver's gripper, and while the object is not there yet for the hand-over
                // point, where the giver brings it (see `rewards`).
                let goal = if rules.receives_from_partner && self.world.held_by(partner) != Some(object) {
                    self.own_target(partner).coords
                } else if exchange.is_some() {
                    self.grasp_point(arm)
                } else {
                    obj
                };
                t.d_object = (tips[arm] - goal).norm();
                t.alignment = unit(goal - tips[arm]).dot(&unit(tips[arm] - palms[arm]));
                if alignment_as_penalty {
                    // As a bonus it paid more for hovering aligned just out of the grant than
                    // for doing the task (measured with `tests/reward_ranking.rs`'s scripted
                    // agents; task 2: returns 1.01 / 1.72 hovering against 0.42 / −0.27 for the
                    // whole task; see `rewards`).
                    t.alignment -= 1.0;
                }
            } else {
                t.d_target = if rules.offers_to_partner {
                    // The giver's target is the hand-over point (the controller's HandOver
                    // starts within the hand-over distance of it).
                    (tips[arm] - self.own_target(arm).coords).norm()
                } else {
                    (obj - self.own_target(arm).coords).norm()
                };
            }
            t.sixth = match sixth[arm] {
                SixthTerm::Zero => 0.0,
                SixthTerm::HeightToObject if !holds => (tips[arm].z - obj.z).abs(),
                SixthTerm::HeightToObject => 0.0,
                SixthTerm::YawToTarget => self.yaw_error(arm),
                // Counted while it matters, the hand-over's approach: the giver carrying the
                // object, the taker coming for it. Counted always, it paid the left arm more
                // (0.1 per step) for facing the right gripper than picking the bolt ever did
                // (measured: 2 M steps, left pick-up 16 % falling to 0). As a penalty, cos − 1
                // (see `rewards`): as the paper's bonus it paid both arms more for holding the
                // bolt out and hovering than for the hand-over.
                SixthTerm::GrippersFacing if holds == rules.offers_to_partner => {
                    let giver = exchange.map_or(0, |e| e.giver.index());
                    let taker = 1 - giver;
                    unit(tips[giver] - palms[giver]).dot(&unit(palms[taker] - tips[taker])) - 1.0
                }
                SixthTerm::GrippersFacing => 0.0,
            };
        }
        let mut out = [0.0f32; MAX_AGENTS];
        for (arm, t) in terms.iter().enumerate() {
            out[self.agent_of_arm(arm)] = equations[arm](t) as f32;
        }
        out
    }

    /// The yaw error of arm `arm`'s object from its target's yaw, rad (task 2's plate).
    fn yaw_error(&self, arm: usize) -> f64 {
        let Some(i) = self.own_object(arm) else { return 0.0 };
        let slot = self.arm_spec(arm).target_slot;
        let yaw = self.world.scene().target_in_slot(slot).map_or(0.0, |t| t.yaw);
        let target = crate::scene::pose_xyz_yaw([0.0; 3], yaw);
        rotation_angle(&(target.rotation.inverse() * self.world.objects()[i].pose.rotation).into_inner())
    }

    fn box_rewards(&mut self, box_before: Option<Vector3<f64>>, c: &Contacts) -> [f32; MAX_AGENTS] {
        let tips = self.world.tools().fingertips.map(|t| t.translation.vector);
        let d = [0, 1].map(|a| (tips[a] - self.own_target(a).coords).norm());
        let moved = match (box_before, self.own_object(0)) {
            (Some(b), Some(i)) => (self.world.objects()[i].pose.translation.vector - b).norm(),
            _ => 0.0,
        };
        let reached = !self.info.lifted
            && d.iter().all(|&x| x < f64::from(self.params.handover_distance_m))
            && (0..2).all(|a| self.grasp_reachable(a, self.own_target(a).coords));
        if reached {
            self.info.lifted = true;
            self.info.placed = [true; 2];
            self.info.picked = [true; 2];
            self.agent_done = [true; MAX_AGENTS];
        }
        let mut out = [0.0f32; MAX_AGENTS];
        for (k, role) in self.task.agents().iter().enumerate() {
            let d_target = match role {
                AgentRole::LeftArm => d[0],
                AgentRole::RightArm => d[1],
                AgentRole::Wheels => 0.5 * (d[0] + d[1]),
            };
            let t = BoxTerms {
                d_target,
                self_collision: c.self_collision(),
                box_moved: moved,
                base_collision: c.base_object,
                reached_now: reached,
            };
            out[k] = match role {
                AgentRole::Wheels => rewards::task4_wheels(&t),
                _ => rewards::task4_arm(&t),
            } as f32;
        }
        out
    }

    /// World pose of arm `arm`'s fingertip centre.
    pub fn fingertip(&self, arm: usize) -> Pose<f64> {
        self.world.tools().fingertips[arm]
    }

    /// Sets the world's command directly (scripted experts and tests).
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The joint command that holds every joint where it is.
    pub fn hold_command(&self) -> Command {
        Command {
            arm_q_target: self.world.robot().arm_q,
            arm_qdot_feedforward: [[0.0; ARM_DOF]; 2],
            gripper_closed: [false; 2],
            wheels: [0.0; 8],
        }
    }
}
