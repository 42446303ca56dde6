//! The frame gate: the first stage of the cycle. A [`SensorFrame`] goes in; a
//! [`CheckedFrame`] comes out only when every check passed, else the fault bits (the cycle
//! then answers with the hold command). The rest of the cycle takes a [`CheckedFrame`], so it
//! cannot read a frame the gate has not passed.
//!
//! The rules, in the order they are checked:
//! - every number finite ([`Faults::NON_FINITE_INPUT`]);
//! - each joint angle within its limits, give or take [`JOINT_RANGE_SLACK_RAD`]
//!   ([`Faults::JOINT_OUT_OF_RANGE`]);
//! - `obstacle_count` at most [`FRAME_OBSTACLES`], no negative half extent
//!   ([`Faults::BAD_OBSTACLE`]);
//! - against the reference (the last frame in order): sequence strictly increasing
//!   ([`Faults::SEQUENCE_NOT_INCREASING`]), timestamp advancing
//!   ([`Faults::STALE_TIMESTAMP`]) by at most [`MAX_FRAME_GAP_PERIODS`] control periods
//!   ([`Faults::TIMESTAMP_JUMP`]), and no object faster than [`MAX_OBJECT_SPEED_M_S`]
//!   ([`Faults::OBJECT_JUMP`]).
//!
//! A frame that is in order and finite becomes the reference for the next one even when it is
//! refused for a jump (its time or an object moved too far): the hold lasts one cycle and the
//! stream re-anchors, instead of every later frame jumping from a stale reference forever.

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
/// Most control periods between two frames before it counts as a jump.
pub const MAX_FRAME_GAP_PERIODS: u64 = 3;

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

/// The last accepted frame's facts, for the sequence, timestamp and jump checks.
#[derive(Clone, Copy, Debug)]
struct Reference {
    sequence: u32,
    timestamp_us: u64,
    objects: [[f32; 3]; 2],
}

/// The gate's state: the reference frame (none after a reset).
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameGate {
    reference: Option<Reference>,
}

impl FrameGate {
    /// Forgets the reference: the next frame is checked on its own.
    pub fn reset(&mut self) {
        self.reference = None;
    }

    /// Checks `frame` for arms `arms` at control period `dt` (s): the checked frame, or every
    /// fault found.
    pub fn check<'f>(
        &mut self,
        frame: &'f SensorFrame,
        arms: &[ArmModel<f32>; 2],
        dt: f32,
    ) -> Result<CheckedFrame<'f>, Faults> {
        let faults = self.faults(frame, arms, dt);
        let in_order =
            Faults::NON_FINITE_INPUT.union(Faults::SEQUENCE_NOT_INCREASING).union(Faults::STALE_TIMESTAMP);
        if !faults.contains(in_order) {
            self.reference = Some(Reference {
                sequence: frame.sequence,
                timestamp_us: frame.timestamp_us,
                objects: frame.objects.map(|o| o.position),
            });
        }
        if faults.forces_hold() { Err(faults) } else { Ok(CheckedFrame { frame }) }
    }

    /// Every bad thing about the frame, as fault bits.
    fn faults(&self, frame: &SensorFrame, arms: &[ArmModel<f32>; 2], dt: f32) -> Faults {
        let mut f = Faults::NONE;
        let finite =
            frame
                .arm_q
                .iter()
                .flatten()
                .chain(frame.arm_qdot.iter().flatten())
                .chain(frame.wheels.iter())
                .chain(frame.objects.iter().flat_map(|o| o.position.iter().chain(o.rotation.iter())))
                .chain(frame.targets.iter().flatten())
                .chain(frame.obstacles.iter().flat_map(|o| {
                    o.center.iter().chain(o.half_extents.iter()).chain(core::iter::once(&o.yaw))
                }))
                .all(|x| x.is_finite());
        if !finite {
            f = f.union(Faults::NON_FINITE_INPUT);
        }
        for (arm, q) in arms.iter().zip(frame.arm_q.iter()) {
            let out = q
                .iter()
                .zip(arm.lower_limits().iter().zip(arm.upper_limits().iter()))
                .any(|(&x, (&lo, &hi))| x < lo - JOINT_RANGE_SLACK_RAD || x > hi + JOINT_RANGE_SLACK_RAD);
            if out {
                f = f.union(Faults::JOINT_OUT_OF_RANGE);
            }
        }
        let count = frame.obstacle_count as usize;
        if count > FRAME_OBSTACLES
            || frame.obstacles.iter().take(count).any(|o| o.half_extents.iter().any(|&h| !(h >= 0.0)))
        {
            f = f.union(Faults::BAD_OBSTACLE);
        }
        if let Some(prev) = &self.reference {
            if frame.sequence <= prev.sequence {
                f = f.union(Faults::SEQUENCE_NOT_INCREASING);
            }
            if frame.timestamp_us <= prev.timestamp_us {
                f = f.union(Faults::STALE_TIMESTAMP);
            } else {
                let gap_us = frame.timestamp_us - prev.timestamp_us;
                let period_us = (dt * 1e6) as u64;
                if gap_us > MAX_FRAME_GAP_PERIODS.saturating_mul(period_us.max(1)) {
                    f = f.union(Faults::TIMESTAMP_JUMP);
                } else {
                    let allowed = MAX_OBJECT_SPEED_M_S * gap_us as f32 * 1e-6 + OBJECT_JUMP_SLACK_M;
                    let jumped = frame
                        .objects
                        .iter()
                        .zip(prev.objects.iter())
                        .any(|(o, p)| !(distance(&o.position, p) <= allowed));
                    if jumped && finite {
                        f = f.union(Faults::OBJECT_JUMP);
                    }
                }
            }
        }
        f
    }
}
