//! The four tasks of the paper: their facts as data ([`spec`]), their behaviour in the cycle
//! (one module each, behind [`TaskState`]), and what they share with the training harness
//! (the observation layout, the hand-over predicates, the network sizes).
//!
//! One source of truth for the harness and the firmware: the harness trains with these
//! definitions, the bundle names a [`TaskId`], and the controller checks that the bundle's
//! agents are the ones the task needs. Adding a task: docs/adding-a-task.md.

use serde::{Deserialize, Serialize};

pub mod beam_plate;
pub mod bolt_handover;
pub mod bolt_pick_place;
pub mod box_transport;
pub mod hooks;
pub mod observation;
pub mod predicates;
pub mod spec;

use hooks::TaskHooks;
use spec::TaskSpec;

/// Observation vector length of every agent, every task (entries a task does not use are
/// zero): the compiled input width of every policy.
pub const OBS_DIM: usize = 64;
/// Hidden width of the compiled policies (two tanh layers).
pub const POLICY_WIDTH: usize = 64;
/// Action length of an arm agent: one joint increment per joint, rad per decision step.
pub const ARM_ACTION_DIM: usize = 7;
/// Action length of the wheel agent: four steer angles (rad) and four wheel speeds (rad/s).
pub const WHEEL_ACTION_DIM: usize = 8;
/// Most agents in a task (box transport: wheels, left arm, right arm).
pub const MAX_AGENTS: usize = 3;
/// Task 2: the plate's yaw on the beam, rad (base frame). The beam runs along the base's y
/// axis and the plate's bolt hole sits off its centre, so the plate must lie at this yaw, not
/// turned by π (the scene's target `yaw = 0`; training grants the placement within 0.15 rad of
/// it).
pub const BEAM_PLATE_TARGET_YAW_RAD: f32 = 0.0;

/// A task of the paper (section 4), with its CLI name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TaskId {
    /// Task 1, `bolt-pick-place`: each arm picks its bolt and places it into the UGV platform.
    BoltPickPlace,
    /// Task 2, `beam-plate`: the left arm aligns the steel plate with the beam, the right arm
    /// inserts the bolt.
    BeamPlate,
    /// Task 3, `bolt-handover`: the left arm picks the bolt and hands it to the right arm,
    /// which installs it on the beam.
    BoltHandover,
    /// Task 4, `box-transport`: the wheels bring the robot to the box, both arms reach its
    /// handles, IK lifts it.
    BoxTransport,
}

impl TaskId {
    /// All tasks, in the paper's order.
    pub const ALL: [TaskId; 4] =
        [TaskId::BoltPickPlace, TaskId::BeamPlate, TaskId::BoltHandover, TaskId::BoxTransport];

    /// The task's facts: the one place that maps a task to its module.
    pub const fn spec(self) -> &'static TaskSpec {
        match self {
            TaskId::BoltPickPlace => &bolt_pick_place::SPEC,
            TaskId::BeamPlate => &beam_plate::SPEC,
            TaskId::BoltHandover => &bolt_handover::SPEC,
            TaskId::BoxTransport => &box_transport::SPEC,
        }
    }

    /// The CLI name (`bolt-pick-place`, ...).
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// The task with this CLI name.
    pub fn from_name(name: &str) -> Option<TaskId> {
        TaskId::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The agents of the task, in bundle order.
    pub const fn agents(self) -> &'static [AgentRole] {
        self.spec().agents
    }

    /// Decision steps per episode (paper section 4; one step is 0.1 s).
    pub const fn episode_steps(self) -> u32 {
        self.spec().episode_steps
    }
}

/// Each task's own state in the controller: the dispatch from the cycle to the task's module
/// (smoltcp's `enum Socket`): [`TaskState::hooks_mut`] and [`TaskState::hooks`] are the
/// `match` over it.
// One per controller, in place, never moved by the cycle (and no heap to box into): task 4's
// per-cycle pre-grasp lines make its variant the large one.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum TaskState {
    /// Task 1.
    BoltPickPlace(bolt_pick_place::State),
    /// Task 2.
    BeamPlate(beam_plate::State),
    /// Task 3.
    BoltHandover(bolt_handover::State),
    /// Task 4.
    BoxTransport(box_transport::State),
}

impl TaskState {
    /// The state of `task` at the start of an episode.
    pub const fn start(task: TaskId) -> TaskState {
        match task {
            TaskId::BoltPickPlace => TaskState::BoltPickPlace(bolt_pick_place::State::START),
            TaskId::BeamPlate => TaskState::BeamPlate(beam_plate::State::START),
            TaskId::BoltHandover => TaskState::BoltHandover(bolt_handover::State::START),
            TaskId::BoxTransport => TaskState::BoxTransport(box_transport::State::START),
        }
    }

    /// The task's hooks.
    pub fn hooks_mut(&mut self) -> &mut dyn TaskHooks {
        match self {
            TaskState::BoltPickPlace(s) => s,
            TaskState::BeamPlate(s) => s,
            TaskState::BoltHandover(s) => s,
            TaskState::BoxTransport(s) => s,
        }
    }

    /// The task's hooks, to read.
    pub fn hooks(&self) -> &dyn TaskHooks {
        match self {
            TaskState::BoltPickPlace(s) => s,
            TaskState::BeamPlate(s) => s,
            TaskState::BoltHandover(s) => s,
            TaskState::BoxTransport(s) => s,
        }
    }
}

impl core::fmt::Display for TaskId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// One agent of a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum AgentRole {
    /// The left arm (+y side): 7 joint increments.
    LeftArm,
    /// The right arm (−y side): 7 joint increments.
    RightArm,
    /// The wheeled base: 4 steer angles and 4 wheel speeds.
    Wheels,
}

impl AgentRole {
    /// The length of the agent's action.
    pub const fn action_dim(self) -> usize {
        match self {
            AgentRole::LeftArm | AgentRole::RightArm => ARM_ACTION_DIM,
            AgentRole::Wheels => WHEEL_ACTION_DIM,
        }
    }

    /// A short name for messages.
    pub const fn name(self) -> &'static str {
        match self {
            AgentRole::LeftArm => "left arm",
            AgentRole::RightArm => "right arm",
            AgentRole::Wheels => "wheels",
        }
    }
}

impl core::fmt::Display for AgentRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}
