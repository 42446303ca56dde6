//! The seed sets, in one place: which scene seeds training draws, which ones development looks
//! at while tuning, and which ones only the reported figures come from. A scene seed is what
//! [`crate::env::TaskEnv::reset`] takes; the same seed gives the same randomised start.
//!
//! | set | seeds | who uses them |
//! |---|---|---|
//! | scratch | 0 ..= 999,999 | pictures (`marc render`), the scripted expert (`marc expert`: 0 .. N), unit tests |
//! | [`SeedSet::Validation`] | 1,000,000 ..= 8,999,999 | `marc eval`, `marc trace`, `marc hil` by default; what the controller's constants were tuned on |
//! | [`SeedSet::Test`] | 9,000,000 ..= 99,999,999 | `--set test`: the held-out seeds the reported figures come from |
//! | training | 100,000,000 ..= 2^64 − 1 | `marc train`'s environments ([`training_seed`]) |
//!
//! The first three are the evaluation seeds, below [`EVALUATION_SEEDS_END`]. Training draws
//! each episode's seed from its environment's stream (`Rng::fork(config seed, environment)`,
//! [`crate::vec_env::VecEnv`]) as 64 random bits; [`training_seed`] draws again while a draw
//! falls among the evaluation seeds, so the sets are disjoint by construction. A draw lands
//! there with probability 10^8 / 2^64 ≈ 5.4 · 10^-12, and in the streams of the shipped
//! configurations it never does (a test checks more draws than their runs make), so the redraw
//! changes none of their results.

use std::fmt;
use std::ops::Range;

use crate::rng::Rng;

/// Every seed below this one is an evaluation seed (scratch, validation or test); training
/// draws none of them.
pub const EVALUATION_SEEDS_END: u64 = 100_000_000;

/// Seeds for pictures, the scripted expert and unit tests: neither validation nor test.
pub const SCRATCH_SEEDS: Range<u64> = 0..1_000_000;

/// A named set of evaluation seeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedSet {
    /// Looked at while developing and tuning (the controller's constants were tuned on its
    /// first seeds): the default of every evaluation command.
    Validation,
    /// Held out: only the reported figures come from it.
    Test,
}

impl SeedSet {
    /// Both sets, validation first.
    pub const ALL: [SeedSet; 2] = [SeedSet::Validation, SeedSet::Test];

    /// The set's seeds (end exclusive).
    pub const fn seeds(self) -> Range<u64> {
        match self {
            SeedSet::Validation => 1_000_000..9_000_000,
            SeedSet::Test => 9_000_000..EVALUATION_SEEDS_END,
        }
    }

    /// The CLI name.
    pub const fn name(self) -> &'static str {
        match self {
            SeedSet::Validation => "validation",
            SeedSet::Test => "test",
        }
    }

    /// The set of a CLI name.
    pub fn from_name(name: &str) -> Option<SeedSet> {
        SeedSet::ALL.into_iter().find(|s| s.name() == name)
    }

    /// `count` episodes of this set from seed `first` (the set's first seed when `None`),
    /// refused where any of them is outside the set.
    pub fn episodes(self, first: Option<u64>, count: u64) -> Result<SeedRange, SeedError> {
        let seeds = self.seeds();
        let first = first.unwrap_or(seeds.start);
        if !seeds.contains(&first) {
            return Err(SeedError::FirstOutside { set: self, first });
        }
        match first.checked_add(count) {
            Some(end) if end <= seeds.end => Ok(SeedRange { set: self, first, count }),
            _ => Err(SeedError::RunsPast { set: self, first, count }),
        }
    }
}

impl fmt::Display for SeedSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Consecutive seeds of one set: episode `k` of a run has seed `first + k`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeedRange {
    /// The set the seeds belong to.
    pub set: SeedSet,
    /// The first episode's seed.
    pub first: u64,
    /// How many episodes.
    pub count: u64,
}

impl SeedRange {
    /// One past the last seed.
    pub fn end(&self) -> u64 {
        self.first + self.count
    }

    /// The seed of episode `k` (from 0).
    pub fn seed(&self, k: u64) -> u64 {
        self.first + k
    }
}

