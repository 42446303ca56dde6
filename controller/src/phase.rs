//! The per-arm phase machine: who moves the arm this cycle, the policy or the analytic IK.
//!
//! ```text
//! tasks 1-2, and task 3's right arm after it received the bolt:
//!   Approach (policy) → Grasp (IK line, close) → Transport (policy) → Place (IK line)
//!   → Release (open) → Done
//! task 2:         the left arm backs off the plate after letting go: Release → Retreat (IK
//!                 line straight up) → Done; the right arm starts placing the bolt only once
//!                 the left arm is Done (the bolt goes into the plate's hole)
//! task 3, left:   Approach → Grasp → Transport (to the hand-over point) → HandOver (hold still
//!                 until the right arm has closed on the bolt) → Release → Done
//! task 3, right:  Approach → Receive (IK line to the bolt in the left gripper, close; only
//!                 while the left arm is in HandOver) → Transport (once the left gripper is
//!                 open and clear, joint 7 also turns the receive's roll back) → Place
//!                 → Release → Done
//! task 4, each:   Approach (policy to its handle) → Grasp → AwaitLift (until the other arm
//!                 has grasped too) → Lift (both arms, IK line up) → Done
//! any phase:      a fault → Hold (latched until the controller is reset)
//! ```
//!
//! [`next_phase`] is a pure function of the arm's [`PhaseRules`] (its task's data), the current
//! phase and this cycle's [`PhaseEvents`]: every transition is unit-tested below.

use crate::motion::IkLine;
use crate::task::spec::PhaseRules;
use marc_ik::ARM_DOF;

/// Which arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The left arm (+y).
    Left,
    /// The right arm (−y).
    Right,
}

impl Side {
    /// Both arms, left first.
    pub const ALL: [Side; 2] = [Side::Left, Side::Right];

    /// The other arm.
    pub const fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// This arm's entry of a `[left, right]` pair (no runtime index, so no bounds check).
    pub fn of<T>(self, pair: &[T; 2]) -> &T {
        let [left, right] = pair;
        match self {
            Side::Left => left,
            Side::Right => right,
        }
    }

    /// This arm's entry of a `[left, right]` pair, mutably.
    pub fn of_mut<T>(self, pair: &mut [T; 2]) -> &mut T {
        let [left, right] = pair;
        match self {
            Side::Left => left,
            Side::Right => right,
        }
    }

    /// The side of array index `index`: 0 left, any other right (the harness numbers arms 0
    /// and 1).
    pub const fn from_index(index: usize) -> Side {
        if index == 0 { Side::Left } else { Side::Right }
    }

    /// 0 for left, 1 for right (array index).
    pub const fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

/// What an arm is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The policy brings the gripper to its object (or handle).
    Approach,
    /// IK: straight line to the object, then close the gripper.
    Grasp,
    /// The policy carries the object towards its target (or the hand-over point).
    Transport,
    /// IK: straight line to the target.
    Place,
    /// Open the gripper.
    Release,
    /// Task 3, left arm: hold the bolt still at the hand-over point for the right arm.
    HandOver,
    /// Task 3, right arm: IK line to the bolt in the left gripper, then close.
    Receive,
    /// Task 4: holding a handle, waiting for the other arm to hold its handle.
    AwaitLift,
    /// Task 4: both arms lift the box along a vertical IK line.
    Lift,
    /// Task 2, left arm: after letting go of the plate, straight up off its handle (IK line),
    /// out of the way of the bolt going into the plate.
    Retreat,
    /// Finished.
    Done,
    /// Stopped after a fault: the command holds the arm where it is.
    Hold,
}

impl Phase {
    /// The policy moves the arm in this phase.
    pub const fn uses_policy(self) -> bool {
        matches!(self, Phase::Approach | Phase::Transport)
    }

    /// The analytic IK moves the arm along a straight line in this phase.
    pub const fn uses_ik(self) -> bool {
        matches!(self, Phase::Grasp | Phase::Place | Phase::Receive | Phase::Lift | Phase::Retreat)
    }

