//! The paper's reward functions, Eq. 6-11, as pure functions of per-step quantities, with the
//! paper's coefficients.
//!
//! Readings where the paper is silent or inconsistent (each one a decision, written here once):
//! - `d_O` is the distance from the fingertip centre to the object's grasp point until the arm
//!   holds it (then 0); `d_T` the distance from the held object to its target while held (0
//!   before the pick and after the placement).
//! - `v_og · v_gb` is the cosine between tip→object and palm→tip (unit vectors), before the
//!   pick; 0 once holding.
//! - `h_g` (task 1) is not defined in the paper: we use the fingertip's height error relative
//!   to the object's grasp point before the pick, |z_tip − z_object| (m).
//! - Task 2 prints `− φ6 v_o` with φ6 = −0.1, which would reward orientation error; we use the
//!   penalty −0.1 v_o, with v_o the plate's rotation angle from its target orientation (rad).
//! - Task 2's `v_og · v_gb` enters as `cos − 1` (0 when aligned, down to −2), so that every
//!   term but the grants is a penalty. As the paper's bonus (+0.1 per aligned step) it made
//!   hovering aligned just outside the 0.10 m grant the best thing to do: the arm's part ends
//!   at its placement (no more rewards), the bolt cannot be placed before the plate, and
//!   carrying costs `d_T`. Measured with the scripted agents of `tests/reward_ranking.rs`
//!   (20 seeds, 30 steps): a scripted agent that hovers 0.12 m above the grasp points scored
//!   1.01 / 1.72 (left / right), one that does the whole task 0.42 / −0.27, and PPO found the
//!   hover (left pick-up 0-4 %, returns 0.96 / 1.49 after 1.8 M steps). The shift is a
//!   constant −0.1 per step before the pick, so it also pays for picking early: with it the
//!   whole task scores −0.52 / −1.23 against −1.99 / −1.28 hovering (that test keeps the
//!   ranking). Task 1 keeps the bonus (its
//!   shipped policy was trained with it).
//! - Task 3's `v_gl · v_gr` uses the left gripper's approach axis (palm→tip) and the right
//!   gripper's reversed axis (tip→palm): grippers that face each other for the hand-over score
//!   the most (cos = 1, a penalty of 0 after the shift below), which is what +φ6 is meant to
//!   reward. It counts only during the hand-over's approach
//!   (the left arm while it holds the bolt, the right arm until it has it): counted always, it
//!   paid the left arm more for facing the right gripper than picking the bolt ever did.
//! - Task 3's non-grant terms are penalties too, as task 2's: the left arm's `v_og · v_gb` and
//!   both arms' `v_gl · v_gr` enter as `cos − 1`, and the left arm's `d_T` is from its
//!   fingertips to the hand-over point (target 0, where the controller's HandOver phase starts
//!   within the hand-over distance) instead of to the right fingertips. The right arm's `d_O`,
//!   while the bolt is not in the left gripper yet, is to the hand-over point (afterwards to
//!   its half of the bolt): the bolt on the left table is no place for it to go. As the
//!   paper's bonuses (+0.1 per step each) they paid both arms more for holding the bolt out and
//!   hovering than for the hand-over. Measured with the scripted agents of
//!   `tests/reward_ranking.rs` (20 seeds, dynamic world, filter on, 50-step episodes; scripted
//!   joint increments of at most 6 cm a step; the test keeps the ranking below): with the
//!   bonuses the right arm scored 0.15 waiting 0.16 m short of the bolt against −0.73 for the
//!   whole task (receipt at step 17-19, placement at 25-27; 40 steps: −0.53 against −0.73),
//!   and the left arm, picking and holding the bolt out, 2.81 while the right one hovered
//!   against 1.69 when it took the bolt; PPO found the hover (receipt in at most 2.5 % of an
//!   update's episodes, four 2 M-step runs). With the penalties (and the left arm held still
//!   at the hand-over point as the controller's HandOver phase holds it, `TaskEnv::step`;
//!   the right's scripted take then follows the bolt wherever it stopped) the left arm scores 0.07 for
//!   the whole task against −0.87 while the right one hovers and −5.9 to −11.8 without a
//!   hand-over; the right arm, on the 11 seeds where the scripted carry also placed the bolt,
//!   −2.14 against −3.85 hovering (in the 9 others its carry got stuck: −4.15 against −3.78).
//!   Trained so (`assets/train/bolt-handover.toml`, 2 M steps, seed 1), the receipt went from
//!   under 1 % of an update's episodes (first 500 updates) to 88 % (right placement 83 %) over
//!   the last 100; a second run, after the receipt's reachability check changed to the
//!   controller's final receive line, learnt the pick later and ended at 20 % (0 %): the
//!   hand-over is learnt, but not yet reliably within 2 M steps.
//! - Every arm's grasp point is the controller's ([`marc_controller::task::spec::GraspPoint`]):
//!   task 3's are the bolt's halves, 25 mm from its centre for the left gripper and 30 mm for
//!   the right one, away from the left fingers; `d_O` of the right arm is to its half of the
//!   bolt in the left gripper.
//! - Task 4's `d_T` for the wheel agent is the mean of both arms' distances to their handles;
//!   `d_{o,o'}` is how far the box moved during the step (m).

