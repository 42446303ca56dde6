//! The trainer's own checkpoint and deterministic action against the controller: a run's
//! checkpoint (`marc_sim::train::trainer::Trainer::checkpoint`) exports (its timing and action
//! scales pass the controller's limits), and `Trainer::deterministic_action` equals the
//! controller's policy path over the exported bytes, bit for bit.

use marc_controller::bundle::Bundle;
use marc_controller::task::{OBS_DIM, TaskId};
use marc_export::export;
use marc_sim::rng::Rng;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;

mod support;
use support::controller_action;

#[test]
fn a_trainer_checkpoint_exports_and_the_controller_acts_as_the_trainer() {
    const SAMPLES: usize = 2_000;
    let mut rng = Rng::new(31);
    for task in TaskId::ALL {
        let mut config = TrainConfig::from_file(&TrainConfig::shipped_path(task.name())).expect("config");
        config.envs = 1;
        config.threads = 1;
        let trainer = Trainer::new(config.clone()).expect("trainer");
        // Normalisation statistics away from the initial (0, 1), then the run resumed with them.
        let mut checkpoint = trainer.checkpoint();
        for a in &mut checkpoint.agents {
            a.obs_mean.iter_mut().for_each(|m| *m = rng.uniform(-0.5, 0.5) as f32);
            a.obs_std.iter_mut().for_each(|s| *s = rng.uniform(0.2, 2.0) as f32);
        }
        let trainer = Trainer::resume(config, &checkpoint).expect("resume");

        let bytes = export(&checkpoint).unwrap_or_else(|e| panic!("{task}: {e}"));
        let bundle = Bundle::parse(&bytes).expect("parse");
        for _ in 0..SAMPLES {
            let mut x = [0.0f32; OBS_DIM];
            x.iter_mut().for_each(|v| *v = rng.uniform(-3.0, 3.0) as f32);
            for (k, record) in bundle.payload.agents.iter().enumerate() {
                let want = trainer.deterministic_action(k, &x);
                let got = controller_action(record, &x);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&want), bits(&got), "{task} {}: {want:?} vs {got:?}", record.role);
            }
        }
    }
}