    /// The arm holds its object (the gripper is closed on it).
    pub const fn holds(self) -> bool {
        matches!(self, Phase::Transport | Phase::Place | Phase::HandOver | Phase::AwaitLift | Phase::Lift)
    }

    /// The phase of a [`code`](Self::code).
    pub const fn from_code(code: u8) -> Option<Phase> {
        Some(match code {
            0 => Phase::Approach,
            1 => Phase::Grasp,
            2 => Phase::Transport,
            3 => Phase::Place,
            4 => Phase::Release,
            5 => Phase::HandOver,
            6 => Phase::Receive,
            7 => Phase::AwaitLift,
            8 => Phase::Lift,
            9 => Phase::Done,
            10 => Phase::Hold,
            11 => Phase::Retreat,
            _ => return None,
        })
    }

    /// A stable code for the status and the wire.
    pub const fn code(self) -> u8 {
        match self {
            Phase::Approach => 0,
            Phase::Grasp => 1,
            Phase::Transport => 2,
            Phase::Place => 3,
            Phase::Release => 4,
            Phase::HandOver => 5,
            Phase::Receive => 6,
            Phase::AwaitLift => 7,
            Phase::Lift => 8,
            Phase::Done => 9,
            Phase::Hold => 10,
            Phase::Retreat => 11,
        }
    }
}

/// This cycle's facts about one arm, from the sensor frame and the phase's own progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseEvents {
    /// The gripper is within the hand-over distance of its object (or handle) and aligned:
    /// the paper's condition for handing over to IK.
    pub ready_for_ik: bool,
    /// The fingertips are within the hand-over distance of the target: the policy's transport
    /// is over, the IK place line takes the last part.
    pub near_target: bool,
    /// This phase's IK line has reached its end.
    pub line_done: bool,
    /// The gripper has finished closing or opening (its cycle count has elapsed).
    pub gripper_done: bool,
    /// The other arm's phase.
    pub partner: Phase,
    /// A fault this cycle that stops the arm.
    pub fault: bool,
}

/// The phase after this cycle, for an arm with the task's `rules`.
pub fn next_phase(rules: &PhaseRules, phase: Phase, ev: &PhaseEvents) -> Phase {
    if phase == Phase::Hold || ev.fault {
        return Phase::Hold;
    }
    match phase {
        Phase::Approach => {
            if !ev.ready_for_ik {
                Phase::Approach
            } else if rules.receives_from_partner {
                // Take the object while the other arm carries or offers it (training grants
                // the receipt wherever the other gripper holds it).
                if matches!(ev.partner, Phase::Transport | Phase::HandOver) {
                    Phase::Receive
                } else {
                    Phase::Approach
                }
            } else {
                Phase::Grasp
            }
        }
        Phase::Grasp => {
            if !(ev.line_done && ev.gripper_done) {
                Phase::Grasp
            } else if rules.lifts_with_partner {
                Phase::AwaitLift
            } else {
                Phase::Transport
            }
        }
        Phase::Receive => {
            if ev.line_done && ev.gripper_done {
                Phase::Transport
            } else {
                Phase::Receive
            }
        }
        Phase::Transport => {
            if rules.offers_to_partner {
                // Offer the object at the hand-over point, or hold still where it is as soon
                // as the other arm comes for it.
                if ev.near_target || ev.partner == Phase::Receive {
                    Phase::HandOver
                } else {
                    Phase::Transport
                }
            } else if ev.near_target && !(rules.places_after_partner && ev.partner != Phase::Done) {
                // Task 2's bolt goes into the plate's hole: it waits for the plate to lie on
                // the beam and the left arm to be out of the way (training grants the bolt's
                // placement only after the plate's, measured: bolts placed first, plates then
                // set down beside them).
                Phase::Place
            } else {
                Phase::Transport
            }
        }
        Phase::HandOver => {
            // The other arm holds the object once it is past Receive.
            if matches!(ev.partner, Phase::Transport | Phase::Place | Phase::Release | Phase::Done) {
                Phase::Release
            } else {
                Phase::HandOver
            }
        }
        Phase::Place => {
            if ev.line_done {
                Phase::Release
            } else {
                Phase::Place
            }
        }
        Phase::Release => {
            if !ev.gripper_done {
                Phase::Release
            } else if rules.retreats_after_release {
                Phase::Retreat
            } else {
                Phase::Done
            }
        }
        Phase::Retreat => {
            if ev.line_done {
                Phase::Done
            } else {
                Phase::Retreat
            }
        }
        Phase::AwaitLift => {
            if matches!(ev.partner, Phase::AwaitLift | Phase::Lift) {
                Phase::Lift
            } else {
                Phase::AwaitLift
            }
        }
        Phase::Lift => {
            if ev.line_done {
                Phase::Done
            } else {
                Phase::Lift
            }
        }
        Phase::Done => Phase::Done,
        Phase::Hold => Phase::Hold,
    }
}

