//! `--policy`: who decides the agents' actions with the controller in the loop (`marc eval`,
//! `marc trace`). The adversaries show that safety owes nothing to the policy: the phase
//! machine, IK lines, scripts and safety filter run as always.

use clap::ValueEnum;
use marc_sim::eval::Decider;

/// The agents' decisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum PolicyChoice {
    /// The bundle's trained networks.
    #[default]
    Shipped,
    /// Every action zero.
    Zero,
    /// Every action uniform over its whole range, a new seeded draw every decision.
    Random,
    /// Each agent a fixed, seeded random network with saturated outputs (it pushes one way for
    /// long stretches, as i.i.d. noise does not), run by the controller like a trained one.
    RandomNet,
}

impl PolicyChoice {
    /// The bundle the controller loads: `shipped` as it is, or with random networks.
    pub fn bundle(self, shipped: Vec<u8>) -> Result<Vec<u8>, String> {
        match self {
            PolicyChoice::RandomNet => {
                marc_export::fixture::with_random_networks(&shipped, marc_export::fixture::RANDOM_NET_SEED)
                    .map_err(|e| e.to_string())
            }
            PolicyChoice::Shipped | PolicyChoice::Zero | PolicyChoice::Random => Ok(shipped),
        }
    }

    /// Who decides in the episode of scene seed `seed`.
    pub fn decider(self, seed: u64) -> Decider {
        match self {
            PolicyChoice::Shipped | PolicyChoice::RandomNet => Decider::Bundle,
            PolicyChoice::Zero => Decider::Zero,
            PolicyChoice::Random => Decider::random(seed),
        }
    }

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            PolicyChoice::Shipped => "shipped",
            PolicyChoice::Zero => "zero",
            PolicyChoice::Random => "random",
            PolicyChoice::RandomNet => "random-net",
        }
    }
}
