//! The frame gate: the first stage of the cycle. A [`SensorFrame`] goes in; a
//! [`CheckedFrame`] comes out only when every check passed, else the fault bits (the cycle
//! then answers with the hold command). The rest of the cycle takes a [`CheckedFrame`], so it
//! cannot read a frame the gate has not passed.
//!
//! # Rules
//!
//! Content checks judge the frame alone:
//!
//! | fault | refused when |
//! |---|---|
//! | [`Faults::NON_FINITE_INPUT`] | any number is NaN or infinite |
//! | [`Faults::JOINT_OUT_OF_RANGE`] | a joint angle is more than [`JOINT_RANGE_SLACK_RAD`] outside its limits |
//! | [`Faults::JOINT_SPEED_IMPLAUSIBLE`] | a joint speed is over [`MAX_JOINT_SPEED_FACTOR`] × the joint's speed limit |
//! | [`Faults::BAD_OBSTACLE`] | `obstacle_count` > [`FRAME_OBSTACLES`], or a used obstacle has a negative half extent |
//!
//! Order checks judge the frame as the successor of the *reference*: the last frame accepted,
//! or refused for an object jump alone (`d` = sequence steps, RFC 1982 serial arithmetic:
//! `seq.wrapping_sub(ref) as i32`, so the `u32` counter may wrap; `gap` = timestamp advance;
//! `T` = the control period):
//!
//! | fault | refused when |
//! |---|---|
//! | [`Faults::SEQUENCE_NOT_INCREASING`] | `d <= 0` (repeated, older, or more than 2³¹ ahead) |
//! | [`Faults::STALE_TIMESTAMP`] | `gap <= 0` |
//! | [`Faults::SEQUENCE_JUMP`] | `d > gap / T + 1` (`/` rounds down): more frames than the time allows |
//! | [`Faults::TIMESTAMP_JUMP`] | `gap > ` [`MAX_FRAME_GAP_PERIODS`] `· T` (frames missed, or a clock glitch) |
//! | [`Faults::OBJECT_JUMP`] | an object moved over [`MAX_OBJECT_SPEED_M_S`] `· gap +` [`OBJECT_JUMP_SLACK_M`] |
//!
//! What each outcome does to the gate's state:
//!
//! | frame | command | reference | re-anchor run |
//! |---|---|---|---|
//! | no fault | the cycle runs | becomes this frame | cleared |
//! | any content fault | hold, this cycle | kept | kept (such a frame is no evidence either way) |
//! | [`Faults::OBJECT_JUMP`] alone, no run reached | hold, this cycle | becomes this frame (its sequence and time passed) | cleared |
//! | other order faults, run < [`REANCHOR_FRAMES`] | hold, this cycle | kept | this frame extends the run if it is a fault-free successor of the run's last frame, else starts a new run of 1 |
//! | any order faults, the run reaches [`REANCHOR_FRAMES`] (2) | the cycle runs | becomes this frame (re-anchor) | cleared |
//! | the first frame after [`FrameGate::reset`], no content fault | the cycle runs | becomes this frame | cleared |
//!
//! Nothing latches: every fault here holds for one cycle. Only a frame whose sequence number
//! and time passed moves the reference, so no single frame moves it more than
//! [`MAX_FRAME_GAP_PERIODS`] periods (and 4 sequence steps) past the last. The object test so
//! compares successive frames, as the gate did before it counted runs and as the simulator's
//! dynamic episodes need (their one-frame object pops are held for two cycles, pinned by the
//! shipped bundles' command hashes): an object glitched in one frame costs that frame and the
//! next, whose objects jump back. The bounds that follow (tested in
//! `controller/tests/frame_gate.rs`):
//! - after the last bad frame, the second correct frame is accepted at the latest (a correct
//!   frame is refused only for order, and two correct frames in a row form a run); so one bad
//!   frame of any kind costs at most 2 held cycles: 2 for an object glitch, 1 for the rest;
//! - a real gap of 3 or more lost frames is [`Faults::TIMESTAMP_JUMP`] for the first frame
//!   after it (one cycle), then the stream is accepted again; 1 or 2 lost frames pass;
//! - an object that really jumped, and a wrong reference (the first frame after a reset
//!   carried a glitched sequence number or timestamp), cost one held cycle the same way;
//! - what no gate can tell from a stream: 2 or more consecutive bad frames that are each
//!   other's successors (a replayed stretch) are a stream, and accepted.