/// One arm's state in the cycle, the same for every task (a task keeps its own beside it).
#[derive(Clone, Copy, Debug)]
pub struct ArmState {
    /// What the arm is doing.
    pub phase: Phase,
    /// The IK line it follows (IK phases, and task stages that move it).
    pub line: Option<IkLine>,
    /// Cycles since the gripper command last changed.
    pub gripper_cycles: u32,
    /// The gripper command.
    pub gripper_closed: bool,
    /// Joint increment decided by the policy for this decision step, rad.
    pub increment: [f32; ARM_DOF],
}

impl ArmState {
    /// At the start of the task.
    pub const START: ArmState = ArmState {
        phase: Phase::Approach,
        line: None,
        gripper_cycles: 0,
        gripper_closed: false,
        increment: [0.0; ARM_DOF],
    };

    /// Arm `side`'s events this cycle: `ready_for_ik` as the task decided, the target within
    /// `handover_distance_m` (m), its line finished within `place_tolerance_m` (m), its
    /// gripper done after `grasp_cycles`, the other arm's phase `partner`.
    pub fn events(
        &self,
        ready_for_ik: bool,
        near_target: bool,
        arm_qdot: &[f32; ARM_DOF],
        tip: &nalgebra::Vector3<f32>,
        params: &crate::bundle::PhaseParams,
        partner: Phase,
    ) -> PhaseEvents {
        PhaseEvents {
            ready_for_ik,
            near_target,
            line_done: self.line.is_some_and(|l| l.finished(tip, arm_qdot, params.place_tolerance_m)),
            // The gripper has been where the phase wants it (closed on the object in Grasp
            // and Receive, open in Release) for the grasp time: an open gripper that the
            // phase has not closed yet is not done, however long it has been open.
            gripper_done: self.gripper_cycles >= params.grasp_cycles as u32
                && self.gripper_closed == gripper_closed(self.phase, true),
            partner,
            fault: false,
        }
    }

    /// The gripper command after this cycle's phase and line: closed or open as the phase
    /// wants it (kept in Hold), the cycle count restarted when it changes.
    pub fn update_gripper(
        &mut self,
        tip: &nalgebra::Vector3<f32>,
        arm_qdot: &[f32; ARM_DOF],
        tolerance_m: f32,
    ) {
        let line_done = self.line.is_some_and(|l| l.finished(tip, arm_qdot, tolerance_m));
        let closed = if self.phase == Phase::Hold {
            self.gripper_closed
        } else {
            gripper_closed(self.phase, line_done)
        };
        if closed != self.gripper_closed {
            self.gripper_closed = closed;
            self.gripper_cycles = 0;
        } else {
            self.gripper_cycles = self.gripper_cycles.saturating_add(1);
        }
    }
}