use marc_controller::task::TaskId;

/// How a task's agents are rewarded: the harness's one choice per task (the paper gives each
/// task its own equations).
#[derive(Clone, Copy, Debug)]
pub enum TaskRewards {
    /// Tasks 1-3: each arm by its own equation over [`ArmTerms`].
    Arms {
        /// `[left, right]`.
        equations: [fn(&ArmTerms) -> f64; 2],
        /// `v_og · v_gb` enters as `cos − 1` (tasks 2 and 3; see the module docs).
        alignment_as_penalty: bool,
        /// The sixth term of each arm, `[left, right]`.
        sixth: [SixthTerm; 2],
    },
    /// Task 4: Eq. 10 for the arms and Eq. 11 for the wheels over [`BoxTerms`].
    Box,
}

/// The sixth term of an arm's reward.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SixthTerm {
    /// None.
    Zero,
    /// Task 1's `h_g`: the fingertips' height error to the object before the pick, m.
    HeightToObject,
    /// Task 2's `v_o`: the object's yaw error to its target while its arm is at work, rad.
    YawToTarget,
    /// Task 3's `v_gl · v_gr − 1` during the hand-over's approach (the giver while it holds
    /// the object, the taker until it has it), else 0.
    GrippersFacing,
}

impl TaskRewards {
    /// The rewards of `task`.
    pub fn of(task: TaskId) -> TaskRewards {
        use SixthTerm::*;
        match task {
            TaskId::BoltPickPlace => TaskRewards::Arms {
                equations: [task1, task1],
                alignment_as_penalty: false,
                sixth: [HeightToObject, HeightToObject],
            },
            TaskId::BeamPlate => TaskRewards::Arms {
                equations: [task2, task2],
                alignment_as_penalty: true,
                sixth: [YawToTarget, Zero],
            },
            TaskId::BoltHandover => TaskRewards::Arms {
                equations: [task3_left, task3_right],
                alignment_as_penalty: true,
                sixth: [GrippersFacing, GrippersFacing],
            },
            TaskId::BoxTransport => TaskRewards::Box,
        }
    }
}

/// Coefficients of Eq. 6 (task 1).
pub const TASK1_PHI: [f64; 6] = [0.2, 0.2, 0.1, 1.0, 1.0, 0.2];
/// Coefficients of Eq. 7 (task 2; φ6 as a penalty, see the module docs).
pub const TASK2_PHI: [f64; 6] = [0.2, 0.2, 0.1, 1.0, 1.0, 0.1];
/// Coefficients of Eq. 8-9 (task 3).
pub const TASK3_PHI: [f64; 6] = [0.2, 0.2, 0.1, 1.0, 1.0, 0.1];
/// Coefficients of Eq. 10-11 (task 4): φ1..φ4.
pub const TASK4_PHI: [f64; 4] = [0.1, 0.5, 0.05, 1.0];

/// What an arm's reward in tasks 1-3 is computed from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmTerms {
    /// `d_O`, m.
    pub d_object: f64,
    /// `d_T`, m.
    pub d_target: f64,
    /// `v_og · v_gb` (cosine), or 0.
    pub alignment: f64,
    /// `c_s`: a self-collision this step.
    pub self_collision: bool,
    /// `c_o`: this arm touched an object it does not hold or a fixed body.
    pub object_collision: bool,
    /// The task's sixth term: `h_g` (task 1, m), `v_o` (task 2, rad) or `v_gl · v_gr` (task 3).
    pub sixth: f64,
    /// `r_O`: the pick (or receipt) happened this step.
    pub picked_now: bool,
    /// `r_T`: the placement (or hand-over) happened this step.
    pub placed_now: bool,
}

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

/// The common form of Eq. 6 and 7: `−φ1 d_O − φ2 d_T + φ3 v_og·v_gb − φ4 c_s − φ5 c_o − φ6 x
/// + r_O + r_T`, with `x` the task's sixth term.
fn eq6_7(t: &ArmTerms, p: &[f64; 6]) -> f64 {
    -p[0] * t.d_object - p[1] * t.d_target + p[2] * t.alignment
        - p[3] * flag(t.self_collision)
        - p[4] * flag(t.object_collision)
        - p[5] * t.sixth
        + flag(t.picked_now)
        + flag(t.placed_now)
}

/// Eq. 6: `−φ1 d_O − φ2 d_T + φ3 v_og·v_gb − φ4 c_s − φ5 c_o − φ6 h_g + r_O + r_T`.
pub fn task1(t: &ArmTerms) -> f64 {
    eq6_7(t, &TASK1_PHI)
}

