//! Stage accounting for one control cycle, with a clock the caller provides: no global state, no
//! heap, and nothing at all when unused ([`Controller::step`](crate::Controller::step) passes
//! [`NoClock`], whose laps inline to nothing).
//!
//! [`Controller::step_clocked`](crate::Controller::step_clocked) calls [`StageClock::lap`] at the
//! end of each stage of the cycle, in [`Stage`] order (a stage a cycle does not run gets no lap,
//! so its time goes to the next lap). [`StageTimes`] is the record a caller reads after the
//! step: the time of each stage, from any counter that wraps at 2³² (a SysTick turned into an
//! up-counter, a hardware timer, an instruction counter).

/// The stages of one control cycle, in the order [`crate::Controller::step`] runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Stage {
    /// The frame gate (finite, in range, sequence and timestamp, object jumps).
    Gate = 0,
    /// The cycle view: forward kinematics of both arms, grasp points and targets.
    View = 1,
    /// The task's hooks before the phase machine (its scripted stages, candidate checks).
    Hooks = 2,
    /// The phase machine; an arm entering a phase starts its line (IK starts, line checks).
    Phases = 3,
    /// The policies, on decision cycles (observation, normalisation, MLP, action).
    Policies = 4,
    /// The task's base command (box task).
    Base = 5,
    /// The proposals: one IK solve per arm on a line, or the policy's increment; grippers.
    Lines = 6,
    /// The safety filter's assembly: bounds, link frames, proximity pairs, barrier rows.
    Assembly = 7,
    /// The safety filter's QP (warm-started Goldfarb-Idnani) and its output.
    Qp = 8,
    /// The command frame (and the wheel command rebuilt from the safe twist).
    Command = 9,
}

/// Number of [`Stage`]s.
pub const STAGES: usize = 10;

impl Stage {
    /// Every stage, in cycle order.
    pub const ALL: [Stage; STAGES] = [
        Stage::Gate,
        Stage::View,
        Stage::Hooks,
        Stage::Phases,
        Stage::Policies,
        Stage::Base,
        Stage::Lines,
        Stage::Assembly,
        Stage::Qp,
        Stage::Command,
    ];

    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Gate => "gate",
            Stage::View => "fk view",
            Stage::Hooks => "task hooks",
            Stage::Phases => "phases/ik starts",
            Stage::Policies => "policies",
            Stage::Base => "base",
            Stage::Lines => "ik lines",
            Stage::Assembly => "filter assembly",
            Stage::Qp => "qp",
            Stage::Command => "command",
        }
    }

    /// The stage's index in [`Stage::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Told the end of each stage of a cycle.
pub trait StageClock {
    /// `stage` has just ended.
    fn lap(&mut self, stage: Stage);
}

/// The clock of an unobserved cycle: laps are nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoClock;

impl StageClock for NoClock {
    #[inline(always)]
    fn lap(&mut self, _stage: Stage) {}
}

/// Each stage's time in one cycle, from the caller's counter `now` (wrapping at 2³²;
/// differences are taken with `wrapping_sub`, so an up-counter is needed).
#[derive(Clone, Copy, Debug)]
pub struct StageTimes<F> {
    now: F,
    last: u32,
    /// Time per stage, indexed by [`Stage::index`].
    pub ticks: [u32; STAGES],
}

impl<F: FnMut() -> u32> StageTimes<F> {
    /// A record whose first stage starts now.
    pub fn start(mut now: F) -> Self {
        let last = now();
        StageTimes { now, last, ticks: [0; STAGES] }
    }

    /// Starts the next cycle: the times to zero, the first stage from now.
    pub fn restart(&mut self) {
        self.ticks = [0; STAGES];
        self.last = (self.now)();
    }

    /// All stages together.
    pub fn total(&self) -> u32 {
        self.ticks.iter().fold(0u32, |a, &t| a.wrapping_add(t))
    }

    /// The stage that took longest (the first of equals).
    pub fn longest(&self) -> Stage {
        let mut best = Stage::Gate;
        for (stage, &t) in Stage::ALL.iter().zip(self.ticks.iter()) {
            if t > self.ticks.get(best.index()).copied().unwrap_or(0) {
                best = *stage;
            }
        }
        best
    }
}

impl<F: FnMut() -> u32> StageClock for StageTimes<F> {
    #[inline]
    fn lap(&mut self, stage: Stage) {
        let t = (self.now)();
        if let Some(slot) = self.ticks.get_mut(stage.index()) {
            *slot = slot.wrapping_add(t.wrapping_sub(self.last));
        }
        self.last = t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_go_to_their_stages() {
        let mut t = 0u32;
        let mut times = StageTimes::start(|| {
            t = t.wrapping_add(5);
            t
        });
        times.lap(Stage::Gate);
        times.lap(Stage::Qp);
        times.lap(Stage::Qp);
        assert_eq!(times.ticks[Stage::Gate.index()], 5);
        assert_eq!(times.ticks[Stage::Qp.index()], 10);
        assert_eq!(times.total(), 15);
        assert_eq!(times.longest(), Stage::Qp);
        times.restart();
        assert_eq!(times.total(), 0);
    }

    #[test]
    fn stages_are_in_order() {
        for (k, s) in Stage::ALL.iter().enumerate() {
            assert_eq!(s.index(), k);
        }
    }
}