/// The gripper command of a phase: closed (true) or open.
pub const fn gripper_closed(phase: Phase, line_done: bool) -> bool {
    match phase {
        // Close once the fingertips have arrived.
        Phase::Grasp | Phase::Receive => line_done,
        Phase::Transport | Phase::Place | Phase::HandOver | Phase::AwaitLift | Phase::Lift => true,
        Phase::Approach | Phase::Release | Phase::Retreat | Phase::Done => false,
        // Keep whatever it was: the controller holds the previous gripper command.
        Phase::Hold => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::TaskId;

    const ALL: [Phase; 12] = [
        Phase::Approach,
        Phase::Grasp,
        Phase::Transport,
        Phase::Place,
        Phase::Release,
        Phase::HandOver,
        Phase::Receive,
        Phase::AwaitLift,
        Phase::Lift,
        Phase::Done,
        Phase::Hold,
        Phase::Retreat,
    ];

    fn quiet() -> PhaseEvents {
        PhaseEvents {
            ready_for_ik: false,
            near_target: false,
            line_done: false,
            gripper_done: false,
            partner: Phase::Approach,
            fault: false,
        }
    }

    fn step(task: TaskId, side: Side, phase: Phase, edit: impl Fn(&mut PhaseEvents)) -> Phase {
        let mut ev = quiet();
        edit(&mut ev);
        next_phase(&task.spec().arm(side).rules, phase, &ev)
    }

    #[test]
    fn nothing_happens_without_an_event() {
        for task in TaskId::ALL {
            for side in [Side::Left, Side::Right] {
                for phase in ALL {
                    // AwaitLift and HandOver react to the partner; give them a partner that
                    // does not trigger them.
                    assert_eq!(step(task, side, phase, |_| {}), phase, "{task} {side:?} {phase:?}");
                }
            }
        }
    }

    #[test]
    fn a_fault_holds_from_every_phase_and_hold_is_latched() {
        for task in TaskId::ALL {
            for side in [Side::Left, Side::Right] {
                for phase in ALL {
                    assert_eq!(step(task, side, phase, |e| e.fault = true), Phase::Hold);
                }
                let everything = |e: &mut PhaseEvents| {
                    e.ready_for_ik = true;
                    e.near_target = true;
                    e.line_done = true;
                    e.gripper_done = true;
                    e.partner = Phase::Done;
                };
                assert_eq!(step(task, side, Phase::Hold, everything), Phase::Hold);
            }
        }
    }

    #[test]
    fn pick_and_place_sequence() {
        for task in [TaskId::BoltPickPlace, TaskId::BeamPlate] {
            for side in [Side::Left, Side::Right] {
                assert_eq!(step(task, side, Phase::Approach, |e| e.ready_for_ik = true), Phase::Grasp);
                assert_eq!(
                    step(task, side, Phase::Grasp, |e| e.line_done = true),
                    Phase::Grasp,
                    "still closing"
                );
                assert_eq!(
                    step(task, side, Phase::Grasp, |e| e.gripper_done = true),
                    Phase::Grasp,
                    "not there"
                );
                let grasped = |e: &mut PhaseEvents| {
                    e.line_done = true;
                    e.gripper_done = true;
                };
                assert_eq!(step(task, side, Phase::Grasp, grasped), Phase::Transport);
                let arrived = |e: &mut PhaseEvents| {
                    e.near_target = true;
                    e.partner = Phase::Done;
                };
                assert_eq!(step(task, side, Phase::Transport, arrived), Phase::Place);
                assert_eq!(step(task, side, Phase::Place, |e| e.line_done = true), Phase::Release);
                let released = step(task, side, Phase::Release, |e| e.gripper_done = true);
                if task == TaskId::BeamPlate && side == Side::Left {
                    assert_eq!(released, Phase::Retreat);
                    assert_eq!(step(task, side, Phase::Retreat, |_| {}), Phase::Retreat);
                    assert_eq!(step(task, side, Phase::Retreat, |e| e.line_done = true), Phase::Done);
                } else {
                    assert_eq!(released, Phase::Done);
                }
                assert_eq!(step(task, side, Phase::Done, |e| e.ready_for_ik = true), Phase::Done);
            }
        }
    }

    /// Task 2's bolt is placed only once the plate's arm is Done; task 1's right arm does not
    /// wait.
    #[test]
    fn beam_plate_bolt_waits_for_the_plate() {
        let near = |partner: Phase| {
            move |e: &mut PhaseEvents| {
                e.near_target = true;
                e.partner = partner;
            }
        };
        for partner in [Phase::Approach, Phase::Transport, Phase::Place, Phase::Release, Phase::Retreat] {
            assert_eq!(
                step(TaskId::BeamPlate, Side::Right, Phase::Transport, near(partner)),
                Phase::Transport,
                "{partner:?}"
            );
            assert_eq!(
                step(TaskId::BoltPickPlace, Side::Right, Phase::Transport, near(partner)),
                Phase::Place
            );
            // The plate's arm never waits for the bolt's.
            assert_eq!(step(TaskId::BeamPlate, Side::Left, Phase::Transport, near(partner)), Phase::Place);
        }
        assert_eq!(step(TaskId::BeamPlate, Side::Right, Phase::Transport, near(Phase::Done)), Phase::Place);
    }

    #[test]
    fn hand_over_sequence() {
        let t = TaskId::BoltHandover;
        // Left picks and carries to the hand-over point, then offers.
        assert_eq!(step(t, Side::Left, Phase::Approach, |e| e.ready_for_ik = true), Phase::Grasp);
        assert_eq!(step(t, Side::Left, Phase::Transport, |e| e.near_target = true), Phase::HandOver);
        // ... or holds still as soon as the right arm comes for the bolt.
        assert_eq!(step(t, Side::Left, Phase::Transport, |e| e.partner = Phase::Receive), Phase::HandOver);
        assert_eq!(step(t, Side::Left, Phase::Transport, |e| e.partner = Phase::Approach), Phase::Transport);
        // Right approaches but waits until the left arm has the bolt.
        assert_eq!(step(t, Side::Right, Phase::Approach, |e| e.ready_for_ik = true), Phase::Approach);
        let carried = |e: &mut PhaseEvents| {
            e.ready_for_ik = true;
            e.partner = Phase::Transport;
        };
        assert_eq!(step(t, Side::Right, Phase::Approach, carried), Phase::Receive);
        let offered = |e: &mut PhaseEvents| {
            e.ready_for_ik = true;
            e.partner = Phase::HandOver;
        };
        assert_eq!(step(t, Side::Right, Phase::Approach, offered), Phase::Receive);
        assert_eq!(step(t, Side::Right, Phase::Receive, |e| e.line_done = true), Phase::Receive);
        let received = |e: &mut PhaseEvents| {
            e.line_done = true;
            e.gripper_done = true;
        };
        assert_eq!(step(t, Side::Right, Phase::Receive, received), Phase::Transport);
        // Left lets go only once the right arm holds the bolt.
        assert_eq!(step(t, Side::Left, Phase::HandOver, |e| e.partner = Phase::Receive), Phase::HandOver);
        for partner in [Phase::Transport, Phase::Place, Phase::Release, Phase::Done] {
            assert_eq!(step(t, Side::Left, Phase::HandOver, |e| e.partner = partner), Phase::Release);
        }
        // Right installs.
        assert_eq!(step(t, Side::Right, Phase::Transport, |e| e.near_target = true), Phase::Place);
    }

    #[test]
    fn box_lift_waits_for_both_arms() {
        let t = TaskId::BoxTransport;
        for side in [Side::Left, Side::Right] {
            let grasped = |e: &mut PhaseEvents| {
                e.line_done = true;
                e.gripper_done = true;
            };
            assert_eq!(step(t, side, Phase::Grasp, grasped), Phase::AwaitLift);
            assert_eq!(step(t, side, Phase::AwaitLift, |e| e.partner = Phase::Grasp), Phase::AwaitLift);
            assert_eq!(step(t, side, Phase::AwaitLift, |e| e.partner = Phase::AwaitLift), Phase::Lift);
            assert_eq!(step(t, side, Phase::AwaitLift, |e| e.partner = Phase::Lift), Phase::Lift);
            assert_eq!(step(t, side, Phase::Lift, |e| e.line_done = true), Phase::Done);
        }
    }

    #[test]
    fn phase_properties_are_consistent() {
        for phase in ALL {
            assert!(!(phase.uses_policy() && phase.uses_ik()), "{phase:?}");
            if phase.holds() {
                assert!(gripper_closed(phase, false), "{phase:?} holds with an open gripper");
            }
        }
        for (i, a) in ALL.iter().enumerate() {
            for b in ALL.iter().skip(i + 1) {
                assert_ne!(a.code(), b.code(), "{a:?} and {b:?} share a code");
            }
            assert_eq!(Phase::from_code(a.code()), Some(*a));
        }
    }
}