/// Eq. 7 with the sign fix: `... − 0.1 v_o + r_O + r_T`.
pub fn task2(t: &ArmTerms) -> f64 {
    eq6_7(t, &TASK2_PHI)
}

/// Eq. 8 (left arm): `−φ1 d_O − φ2 d_T + φ3 v_og·v_gb − φ4 c_s − φ5 c_o + φ6 v_gl·v_gr + r_O + r_T`.
pub fn task3_left(t: &ArmTerms) -> f64 {
    let p = TASK3_PHI;
    -p[0] * t.d_object - p[1] * t.d_target + p[2] * t.alignment
        - p[3] * flag(t.self_collision)
        - p[4] * flag(t.object_collision)
        + p[5] * t.sixth
        + flag(t.picked_now)
        + flag(t.placed_now)
}

/// Eq. 9 (right arm): `−φ1 d_O − φ2 d_T + φ6 v_gl·v_gr − φ4 c_s − φ5 c_o + r_O + r_T` (no
/// alignment term).
pub fn task3_right(t: &ArmTerms) -> f64 {
    let p = TASK3_PHI;
    -p[0] * t.d_object - p[1] * t.d_target + p[5] * t.sixth
        - p[3] * flag(t.self_collision)
        - p[4] * flag(t.object_collision)
        + flag(t.picked_now)
        + flag(t.placed_now)
}

/// What task 4's rewards are computed from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoxTerms {
    /// `d_T` of this agent, m.
    pub d_target: f64,
    /// `c_s`.
    pub self_collision: bool,
    /// `d_{o,o'}`: the box's displacement this step, m.
    pub box_moved: f64,
    /// `c_o` of the wheel agent: the base touched the box or a fixed body.
    pub base_collision: bool,
    /// `r_T`: both grippers reached their handles this step (the lift can start).
    pub reached_now: bool,
}

/// Eq. 10 (each arm): `−φ1 d_T − φ2 c_s − φ3 d_{o,o'} + r_T`.
pub fn task4_arm(t: &BoxTerms) -> f64 {
    let p = TASK4_PHI;
    -p[0] * t.d_target - p[1] * flag(t.self_collision) - p[2] * t.box_moved + flag(t.reached_now)
}

/// Eq. 11 (wheels): `−φ1 d_T − φ2 c_s − φ4 c_o + r_T`.
pub fn task4_wheels(t: &BoxTerms) -> f64 {
    let p = TASK4_PHI;
    -p[0] * t.d_target - p[1] * flag(t.self_collision) - p[3] * flag(t.base_collision) + flag(t.reached_now)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} != {b}");
    }

    #[test]
    fn task1_terms_by_hand() {
        let t = ArmTerms {
            d_object: 0.30,
            d_target: 0.0,
            alignment: 0.5,
            self_collision: false,
            object_collision: true,
            sixth: 0.10,
            picked_now: false,
            placed_now: false,
        };
        // −0.2·0.3 + 0.1·0.5 − 1 − 0.2·0.1 = −0.06 + 0.05 − 1 − 0.02
        close(task1(&t), -1.03);
        let t = ArmTerms {
            d_object: 0.0,
            d_target: 0.25,
            picked_now: true,
            self_collision: true,
            ..Default::default()
        };
        // −0.2·0.25 − 1 + 1
        close(task1(&t), -0.05);
        let t = ArmTerms { placed_now: true, ..Default::default() };
        close(task1(&t), 1.0);
    }

    #[test]
    fn task2_penalises_orientation_error() {
        let aligned = ArmTerms { d_object: 0.1, ..Default::default() };
        let turned = ArmTerms { d_object: 0.1, sixth: 0.5, ..Default::default() };
        close(task2(&aligned), -0.02);
        // −0.02 − 0.1·0.5
        close(task2(&turned), -0.07);
        assert!(task2(&turned) < task2(&aligned));
    }

    #[test]
    fn task3_rewards_facing_grippers_and_right_has_no_alignment_term() {
        let t = ArmTerms { d_object: 0.2, d_target: 0.1, alignment: 1.0, sixth: 1.0, ..Default::default() };
        // left: −0.04 − 0.02 + 0.1 + 0.1
        close(task3_left(&t), 0.14);
        // right: −0.04 − 0.02 + 0.1 (alignment ignored)
        close(task3_right(&t), 0.04);
        let r = ArmTerms { picked_now: true, placed_now: true, object_collision: true, ..Default::default() };
        close(task3_right(&r), 1.0);
    }

    #[test]
    fn task4_by_hand() {
        let t = BoxTerms {
            d_target: 0.4,
            self_collision: true,
            box_moved: 0.02,
            base_collision: true,
            reached_now: false,
        };
        // arm: −0.04 − 0.5 − 0.001
        close(task4_arm(&t), -0.541);
        // wheels: −0.04 − 0.5 − 1.0
        close(task4_wheels(&t), -1.54);
        let done = BoxTerms { reached_now: true, ..Default::default() };
        close(task4_arm(&done), 1.0);
        close(task4_wheels(&done), 1.0);
    }
}
