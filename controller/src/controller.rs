//! [`Controller::step`]: one control cycle (../shared/DESIGN.md, "The controller cycle"), a
//! pipeline of stages that live in their own modules:
//!
//! ```text
//! SensorFrame ─▶ gate ─▶ cycle view ─▶ task hooks ─▶ phases ─▶ decide ─▶ propose ─▶ protect ─▶ command
//!                  │     (FK once,     (the task's   (per-arm   (every     (policy     (QP
//!                  │      grasp points  scripted      phase      decimation increments  safety
//!                  │      and targets)  stages)       machine)   cycles)    or IK lines) filter)
//!                  └─ refused: the hold command with the fault bits
//! ```
//!
//! No heap, no panics, no clock (time comes in the frame), no global state; every loop has a
//! fixed bound.

use crate::bundle::{Bundle, BundleError, BundlePayload, PhaseParams};
use crate::clock::{NoClock, Stage, StageClock};
use crate::cycle::CycleView;
use crate::frames::{CommandFrame, Faults, SensorFrame};
use crate::gate::FrameGate;
use crate::motion::MotionLimits;
use crate::phase::{ArmState, Phase, Side};
use crate::policy::ParamError;
use crate::safety::geometry::Capsule;
use crate::safety::{FilterConfig, SHIPPED_COLLISION_MODEL, SafetyFilter};
use crate::stages::decide::{ExternalActions, Policies};
use crate::stages::protect::{Proposal, protect};
use crate::stages::{command, phases, propose};
use crate::task::hooks::Context;
use crate::task::observation::LastActions;
use crate::task::spec::TaskSpec;
use crate::task::{TaskId, TaskState, WHEEL_ACTION_DIM};
use marc_ik::{ARM_DOF, ArmModel, Link, ModelError, ToolFrame};

/// Why a controller could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    /// The bundle was refused.
    Bundle(BundleError),
    /// A policy tensor was refused (the bundle checks make this unreachable for a parsed bundle).
    Policy(ParamError),
    /// The arm model does not build.
    Model(ModelError),
    /// The safety filter's configuration was refused.
    Filter(crate::safety::ConfigError),
}

impl core::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ControllerError::Bundle(e) => write!(f, "bundle: {e}"),
            ControllerError::Policy(e) => write!(f, "policy: {e}"),
            ControllerError::Model(e) => write!(f, "arm model: {e}"),
            ControllerError::Filter(e) => write!(f, "safety filter: {e}"),
        }
    }
}

impl core::error::Error for ControllerError {}

/// The runtime: a validated bundle's policies, the arm models, the safety filter, the task's
/// state and the arms' phase machines.
#[derive(Clone, Debug)]
pub struct Controller<'a> {
    task: TaskId,
    spec: &'static TaskSpec,
    dt: f32,
    decimation: u16,
    phase_params: PhaseParams,
    filter: SafetyFilter<f32>,
    policies: Policies<'a>,
    gate: FrameGate,
    task_state: TaskState,
    arms: [ArmState; 2],
    wheels: [f32; WHEEL_ACTION_DIM],
    actions: LastActions,
    last_command: CommandFrame,
    /// Last cycle's filtered base twist `(vx, vy, ω)` (box task).
    last_base: [f32; 3],
    /// Each arm's held object as a capsule in its link-7 frame (constant: the fingertip frame
    /// is fixed in link 7), used while the arm holds it.
    held: [Option<Capsule<f32>>; 2],
    /// The safety filter runs (the default); off only for the evaluation's ablation.
    filter_enabled: bool,
    cycle: u64,
}

impl<'a> Controller<'a> {
    /// Parses and checks `bundle` for the shipped robot, then builds the controller.
    pub fn from_bytes(bundle: &'a [u8]) -> Result<Self, ControllerError> {
        let bundle = Bundle::parse(bundle).map_err(ControllerError::Bundle)?;
        Self::new(bundle.payload)
    }

