//! `--set` and `--seed`: which evaluation seeds a command runs (`marc eval`, `marc trace`,
//! `marc hil`). The sets are `marc_sim::seeds`: validation 1,000,000..=8,999,999 (the default,
//! what development looks at and the controller's constants were tuned on), test
//! 9,000,000..=99,999,999 (held out: the reported figures come from it).

use clap::Args;
use marc_sim::seeds::{SeedRange, SeedSet};

/// The seed set and first seed of an evaluation.
#[derive(Debug, Args)]
pub struct SeedArgs {
    /// Seed set: validation (seeds 1000000..=8999999, looked at while tuning) or test (seeds
    /// 9000000..=99999999, held out for the reported figures).
    #[arg(long, value_name = "SET", default_value = "validation", value_parser = parse_set)]
    pub set: SeedSet,
    /// First seed, absolute (default: the set's first); every episode's seed must be in the set.
    #[arg(long)]
    pub seed: Option<u64>,
}

fn parse_set(name: &str) -> Result<SeedSet, String> {
    SeedSet::from_name(name).ok_or_else(|| format!("unknown seed set {name:?} (validation or test)"))
}

impl SeedArgs {
    /// The seeds of `episodes` episodes, or why they leave the set.
    pub fn range(&self, episodes: u64) -> Result<SeedRange, String> {
        self.set.episodes(self.seed, episodes).map_err(|e| e.to_string())
    }
}
