//! What the test suites share: the controller's policy path over an exported agent record.
#![allow(dead_code)]

use marc_controller::bundle::AgentRecord;
use marc_controller::policy::{ActionDecoder, Mlp, MlpScratch, Normalizer};
use marc_controller::task::{ARM_ACTION_DIM, AgentRole, OBS_DIM, POLICY_WIDTH, WHEEL_ACTION_DIM};

/// The controller's path over an exported record, built from the bundle bytes as the
/// controller builds it: `Normalizer::apply` → `Mlp::forward` → `ActionDecoder::decode`.
pub fn controller_action(record: &AgentRecord<'_>, x: &[f32; OBS_DIM]) -> Vec<f32> {
    match record.role {
        AgentRole::LeftArm | AgentRole::RightArm => decode::<ARM_ACTION_DIM>(record, x),
        AgentRole::Wheels => decode::<WHEEL_ACTION_DIM>(record, x),
    }
}

fn decode<const OUT: usize>(record: &AgentRecord<'_>, x: &[f32; OBS_DIM]) -> Vec<f32> {
    let norm = Normalizer::<OBS_DIM>::new(record.obs_mean, record.obs_std).expect("normaliser");
    let mlp = Mlp::<OBS_DIM, POLICY_WIDTH, OUT>::from_le_bytes(record.params).expect("mlp");
    let decoder = ActionDecoder::<OUT>::new(record.action_scale).expect("decoder");
    let z = norm.apply(x).expect("finite observation");
    let decoded = decoder.decode(&mlp.forward(&z, &mut MlpScratch::new()));
    assert!(decoded.is_clean());
    decoded.command.to_vec()
}