    /// A controller for an already validated payload.
    pub fn new(payload: BundlePayload<'a>) -> Result<Self, ControllerError> {
        let left = ArmModel::new(&marc_ik::LEFT_ARM).map_err(ControllerError::Model)?;
        let right = ArmModel::new(&marc_ik::RIGHT_ARM).map_err(ControllerError::Model)?;
        let f = payload.filter;
        let mut config = FilterConfig::<f32>::default_100hz();
        config.dt = payload.control_period_s;
        config.safety_distance = f.safety_distance_m;
        config.activation_distance = f.activation_distance_m;
        config.gamma = f.barrier_gamma;
        config.joint_margin = f.joint_margin_rad;
        config.joint_acceleration = [f.joint_acceleration_rad_s2.unwrap_or(f32::INFINITY); ARM_DOF];
        config.max_iterations = f.max_iterations as u32;
        config.validate().map_err(ControllerError::Filter)?;
        let spec = payload.task.spec();
        let held = [(Side::Left, &left), (Side::Right, &right)].map(|(side, arm)| {
            let f = arm.frames(&[0.0; ARM_DOF]);
            spec.arm(side).held.capsule(&(f.link(Link::L7).inverse() * f.tool(ToolFrame::Fingertips)))
        });
        let policies = Policies::new(&payload)?;
        Ok(Controller {
            task: payload.task,
            spec,
            dt: payload.control_period_s,
            decimation: payload.decimation,
            phase_params: payload.phase,
            // The 19 KB filter is built here, in place (see `with_valid_config`); it also
            // owns the arm models the cycle uses.
            filter: SafetyFilter::with_valid_config(left, right, &SHIPPED_COLLISION_MODEL, config),
            policies,
            gate: FrameGate::default(),
            task_state: TaskState::start(payload.task),
            arms: [ArmState::START; 2],
            wheels: [0.0; WHEEL_ACTION_DIM],
            actions: LastActions::default(),
            last_command: CommandFrame::default(),
            last_base: [0.0; 3],
            held,
            filter_enabled: true,
            cycle: 0,
        })
    }

    /// The task.
    pub fn task(&self) -> TaskId {
        self.task
    }

    /// Turns the safety filter off (`false`) or on: the evaluation's ablation, which shows what
    /// the filter prevents. Off, the proposals go out as they are. Never switch it off on a
    /// robot.
    pub fn set_filter_enabled(&mut self, enabled: bool) {
        self.filter_enabled = enabled;
    }

    /// Decides with `actions` instead of the bundle's networks from the next decision cycle on,
    /// until set to `None` ([`reset`](Self::reset) keeps it): an adversary that tests that
    /// safety does not depend on the policy, or a policy run elsewhere. The phase machine, the
    /// IK lines, the safety filter and every check stay as they are.
    pub fn set_external_actions(&mut self, actions: Option<ExternalActions>) {
        self.policies.set_external(actions);
    }

    /// The next accepted frame's cycle is a decision cycle (the policies run every
    /// `decimation` cycles from the reset).
    pub fn decides_next(&self) -> bool {
        self.cycle.is_multiple_of(self.decimation.max(1) as u64)
    }

    /// Task 4: the arms hold above their handles while the base closes in (see
    /// [`crate::task::box_transport::CLOSING_SPEED_M_S`]).
    pub fn box_closing(&self) -> bool {
        self.task_state.hooks().box_closing()
    }

    /// Current phase of an arm.
    pub fn phase(&self, side: Side) -> Phase {
        side.of(&self.arms).phase
    }

    /// Back to the start of the task: phases, the task's state, actions, timing checks and the
    /// filter's warm start are forgotten (the bundle stays).
    pub fn reset(&mut self) {
        self.task_state = TaskState::start(self.task);
        self.arms = [ArmState::START; 2];
        self.wheels = [0.0; WHEEL_ACTION_DIM];
        self.actions = LastActions::default();
        self.gate.reset();
        self.last_command = CommandFrame::default();
        self.last_base = [0.0; 3];
        self.cycle = 0;
        self.filter.reset();
    }