/// A seed range that leaves its set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedError {
    /// The first seed is not in the set.
    FirstOutside {
        /// The set named.
        set: SeedSet,
        /// The first seed asked for.
        first: u64,
    },
    /// The first seed is in the set, the last one is not.
    RunsPast {
        /// The set named.
        set: SeedSet,
        /// The first seed asked for.
        first: u64,
        /// The episodes asked for.
        count: u64,
    },
}

impl fmt::Display for SeedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let describe = |set: &SeedSet| {
            let s = set.seeds();
            format!("the {set} set is seeds {}..={}", s.start, s.end - 1)
        };
        match self {
            SeedError::FirstOutside { set, first } => {
                let other = SeedSet::ALL.into_iter().find(|s| s.seeds().contains(first));
                let hint = match other {
                    Some(o) => format!(" (it is a {o} seed: add --set {o})"),
                    None => String::new(),
                };
                write!(f, "--seed {first} is outside the {set} set{hint}: {}", describe(set))
            }
            SeedError::RunsPast { set, first, count } => write!(
                f,
                "--seed {first} with --episodes {count} runs past the end of the {set} set: {}; it has {} seeds from {first} on",
                describe(set),
                set.seeds().end - first
            ),
        }
    }
}

impl std::error::Error for SeedError {}

/// A training environment's next episode seed from its stream: 64 random bits, drawn again
/// while they fall among the evaluation seeds (below [`EVALUATION_SEEDS_END`]).
pub fn training_seed(stream: &mut Rng) -> u64 {
    first_training_seed(|| stream.next_u64())
}

/// The first of `draw`'s values that is not an evaluation seed.
fn first_training_seed(mut draw: impl FnMut() -> u64) -> u64 {
    loop {
        let seed = draw();
        if seed >= EVALUATION_SEEDS_END {
            return seed;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sets_are_disjoint_and_below_training() {
        let scratch = SCRATCH_SEEDS;
        let (v, t) = (SeedSet::Validation.seeds(), SeedSet::Test.seeds());
        assert_eq!(scratch.end, v.start);
        assert_eq!(v.end, t.start);
        assert_eq!(t.end, EVALUATION_SEEDS_END);
        // What `marc eval` used before the sets had names, and the test start.
        assert_eq!(v.start, 1_000_000);
        assert_eq!(t.start, 9_000_000);
    }

    #[test]
    fn a_range_must_stay_in_its_set() {
        let v = SeedSet::Validation;
        assert_eq!(v.episodes(None, 100), Ok(SeedRange { set: v, first: 1_000_000, count: 100 }));
        assert_eq!(SeedSet::Test.episodes(None, 3).map(|r| r.first), Ok(9_000_000));
        assert_eq!(v.episodes(Some(8_999_990), 10).map(|r| r.end()), Ok(9_000_000));
        assert_eq!(
            v.episodes(Some(8_999_990), 11),
            Err(SeedError::RunsPast { set: v, first: 8_999_990, count: 11 })
        );
        assert_eq!(v.episodes(Some(999_999), 1), Err(SeedError::FirstOutside { set: v, first: 999_999 }));
        assert_eq!(v.episodes(Some(9_000_000), 1), Err(SeedError::FirstOutside { set: v, first: 9_000_000 }));
        assert!(SeedSet::Test.episodes(Some(9_000_000), u64::MAX).is_err(), "no overflow");
        let message = v.episodes(Some(9_000_005), 1).unwrap_err().to_string();
        assert!(message.contains("--set test"), "{message}");
    }

    #[test]
    fn training_redraws_evaluation_seeds() {
        let mut draws =
            [3, 1_000_000, 9_000_000, EVALUATION_SEEDS_END - 1, EVALUATION_SEEDS_END, 5].into_iter();
        let mut taken = 0;
        let seed = first_training_seed(|| {
            taken += 1;
            draws.next().unwrap_or(u64::MAX)
        });
        assert_eq!((seed, taken), (EVALUATION_SEEDS_END, 5));
        // A stream whose draws are training seeds is left as it is.
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        for _ in 0..1000 {
            assert_eq!(training_seed(&mut b), a.next_u64());
        }
    }
}