use core::num::NonZeroU64;

use crate::frames::{FRAME_OBSTACLES, Faults, SensorFrame};
use crate::task::predicates::distance;
use marc_ik::ArmModel;

/// Fastest an object may move between two frames before the frame is refused, m/s (a held
/// object moves with the gripper, well below this).
pub const MAX_OBJECT_SPEED_M_S: f32 = 3.0;
/// Slack on the object-jump test for perception noise, m.
pub const OBJECT_JUMP_SLACK_M: f32 = 0.02;
/// A measured joint angle this far outside its limits is a sensor fault, rad.
pub const JOINT_RANGE_SLACK_RAD: f32 = 0.05;
/// A measured joint speed above this multiple of the joint's speed limit is a sensor fault:
/// the drives cannot reach it. 2 leaves room for servo overshoot and differentiated encoder
/// noise (the simulator's frames in the shipped bundles' episodes reach 1.0, never more).
pub const MAX_JOINT_SPEED_FACTOR: f32 = 2.0;
/// Most control periods between two frames before it counts as a jump.
pub const MAX_FRAME_GAP_PERIODS: u64 = 3;
/// Consecutive frames, each refused only for order and each a fault-free successor of the one
/// before, after which the gate re-anchors on the last of them. 2, the least that a lone
/// glitched frame cannot meet: a real gap costs one held cycle, and one bad frame of any kind
/// at most 2. 3 would also refuse a consistent pair of bad frames, at a second held cycle for
/// every real gap and a 3-cycle worst case.
pub const REANCHOR_FRAMES: u8 = 2;
/// Sequence steps a frame may lead the periods elapsed by (timestamp jitter), frames.
const SEQUENCE_LEAD_FRAMES: u64 = 1;

/// The gate's faults of the frame alone (its content).
pub const CONTENT_FAULTS: Faults = Faults(
    Faults::NON_FINITE_INPUT.0
        | Faults::JOINT_OUT_OF_RANGE.0
        | Faults::JOINT_SPEED_IMPLAUSIBLE.0
        | Faults::BAD_OBSTACLE.0,
);
/// The gate's faults of the frame against the reference (its order).
pub const ORDER_FAULTS: Faults = Faults(
    Faults::SEQUENCE_NOT_INCREASING.0
        | Faults::STALE_TIMESTAMP.0
        | Faults::SEQUENCE_JUMP.0
        | Faults::TIMESTAMP_JUMP.0
        | Faults::OBJECT_JUMP.0,
);
/// Every bit the gate can set.
pub const GATE_FAULTS: Faults = CONTENT_FAULTS.union(ORDER_FAULTS);

/// A sensor frame the gate has passed: finite, in range, in order. Only
/// [`FrameGate::check`] makes one.
#[derive(Clone, Copy, Debug)]
pub struct CheckedFrame<'f> {
    frame: &'f SensorFrame,
}

impl<'f> CheckedFrame<'f> {
    /// The checked data.
    pub fn get(&self) -> &'f SensorFrame {
        self.frame
    }
}

/// A frame's facts that its successor is checked against.
#[derive(Clone, Copy, Debug)]
struct Anchor {
    sequence: u32,
    timestamp_us: u64,
    objects: [[f32; 3]; 2],
}

impl Anchor {
    fn of(frame: &SensorFrame) -> Self {
        Anchor {
            sequence: frame.sequence,
            timestamp_us: frame.timestamp_us,
            objects: frame.objects.map(|o| o.position),
        }
    }