    /// The hold command answering `frame` with `faults`, the controller's state unchanged: what
    /// a caller outside the cycle sends when it has no new frame to step (a link watchdog
    /// repeating the last frame it had). Joint targets as for a frame the gate refuses with
    /// `faults` ([`command::hold`]), speeds zero, steer angles and grippers kept.
    pub fn hold(&self, frame: &SensorFrame, faults: Faults) -> CommandFrame {
        command::hold(frame, &self.last_command, self.cycle > 0, &self.arms, faults)
    }

    /// One control cycle.
    pub fn step(&mut self, frame: &SensorFrame) -> CommandFrame {
        self.step_clocked(frame, &mut NoClock)
    }

    /// [`step`](Self::step), telling `clock` the end of each stage ([`crate::clock`]): the same
    /// command bits whatever the clock.
    #[inline]
    pub fn step_clocked(&mut self, frame: &SensorFrame, clock: &mut impl StageClock) -> CommandFrame {
        let gated = self.gate.check(frame, self.filter.arms(), self.dt);
        clock.lap(Stage::Gate);
        let checked = match gated {
            Ok(checked) => checked,
            Err(faults) => {
                self.last_base = [0.0; 3];
                let accepted_before = self.cycle > 0;
                self.last_command =
                    command::hold(frame, &self.last_command, accepted_before, &self.arms, faults);
                clock.lap(Stage::Command);
                return self.last_command;
            }
        };
        let mut faults = Faults::NONE;
        let policy_step = self.decides_next();
        let view = CycleView::new(checked, self.filter.arms(), self.spec);
        clock.lap(Stage::View);
        let motion = MotionLimits {
            arms: self.filter.arms(),
            ik_speed_m_s: self.phase_params.ik_speed_m_s,
            dt: self.dt,
            joint_margin_rad: self.filter.config().joint_margin,
        };
        let cx = Context { view: &view, motion, params: &self.phase_params, spec: self.spec };
        let task = self.task_state.hooks_mut();
        let may_start = task.before_phases(&cx, &mut self.arms, &mut faults);
        clock.lap(Stage::Hooks);
        phases::advance(&cx, task, &mut self.arms, may_start);
        clock.lap(Stage::Phases);
        if policy_step {
            self.policies.decide(&view, &mut self.arms, &mut self.actions, &mut self.wheels, &mut faults);
            clock.lap(Stage::Policies);
        }
        if self.policies.has_wheels() {
            task.drive_base(&cx, &self.arms, &mut self.wheels);
            clock.lap(Stage::Base);
        }
        let qdot_ref = propose::propose(&cx, task, &mut self.arms, self.decimation, &mut faults);
        let tolerance = self.phase_params.place_tolerance_m;
        for (side, arm) in Side::ALL.into_iter().zip(self.arms.iter_mut()) {
            arm.update_gripper(&side.of(&view.tips).translation.vector, side.of(&frame.arm_qdot), tolerance);
        }
        clock.lap(Stage::Lines);
        let proposal = Proposal {
            qdot_ref,
            qdot_prev: self.last_command.arm_qdot,
            wheels: self.policies.has_wheels().then_some(self.wheels),
            base_prev: self.last_base,
        };
        let safe = protect(
            &mut self.filter,
            self.filter_enabled,
            self.spec,
            &view,
            &self.arms,
            &self.held,
            &proposal,
            clock,
        );
        self.last_base = safe.out.base;
        let command = command::command(frame, &self.arms, &safe, policy_step, faults, self.dt);
        self.cycle = self.cycle.wrapping_add(1);
        self.last_command = command;
        clock.lap(Stage::Command);
        command
    }
}
