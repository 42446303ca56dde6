//! Policy decisions: every agent's observation (the layout the harness trains with), its
//! network's deterministic mean action, decoded to joint increments or wheel commands.

use crate::bundle::{AgentRecord, BundleError, BundlePayload};
use crate::controller::ControllerError;
use crate::cycle::CycleView;
use crate::frames::Faults;
use crate::phase::{ArmState, Phase, Side};
use crate::policy::{ActionDecoder, Mlp, MlpScratch, Normalizer, ParamError};
use crate::task::observation::{LastActions, ObservationInputs, PoseObs, build_observation, quaternion_of};
use crate::task::{ARM_ACTION_DIM, AgentRole, OBS_DIM, POLICY_WIDTH, WHEEL_ACTION_DIM};
use marc_ik::ARM_DOF;

/// One agent's network with its normaliser and decoder, borrowing the bundle.
#[derive(Clone, Copy, Debug)]
struct AgentPolicy<'a, const OUT: usize> {
    normalizer: Normalizer<'a, OBS_DIM>,
    network: Mlp<'a, OBS_DIM, POLICY_WIDTH, OUT>,
    decoder: ActionDecoder<'a, OUT>,
}

impl<'a, const OUT: usize> AgentPolicy<'a, OUT> {
    fn new(record: &AgentRecord<'a>) -> Result<Self, ParamError> {
        Ok(Self {
            normalizer: Normalizer::new(record.obs_mean, record.obs_std)?,
            network: Mlp::from_le_bytes(record.params)?,
            decoder: ActionDecoder::new(record.action_scale)?,
        })
    }

    /// The command for an external action `fractions` of the action range: each entry clamped
    /// to [−1, 1] and scaled by the bundle's action scale (the range tanh gives a network), or
    /// `None` when an entry is not finite.
    fn act_external(&self, fractions: &[f32; OUT]) -> Option<[f32; OUT]> {
        let mut command = [0.0f32; OUT];
        for ((c, &u), s) in command.iter_mut().zip(fractions).zip(self.decoder.scale().iter()) {
            if !u.is_finite() {
                return None;
            }
            *c = u.clamp(-1.0, 1.0) * s;
        }
        Some(command)
    }

    /// The decoded action, or `None` when anything on the way was not finite.
    fn act(&self, obs: &[f32; OBS_DIM], scratch: &mut MlpScratch<POLICY_WIDTH>) -> Option<[f32; OUT]> {
        let x = self.normalizer.apply(obs).ok()?;
        let decoded = self.decoder.decode(&self.network.forward(&x, scratch));
        decoded.is_clean().then_some(decoded.command)
    }
}

/// Actions given from outside in place of the networks' (an adversary that tests the safety
/// filter, a policy run elsewhere), as fractions of each action's range: entry `j` of an agent
/// becomes `clamp(u_j, −1, 1)` × the bundle's action scale `j`, the range `tanh` gives a
/// network. A non-finite entry faults as a network's would.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExternalActions {
    /// Each arm's joint increments, `[left, right]`.
    pub arms: [[f32; ARM_ACTION_DIM]; 2],
    /// The wheels' steer angles and speeds (used where the task drives the base).
    pub wheels: [f32; WHEEL_ACTION_DIM],
}

/// The task's policies: one per arm, and the wheels' where the task drives the base.
#[derive(Clone, Debug)]
pub struct Policies<'a> {
    arms: [AgentPolicy<'a, ARM_ACTION_DIM>; 2],
    wheels: Option<AgentPolicy<'a, WHEEL_ACTION_DIM>>,
    scratch: MlpScratch<POLICY_WIDTH>,
    /// Used in place of the networks while set.
    external: Option<ExternalActions>,
}

impl<'a> Policies<'a> {
    /// The policies of a validated payload.
    pub fn new(payload: &BundlePayload<'a>) -> Result<Self, ControllerError> {
        let record = |role: AgentRole| payload.agents.iter().find(|a| a.role == role);
        let missing = ControllerError::Bundle(BundleError::WrongAgents {
            task: payload.task,
            index: 0,
            expected: Some(AgentRole::LeftArm),
            found: None,
        });
        let arm = |role| match record(role) {
            Some(r) => AgentPolicy::new(r).map_err(ControllerError::Policy),
            None => Err(missing.clone()),
        };
        let arms = [arm(AgentRole::LeftArm)?, arm(AgentRole::RightArm)?];
        let wheels = match record(AgentRole::Wheels) {
            Some(r) => Some(AgentPolicy::new(r).map_err(ControllerError::Policy)?),
            None => None,
        };
        Ok(Policies { arms, wheels, scratch: MlpScratch::new(), external: None })
    }

    /// Decides with `actions` instead of the networks from the next decision on (`None`: the
    /// networks again).
    pub fn set_external(&mut self, actions: Option<ExternalActions>) {
        self.external = actions;
    }

    /// The task drives the base.
    pub fn has_wheels(&self) -> bool {
        self.wheels.is_some()
    }

    /// One decision: each arm's increment (a non-finite action holds the arm, with the fault),
    /// the last actions for the next observation, and the wheels' command while both arms
    /// approach (a grasp line is straight in the base frame, and a base still moving would
    /// carry its goal off the handle).
    pub fn decide(
        &mut self,
        view: &CycleView<'_>,
        arms: &mut [ArmState; 2],
        actions: &mut LastActions,
        wheels: &mut [f32; WHEEL_ACTION_DIM],
        faults: &mut Faults,
    ) {
        let frame = view.frame.get();
        let inputs = ObservationInputs {
            arm_q: frame.arm_q,
            wheels: frame.wheels,
            grippers: view.tips.map(|t| {
                let v = t.translation.vector;
                PoseObs { position: [v.x, v.y, v.z], rotation: quaternion_of(t.rotation.matrix()) }
            }),
            objects: frame.objects.map(|o| o.obs()),
            targets: frame.targets,
            actions: *actions,
            holding: arms.map(|s| s.phase.holds()),
        };
        for side in Side::ALL {
            let role = match side {
                Side::Left => AgentRole::LeftArm,
                Side::Right => AgentRole::RightArm,
            };
            let policy = side.of(&self.arms);
            let action = match &self.external {
                Some(external) => policy.act_external(side.of(&external.arms)),
                None => policy.act(&build_observation(role, &inputs), &mut self.scratch),
            };
            let arm = side.of_mut(arms);
            match action {
                Some(inc) => arm.increment = inc,
                None => {
                    *faults = faults.union(Faults::POLICY_NON_FINITE);
                    arm.phase = Phase::Hold;
                    arm.increment = [0.0; ARM_DOF];
                }
            }
        }
        let [left, right] = arms;
        actions.left = left.increment;
        actions.right = right.increment;
        if let Some(policy) = &self.wheels {
            let driving = arms.iter().all(|s| s.phase == Phase::Approach);
            let action = match &self.external {
                Some(external) => policy.act_external(&external.wheels),
                None => policy.act(&build_observation(AgentRole::Wheels, &inputs), &mut self.scratch),
            };
            match action {
                Some(w) if driving => *wheels = w,
                Some(_) => *wheels = [0.0; WHEEL_ACTION_DIM],
                None => {
                    *faults = faults.union(Faults::POLICY_NON_FINITE);
                    *wheels = [0.0; WHEEL_ACTION_DIM];
                }
            }
            actions.wheels = *wheels;
        }
    }
}