    /// The order faults of `frame` as the next frame after this one, at control period
    /// `period_us` (µs); the object test only for a `finite` frame in time.
    fn successor_faults(&self, frame: &SensorFrame, period_us: NonZeroU64, finite: bool) -> Faults {
        let mut f = Faults::NONE;
        // RFC 1982: the step is positive when `frame` is less than 2³¹ ahead, across the wrap.
        let steps = frame.sequence.wrapping_sub(self.sequence) as i32;
        if steps <= 0 {
            f = f.union(Faults::SEQUENCE_NOT_INCREASING);
        }
        if frame.timestamp_us <= self.timestamp_us {
            return f.union(Faults::STALE_TIMESTAMP);
        }
        let gap_us = frame.timestamp_us - self.timestamp_us;
        let most_steps = (gap_us / period_us).saturating_add(SEQUENCE_LEAD_FRAMES);
        if steps > 0 && steps as u64 > most_steps {
            f = f.union(Faults::SEQUENCE_JUMP);
        }
        if gap_us > MAX_FRAME_GAP_PERIODS.saturating_mul(period_us.get()) {
            return f.union(Faults::TIMESTAMP_JUMP);
        }
        let allowed = MAX_OBJECT_SPEED_M_S * gap_us as f32 * 1e-6 + OBJECT_JUMP_SLACK_M;
        let jumped = frame
            .objects
            .iter()
            .zip(self.objects.iter())
            .any(|(o, p)| !(distance(&o.position, p) <= allowed));
        if jumped && finite { f.union(Faults::OBJECT_JUMP) } else { f }
    }
}

/// The frames refused for their sequence number or time since the last reference, each the
/// successor of the one before: the evidence for re-anchoring.
#[derive(Clone, Copy, Debug)]
struct Run {
    last: Anchor,
    frames: u8,
}

/// The gate's state: the reference frame (none after a reset) and the re-anchor run.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameGate {
    reference: Option<Anchor>,
    run: Option<Run>,
}

impl FrameGate {
    /// Forgets the reference and the run: the next frame is checked on its own.
    pub fn reset(&mut self) {
        *self = FrameGate::default();
    }

    /// Checks `frame` for arms `arms` at control period `dt` (s): the checked frame, or every
    /// fault found.
    pub fn check<'f>(
        &mut self,
        frame: &'f SensorFrame,
        arms: &[ArmModel<f32>; 2],
        dt: f32,
    ) -> Result<CheckedFrame<'f>, Faults> {
        let period_us = NonZeroU64::new((dt * 1e6) as u64).unwrap_or(NonZeroU64::MIN);
        let content = content_faults(frame, arms);
        let finite = !content.contains(Faults::NON_FINITE_INPUT);
        let order = match &self.reference {
            Some(reference) => reference.successor_faults(frame, period_us, finite),
            None => Faults::NONE,
        };
        let faults = content.union(order);
        if !content.is_empty() {
            return Err(faults);
        }
        if !order.is_empty() {
            let frames = match self.run {
                Some(run) if run.last.successor_faults(frame, period_us, true).is_empty() => {
                    run.frames.saturating_add(1)
                }
                _ => 1,
            };
            if frames < REANCHOR_FRAMES {
                if order == Faults::OBJECT_JUMP {
                    // In sequence and time: the next frame follows this one, and its objects
                    // are compared with these (successive frames; see the module docs).
                    self.reference = Some(Anchor::of(frame));
                    self.run = None;
                } else {
                    self.run = Some(Run { last: Anchor::of(frame), frames });
                }
                return Err(faults);
            }
        }
        self.reference = Some(Anchor::of(frame));
        self.run = None;
        Ok(CheckedFrame { frame })
    }
}

