//! [`IkLine`]: a straight Cartesian line of the fingertip frame, or a joint-space move,
//! followed one control cycle at a time.

use nalgebra::Vector3;

use crate::motion::MotionLimits;
use marc_ik::pose::{Pose, pose};
use marc_ik::{ARM_DOF, ToolFrame};

/// Longest IK line, control cycles (bounds the line's duration whatever the geometry).
pub const MAX_LINE_CYCLES: u32 = 100_000;
/// Cycles an IK line waits at its goal for the fingertips to arrive (1 s at 100 Hz).
pub const LINE_SETTLE_CYCLES: u32 = 100;
/// Fastest measured joint speed at which an arm at the end of an IK line counts as at rest,
/// rad/s (a 1 m lever then moves its fingertips under 3 cm/s).
pub const SETTLED_JOINT_SPEED_RAD_S: f32 = 0.03;

/// A straight Cartesian line of the fingertip frame (or a joint-space move), followed by IK one
/// cycle at a time.
#[derive(Clone, Copy, Debug)]
pub struct IkLine {
    /// Fingertip pose where the line starts (base frame).
    pub start: Pose<f32>,
    /// Fingertip pose where it ends.
    pub goal: Pose<f32>,
    /// Cycles the whole line takes.
    pub cycles: u32,
    /// Cycles done.
    pub done: u32,
    /// A joint-space move instead of a Cartesian line: the joints go from the first
    /// configuration to the second (whose fingertip pose is `goal`) in `cycles` equal steps.
    pub joints: Option<([f32; ARM_DOF], [f32; ARM_DOF])>,
    /// The end of this line ends the phase (the last or only line of a move). A stage of a
    /// move made of several (a pre-grasp rise, a hold while a candidate is checked) does not:
    /// the task hands it over to its next stage instead.
    pub ends_phase: bool,
}

impl IkLine {
    /// A line at `speed_m_s` (m/s) that also turns the fingertip frame no faster than
    /// `turn_speed_rad_s` (rad/s) where that is given.
    pub fn new(
        start: Pose<f32>,
        goal: Pose<f32>,
        speed_m_s: f32,
        turn_speed_rad_s: Option<f32>,
        dt: f32,
    ) -> Self {
        let length = (goal.translation.vector - start.translation.vector).norm();
        let per_cycle = speed_m_s * dt;
        let by_length = if per_cycle > 0.0 { length / per_cycle } else { 1.0 };
        let by_turn = match turn_speed_rad_s {
            Some(speed) if speed * dt > 0.0 => marc_ik::path::turn_angle(&start, &goal) / (speed * dt),
            _ => 0.0,
        };
        let cycles = if by_length.is_finite() && by_turn.is_finite() {
            libm::ceilf(by_length.max(by_turn))
        } else {
            1.0
        };
        let cycles = if cycles >= 1.0 && cycles <= MAX_LINE_CYCLES as f32 { cycles as u32 } else { 1 };
        IkLine { start, goal, cycles, done: 0, joints: None, ends_phase: true }
    }

    /// A joint-space move from `q0` to `q1` (fingertips from `start` to `goal`), each joint at
    /// most at `fraction` of its speed limit `vmax`.
    pub fn joint_move(
        start: Pose<f32>,
        goal: Pose<f32>,
        q0: [f32; ARM_DOF],
        q1: [f32; ARM_DOF],
        vmax: &[f32; ARM_DOF],
        fraction: f32,
        dt: f32,
    ) -> Self {
        let mut longest = 0.0f32;
        for ((&a, &b), &v) in q0.iter().zip(q1.iter()).zip(vmax.iter()) {
            let per_cycle = v * fraction * dt;
            if per_cycle > 0.0 {
                longest = longest.max(libm::fabsf(b - a) / per_cycle);
            }
        }
        let cycles = libm::ceilf(longest);
        let cycles = if cycles >= 1.0 && cycles <= MAX_LINE_CYCLES as f32 { cycles as u32 } else { 1 };
        IkLine { start, goal, cycles, done: 0, joints: Some((q0, q1)), ends_phase: true }
    }

    /// The straight line at the IK speed from `from` to the point `to`, the rotation kept.
    pub fn to_point(from: &Pose<f32>, to: [f32; 3], m: &MotionLimits<'_>) -> Self {
        let [x, y, z] = to;
        let goal = pose(*from.rotation.matrix(), Vector3::new(x, y, z));
        IkLine::new(*from, goal, m.ik_speed_m_s, None, m.dt)
    }

    /// The arm holding where it is (a line of no length) as a stage of a longer move: the
    /// task checks its next candidate meanwhile.
    pub fn hold_stage(at: &Pose<f32>, m: &MotionLimits<'_>) -> Self {
        let mut hold = IkLine::new(*at, *at, m.ik_speed_m_s, None, m.dt);
        hold.ends_phase = false;
        hold
    }

