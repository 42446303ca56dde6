//! A valid bundle for any task with seeded random weights: the starting point of the bundle,
//! controller and determinism tests (and of corrupted variants).
#![allow(dead_code)]

use marc_controller::bundle::{
    AgentRecord, BundlePayload, FilterParams, PhaseParams, SHIPPED_ROBOT_MODEL_HASH, bundle_len, param_count,
    write_bundle,
};
use marc_controller::task::{AgentRole, OBS_DIM, POLICY_WIDTH, TaskId};

use super::seeded_rng::Rng;

/// One agent's tensors, owned.
#[derive(Clone, Debug)]
pub struct OwnedAgent {
    pub role: AgentRole,
    pub obs_dim: u16,
    pub hidden_width: u16,
    pub action_dim: u16,
    pub params: Vec<u8>,
    pub obs_mean: Vec<u8>,
    pub obs_std: Vec<u8>,
    pub action_scale: Vec<u8>,
}

/// A whole bundle's contents, owned (tests mutate fields, then write).
#[derive(Clone, Debug)]
pub struct OwnedBundle {
    pub task: TaskId,
    pub robot_model_hash: u32,
    pub control_period_s: f32,
    pub decimation: u16,
    pub agents: Vec<OwnedAgent>,
    pub filter: FilterParams,
    pub phase: PhaseParams,
}

pub fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl OwnedBundle {
    /// Seeded weights (uniform, scaled by 1/√fan-in), observation statistics and action
    /// scales at half the allowed maximum.
    pub fn seeded(task: TaskId, seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let control_period_s = 0.01f32;
        let decimation = 10u16;
        let decision = control_period_s * decimation as f32;
        let agents = task
            .agents()
            .iter()
            .map(|&role| {
                let (i, h, o) = (OBS_DIM, POLICY_WIDTH, role.action_dim());
                let mut params = Vec::with_capacity(param_count(i, h, o));
                let mut layer = |fan_in: usize, count: usize, rng: &mut Rng| {
                    let s = 1.0 / (fan_in as f64).sqrt();
                    for _ in 0..count {
                        params.push(rng.uniform(-s, s) as f32);
                    }
                };
                layer(i, h * i + h, &mut rng);
                layer(h, h * h + h, &mut rng);
                layer(h, o * h + o, &mut rng);
                let mean: Vec<f32> = (0..i).map(|_| rng.uniform(-0.5, 0.5) as f32).collect();
                let std: Vec<f32> = (0..i).map(|_| rng.uniform(0.5, 2.0) as f32).collect();
                let scale: Vec<f32> = match role {
                    AgentRole::LeftArm => {
                        marc_ik::LEFT_ARM.joints.iter().map(|j| 0.5 * j.velocity as f32 * decision).collect()
                    }
                    AgentRole::RightArm => {
                        marc_ik::RIGHT_ARM.joints.iter().map(|j| 0.5 * j.velocity as f32 * decision).collect()
                    }
                    AgentRole::Wheels => vec![0.5, 0.5, 0.5, 0.5, 10.0, 10.0, 10.0, 10.0],
                };
                OwnedAgent {
                    role,
                    obs_dim: i as u16,
                    hidden_width: h as u16,
                    action_dim: o as u16,
                    params: le_bytes(&params),
                    obs_mean: le_bytes(&mean),
                    obs_std: le_bytes(&std),
                    action_scale: le_bytes(&scale),
                }
            })
            .collect();
        OwnedBundle {
            task,
            robot_model_hash: SHIPPED_ROBOT_MODEL_HASH,
            control_period_s,
            decimation,
            agents,
            filter: FilterParams::DEFAULT,
            phase: PhaseParams::DEFAULT,
        }
    }

    /// The payload view of these contents.
    pub fn payload(&self) -> BundlePayload<'_> {
        let mut agents = heapless::Vec::new();
        for a in &self.agents {
            let record = AgentRecord {
                role: a.role,
                obs_dim: a.obs_dim,
                hidden_width: a.hidden_width,
                action_dim: a.action_dim,
                params: &a.params,
                obs_mean: &a.obs_mean,
                obs_std: &a.obs_std,
                action_scale: &a.action_scale,
            };
            assert!(agents.push(record).is_ok(), "more agents than MAX_AGENTS");
        }
        BundlePayload {
            task: self.task,
            robot_model_hash: self.robot_model_hash,
            control_period_s: self.control_period_s,
            decimation: self.decimation,
            agents,
            filter: self.filter,
            phase: self.phase,
        }
    }

    /// The bundle file.
    pub fn to_bytes(&self) -> Vec<u8> {
        let payload = self.payload();
        let mut out = vec![0u8; bundle_len(&payload).expect("size")];
        let n = write_bundle(&payload, &mut out).expect("write");
        assert_eq!(n, out.len());
        out
    }
}