/// The faults of `frame` on its own (numbers, joint angles and speeds, obstacles).
fn content_faults(frame: &SensorFrame, arms: &[ArmModel<f32>; 2]) -> Faults {
    let mut f = Faults::NONE;
    let finite = frame
        .arm_q
        .iter()
        .flatten()
        .chain(frame.arm_qdot.iter().flatten())
        .chain(frame.wheels.iter())
        .chain(frame.objects.iter().flat_map(|o| o.position.iter().chain(o.rotation.iter())))
        .chain(frame.targets.iter().flatten())
        .chain(
            frame
                .obstacles
                .iter()
                .flat_map(|o| o.center.iter().chain(o.half_extents.iter()).chain(core::iter::once(&o.yaw))),
        )
        .all(|x| x.is_finite());
    if !finite {
        f = f.union(Faults::NON_FINITE_INPUT);
    }
    for (arm, (q, qdot)) in arms.iter().zip(frame.arm_q.iter().zip(frame.arm_qdot.iter())) {
        let out = q
            .iter()
            .zip(arm.lower_limits().iter().zip(arm.upper_limits().iter()))
            .any(|(&x, (&lo, &hi))| x < lo - JOINT_RANGE_SLACK_RAD || x > hi + JOINT_RANGE_SLACK_RAD);
        if out {
            f = f.union(Faults::JOINT_OUT_OF_RANGE);
        }
        // NaN compares false (that is NON_FINITE_INPUT's); an infinite speed is both.
        let too_fast = qdot
            .iter()
            .zip(arm.speed_limits().iter())
            .any(|(&v, &limit)| v.abs() > MAX_JOINT_SPEED_FACTOR * limit);
        if too_fast {
            f = f.union(Faults::JOINT_SPEED_IMPLAUSIBLE);
        }
    }
    let count = frame.obstacle_count as usize;
    if count > FRAME_OBSTACLES
        || frame.obstacles.iter().take(count).any(|o| o.half_extents.iter().any(|&h| !(h >= 0.0)))
    {
        f = f.union(Faults::BAD_OBSTACLE);
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use marc_ik::{LEFT_ARM, RIGHT_ARM};

    const PERIOD_S: f32 = 0.01;
    const PERIOD_US: u64 = 10_000;

    fn arms() -> [ArmModel<f32>; 2] {
        [ArmModel::new(&LEFT_ARM).expect("arm"), ArmModel::new(&RIGHT_ARM).expect("arm")]
    }

    /// Frame `k` of a correct stream starting at sequence `first` (wrapping).
    fn frame(first: u32, k: u32) -> SensorFrame {
        SensorFrame {
            sequence: first.wrapping_add(k),
            timestamp_us: 1_000_000 + u64::from(k) * PERIOD_US,
            ..SensorFrame::default()
        }
    }

    /// Feeds `frames` to `gate`: each one's faults (`NONE` when accepted).
    fn feed<const N: usize>(gate: &mut FrameGate, frames: [SensorFrame; N]) -> [Faults; N] {
        let arms = arms();
        frames.map(|f| match gate.check(&f, &arms, PERIOD_S) {
            Ok(_) => Faults::NONE,
            Err(faults) => faults,
        })
    }

    /// A gate that has accepted frame 0 of the stream from `first`.
    fn anchored(first: u32) -> FrameGate {
        let mut gate = FrameGate::default();
        assert_eq!(feed(&mut gate, [frame(first, 0)]), [Faults::NONE]);
        gate
    }

    #[test]
    fn sequence_numbers_wrap_past_u32_max() {
        let first = u32::MAX - 2;
        let mut gate = anchored(first);
        let stream = [1, 2, 3, 4, 5].map(|k| frame(first, k));
        assert_eq!(stream.map(|f| f.sequence), [u32::MAX - 1, u32::MAX, 0, 1, 2]);
        assert_eq!(feed(&mut gate, stream), [Faults::NONE; 5]);
        // Behind across the wrap is still behind.
        let mut old = frame(first, 6);
        old.sequence = u32::MAX;
        assert_eq!(feed(&mut gate, [old, frame(first, 7)]), [Faults::SEQUENCE_NOT_INCREASING, Faults::NONE]);
    }

    #[test]
    fn one_frame_far_ahead_or_behind_does_not_move_the_reference() {
        type Edit = fn(&mut SensorFrame);
        let edits: [(Edit, Faults); 6] = [
            (|f| f.sequence = f.sequence.wrapping_add(1_000_000), Faults::SEQUENCE_JUMP),
            (|f| f.sequence = f.sequence.wrapping_add(1 << 31), Faults::SEQUENCE_NOT_INCREASING),
            (|f| f.sequence = f.sequence.wrapping_sub(5), Faults::SEQUENCE_NOT_INCREASING),
            (|f| f.timestamp_us += 3_600_000_000, Faults::TIMESTAMP_JUMP),
            (|f| f.timestamp_us = u64::MAX, Faults::TIMESTAMP_JUMP),
            (|f| f.timestamp_us -= 50_000, Faults::STALE_TIMESTAMP),
        ];
        for (edit, fault) in edits {
            let mut gate = anchored(7);
            let mut bad = frame(7, 1);
            edit(&mut bad);
            let seen = feed(&mut gate, [bad, frame(7, 2), frame(7, 3)]);
            assert_eq!(seen, [fault, Faults::NONE, Faults::NONE], "{bad:?}");
        }
    }

    #[test]
    fn a_real_gap_holds_one_cycle_then_re_anchors() {
        let mut gate = anchored(1);
        let resumed = [21, 22, 23].map(|k| frame(1, k));
        assert_eq!(feed(&mut gate, resumed), [Faults::TIMESTAMP_JUMP, Faults::NONE, Faults::NONE]);
        let resumed = [24, 25, 28, 29].map(|k| frame(1, k));
        assert_eq!(feed(&mut gate, resumed), [Faults::NONE; 4], "2 frames lost: a gap of 3 periods");
    }

    #[test]
    fn a_wrong_first_frame_is_replaced_by_the_stream() {
        let mut gate = FrameGate::default();
        let mut wrong = frame(1, 0);
        wrong.sequence = 4_000_000_000;
        wrong.timestamp_us = 1 << 60;
        let seen = feed(&mut gate, [wrong, frame(1, 1), frame(1, 2), frame(1, 3)]);
        assert_eq!(seen[0], Faults::NONE, "nothing to compare the first frame with");
        assert_eq!(seen[1], Faults::STALE_TIMESTAMP);
        assert_eq!(seen[2..], [Faults::NONE; 2]);
    }

    #[test]
    fn a_run_must_be_consecutive_successors() {
        let mut gate = anchored(1);
        // Three frames far ahead, but not successors of each other: no re-anchor.
        let mut scattered = [frame(1, 1000), frame(1, 900), frame(1, 2000)];
        scattered[1].sequence = scattered[0].sequence + 1;
        let seen = feed(&mut gate, scattered);
        assert!(seen.iter().all(|f| f.contains(Faults::TIMESTAMP_JUMP)), "{seen:?}");
        assert_eq!(feed(&mut gate, [frame(1, 2)]), [Faults::NONE]);
        // A frame with a content fault inside a run neither counts nor breaks it.
        let mut nan = frame(1, 502);
        nan.wheels[3] = f32::NAN;
        let seen = feed(&mut gate, [frame(1, 501), nan, frame(1, 503), frame(1, 504)]);
        let jump = Faults::TIMESTAMP_JUMP;
        assert_eq!(seen, [jump, jump.union(Faults::NON_FINITE_INPUT), Faults::NONE, Faults::NONE]);
    }

    #[test]
    fn joint_speeds_beyond_the_stated_multiple_are_refused() {
        let arms = arms();
        for (side, arm) in arms.iter().enumerate() {
            for (j, &limit) in arm.speed_limits().iter().enumerate() {
                let mut gate = anchored(1);
                let mut at = frame(1, 1);
                at.arm_qdot[side][j] = -MAX_JOINT_SPEED_FACTOR * limit;
                let mut over = frame(1, 2);
                over.arm_qdot[side][j] = MAX_JOINT_SPEED_FACTOR * limit * 1.001;
                let mut huge = frame(1, 3);
                huge.arm_qdot[side][j] = 1e30;
                let seen = feed(&mut gate, [at, over, huge, frame(1, 4)]);
                let fast = Faults::JOINT_SPEED_IMPLAUSIBLE;
                assert_eq!(seen, [Faults::NONE, fast, fast, Faults::NONE], "arm {side} joint {j}");
            }
        }
    }

    #[test]
    fn an_object_that_really_moved_is_accepted_after_the_run() {
        let mut gate = anchored(1);
        let moved = |k| {
            let mut f = frame(1, k);
            f.objects[1].position[0] = 0.3;
            f
        };
        let seen = feed(&mut gate, [moved(1), moved(2), moved(3)]);
        assert_eq!(seen, [Faults::OBJECT_JUMP, Faults::NONE, Faults::NONE]);
        // A lone glitch of an object costs its frame and the next: the object test compares
        // successive frames in time.
        let mut glitch = moved(4);
        glitch.objects[0].position[2] = -5.0;
        let seen = feed(&mut gate, [glitch, moved(5), moved(6)]);
        assert_eq!(seen, [Faults::OBJECT_JUMP, Faults::OBJECT_JUMP, Faults::NONE]);
        // A frame refused for its time does not move the reference, objects included.
        let mut late = moved(7);
        late.timestamp_us += 1_000_000;
        late.objects[0].position[2] = -5.0;
        let seen = feed(&mut gate, [late, moved(8)]);
        assert_eq!(seen, [Faults::TIMESTAMP_JUMP, Faults::NONE]);
    }
}