    /// This line as a stage of a longer move (its end does not end the phase).
    pub fn as_stage(mut self) -> Self {
        self.ends_phase = false;
        self
    }

    /// The reference has reached the goal and the fingertips have followed it there (within
    /// half of `tolerance`, m) and come to rest (every measured joint speed in `arm_qdot` under
    /// [`SETTLED_JOINT_SPEED_RAD_S`]), or [`LINE_SETTLE_CYCLES`] more cycles have passed, and
    /// this line ends the phase. A filter that slows the arm must not end the line (and open
    /// the gripper) short of its goal, and a gripper that opens on the move throws what it held.
    pub fn finished(&self, tip: &Vector3<f32>, arm_qdot: &[f32; ARM_DOF], tolerance: f32) -> bool {
        self.ends_phase && self.arrived(tip, arm_qdot, tolerance)
    }

    /// [`Self::finished`] for any line, a stage of a longer move included.
    pub fn arrived(&self, tip: &Vector3<f32>, arm_qdot: &[f32; ARM_DOF], tolerance: f32) -> bool {
        let arrived = (tip - self.goal.translation.vector).norm() < 0.5 * tolerance;
        let settled = arm_qdot.iter().all(|v| v.abs() < SETTLED_JOINT_SPEED_RAD_S);
        self.done >= self.cycles
            && ((arrived && settled) || self.done >= self.cycles.saturating_add(LINE_SETTLE_CYCLES))
    }

    /// One cycle along the line from the arm at `q_now`: the joint velocities (rad/s) that take
    /// it to the line's next point in one control period, or `None` when the IK has no
    /// in-limit solution there (the caller holds the arm and reports the fault).
    pub fn advance(
        &mut self,
        arm: &marc_ik::ArmModel<f32>,
        q_now: &[f32; ARM_DOF],
        dt: f32,
    ) -> Option<[f32; ARM_DOF]> {
        if self.done < self.cycles.saturating_add(LINE_SETTLE_CYCLES) {
            self.done += 1;
        }
        let s = self.done.min(self.cycles) as f32 / self.cycles as f32;
        let mut proposal = [0.0f32; ARM_DOF];
        if let Some((q0, q1)) = self.joints {
            for (((v, &a), &b), &q) in proposal.iter_mut().zip(q0.iter()).zip(q1.iter()).zip(q_now.iter()) {
                *v = (a + (b - a) * s - q) / dt;
            }
            return Some(proposal);
        }
        let goal = marc_ik::path::interpolate_pose(&self.start, &self.goal, s);
        match arm.solve_nearest(&goal, ToolFrame::Fingertips, q_now) {
            Ok(sol) if sol.within_limits => {
                for ((v, &qd), &q) in proposal.iter_mut().zip(sol.q.iter()).zip(q_now.iter()) {
                    *v = (qd - q) / dt;
                }
                Some(proposal)
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotation(axis: [f32; 3], angle: f32) -> nalgebra::Rotation3<f32> {
        let k = Vector3::from(axis).normalize();
        nalgebra::Rotation3::from_matrix_unchecked(marc_ik::pose::rot_axis(&k, angle))
    }

    #[test]
    fn a_bounded_turn_slows_a_short_line() {
        let dt = 0.01;
        let start = Pose::identity();
        let goal =
            Pose::from_parts(nalgebra::Translation3::new(0.01, 0.0, 0.0), rotation([1.0, 0.0, 0.0], 1.0));
        // 1 cm at 0.1 m/s: 10 cycles; turning 1 rad at 0.5 rad/s takes 2 s, 200 cycles.
        assert_eq!(IkLine::new(start, goal, 0.1, None, dt).cycles, 10);
        let bounded = IkLine::new(start, goal, 0.1, Some(0.5), dt).cycles;
        assert!((200..=201).contains(&bounded), "{bounded}");
        // A long line is bound by its length, not its turn.
        let far = Pose::from_parts(nalgebra::Translation3::new(0.5, 0.0, 0.0), goal.rotation);
        assert_eq!(IkLine::new(start, far, 0.1, Some(0.5), dt).cycles, 500);
    }

    #[test]
    fn a_stage_arrives_but_never_finishes_the_phase() {
        let start = Pose::identity();
        let mut line = IkLine::new(start, start, 0.1, None, 0.01).as_stage();
        line.done = line.cycles;
        let tip = Vector3::zeros();
        assert!(line.arrived(&tip, &[0.0; ARM_DOF], 0.01));
        assert!(!line.finished(&tip, &[0.0; ARM_DOF], 0.01));
        line.ends_phase = true;
        assert!(line.finished(&tip, &[0.0; ARM_DOF], 0.01));
    }
}
