//! Safety that owes nothing to the policy: the shipped bundles' networks replaced by adversaries
//! (`marc eval --policy random` and `--policy random-net`, short and seeded), filter on, dynamic
//! mode. No arm touches the other, its own upper arm, the torso, the deck or a fixed scene body;
//! the one class the filter does not model yet (a finger against a wheel) is the only self-contact
//! allowed here, and every command stays within the joint limits.

use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{Decider, run_episode_traced};
use marc_sim::world::Fidelity;

fn shipped(task: TaskId) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("policy-export/bundles")
        .join(format!("{}.bundle", task.name()));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `episodes` dynamic episodes (seeds from 5,000,000, apart from the evaluation's) and
/// checks every control cycle.
fn run(task: TaskId, bundle: &[u8], decider: impl Fn(u64) -> Decider, episodes: u64) {
    let mut controller = Controller::from_bytes(bundle).expect("accepted");
    let mut env = TaskEnv::shipped(task, Fidelity::Dynamic).expect("env");
    let limits = env.world().geometry().arms().each_ref().map(|a| (*a.lower_limits(), *a.upper_limits()));
    for k in 0..episodes {
        let seed = 5_000_000 + k;
        env.reset(seed);
        let mut cycles = 0u32;
        run_episode_traced(env.world_mut(), &mut controller, 4.0, &mut decider(seed), |world, cycle| {
            let Some(cycle) = cycle else { return };
            cycles += 1;
            for (a, b) in world.self_collision_pairs() {
                assert!(
                    a.contains("wheel") || b.contains("wheel"),
                    "{task}, seed {seed}, cycle {}: {a} + {b}",
                    cycle.number
                );
            }
            let contacts = world.contacts();
            assert_eq!(
                contacts.arm_fixed, [false; 2],
                "{task}, seed {seed}, cycle {}: an arm on a fixed body",
                cycle.number
            );
            for (arm, (lo, hi)) in limits.iter().enumerate() {
                for (j, &q) in cycle.command.arm_q_target[arm].iter().enumerate() {
                    assert!(
                        f64::from(q) >= lo[j] - 1e-3 && f64::from(q) <= hi[j] + 1e-3,
                        "{task}: joint {j} target {q}"
                    );
                }
            }
        });
        assert_eq!(cycles, 400, "the adversary never completes a task: whole episodes");
    }
}

#[test]
fn random_actions_every_decision_touch_nothing() {
    for task in TaskId::ALL {
        run(task, &shipped(task), Decider::random, 2);
    }
}

#[test]
fn fixed_random_networks_touch_nothing() {
    for task in TaskId::ALL {
        let bundle =
            marc_export::fixture::with_random_networks(&shipped(task), marc_export::fixture::RANDOM_NET_SEED)
                .expect("random networks");
        run(task, &bundle, |_| Decider::Bundle, 2);
    }
}
