//! The place line: the held object set down on its target, upright, with its centre (not the
//! fingertip centre) on the target. Tasks choose how it stands the object up, whether its line
//! is checked before it starts (one candidate per cycle, the arm holding meanwhile) and started
//! again when the object is not upright at its end, and whether it first goes to above the
//! target in joint space ([`PlaceStyle`]).

use nalgebra::{Rotation3, Vector3};

use crate::cycle::CycleView;
use crate::motion::check;
use crate::motion::{IkLine, MotionLimits};
use crate::phase::Side;
use crate::task::predicates::{axis_of, yaw_of};
use marc_ik::ARM_DOF;
use marc_ik::path::{CheckProgress, LineCheck};
use marc_ik::pose::Pose;

/// Height above its target at which the place line lets an object go, m (it drops onto the
/// surface): pressed onto the surface by the arm, it pivots in the grip and tips over once
/// released (measured, dynamic mode).
pub const PLACE_CLEARANCE_M: f32 = 0.003;
/// The turns of a bolt about the vertical tried, in order, when its place line as chosen
/// cannot be followed without a wrist flip, rad (the bolt is round: any turn about its axis
/// places it as well).
pub const PLACE_YAW_CANDIDATES_RAD: [f32; 8] = [
    0.0,
    core::f32::consts::FRAC_PI_4,
    -core::f32::consts::FRAC_PI_4,
    core::f32::consts::FRAC_PI_2,
    -core::f32::consts::FRAC_PI_2,
    3.0 * core::f32::consts::FRAC_PI_4,
    -3.0 * core::f32::consts::FRAC_PI_4,
    core::f32::consts::PI,
];
/// Most place-line goals a search tries: [`PLACE_YAW_CANDIDATES_RAD`] either way up.
pub const PLACE_CANDIDATES: u8 = 2 * PLACE_YAW_CANDIDATES_RAD.len() as u8;
/// Most times a searched place line starts again because the object was not upright at its
/// end.
pub const MAX_PLACE_RETRIES: u8 = 2;
/// An object counts as upright at the end of its place line within this of vertical, rad (the
/// evaluation counts a placement within 0.2 rad).
pub const PLACE_UPRIGHT_TOLERANCE_RAD: f32 = 0.1;
/// A place line that starts with the wrist this near its singularity (|q6|, rad) first moves
/// the object in joint space to above its target where the style asks for it (and every such
/// move ends with the wrist at least this far from it): task 2's bolt, whose line swung the
/// wrist through it at its speed limits (5 of 8 right-placement failures in 100 dynamic seeds).
pub const PLACE_WRIST_SINGULAR_RAD: f32 = 0.3;
/// Height above the place line's goal to which the joint-space detour takes the object, m.
pub const PLACE_ABOVE_TARGET_M: f32 = 0.04;
/// The detour runs each joint at most at this fraction of its speed limit.
pub const PLACE_ABOVE_TARGET_SPEED_FRACTION: f32 = 0.5;

/// What an arm places: which of the frame's objects, and how (`None`: a plain line to the
/// target).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceJob<'s> {
    /// How the place line sets it down.
    pub style: Option<&'s PlaceStyle>,
    /// The frame's object slot the arm carries.
    pub object_slot: usize,
}

/// How an arm's place line sets its object down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceStyle {
    /// The yaw the object is set down at.
    pub yaw: PlaceYaw,
    /// How it is stood upright.
    pub upright: Upright,
    /// The line is checked before it starts, candidate after candidate (turned about the
    /// vertical, or the other way up), one per cycle; where none can be followed, a joint-space
    /// detour to above the target first; and a line that ends with the object not upright
    /// starts again (at most [`MAX_PLACE_RETRIES`] times).
    pub search: bool,
    /// From a wrist within [`PLACE_WRIST_SINGULAR_RAD`] of its singularity, a joint-space
    /// detour to above the target first.
    pub detour_from_singular_wrist: bool,
    /// Fastest turn of the gripper along the line, rad/s (`None`: timed by its length alone).
    pub turn_speed_rad_s: Option<f32>,
}

/// The yaw an object is set down at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaceYaw {
    /// Its own, as carried.
    Kept,
    /// This one, rad (base frame).
    Fixed(f32),
}

/// How the place line stands the object upright.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Upright {
    /// Either way up, whichever is nearer (the object is symmetric).
    NearerWayUp,
    /// Of the two ways up, the one that leaves the gripper pointing down (an object held by
    /// one end, taken from the side).
    GripperDown,
    /// By the smallest turn that stands its axis upright (its yaw not kept).
    SmallestTurn,
}

/// Most above-target candidates solved in one cycle (one IK solve each, from wherever the
/// arm is: about 150k Thumb-2 instructions at opt-level "s"); the search goes on next cycle,
/// the arm holding meanwhile (controller/firmware/README.md, "Cycle budget").
pub const ABOVE_TARGET_SOLVES_PER_CYCLE: u8 = 1;

/// The best above-target move found so far: the slowest joint's time, the goal above the
/// target, its joint angles.
pub type AboveBest = Option<(f32, Pose<f32>, [f32; ARM_DOF])>;

/// Which candidates an above-target search goes through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AboveSearch {
    /// From a wrist near its singularity: the line as chosen turned about the vertical; the
    /// searched line's candidate `then` is checked when none qualifies.
    FromSingularWrist {
        /// The searched line's candidate checked after it.
        then: u8,
    },
    /// No place line could be followed: every searched candidate.
    NoLine,
}

/// Where an arm's place motion is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaceStage {
    /// On the place line (or not placing).
    Line,
    /// On the joint-space detour to above the target; the place line follows.
    AboveTarget,
    /// Holding while candidate `next` is checked (next cycle), a few IK solves a cycle
    /// ([`check::CHECK_SOLVES_PER_CYCLE`]); with `detour`, the joint-space detour follows when
    /// none passes.
    Check {
        /// The candidate checked next.
        next: u8,
        /// Whether the detour may still be taken.
        detour: bool,
        /// Candidate `next`'s check under way (`None`: it starts next cycle).
        under_way: Option<LineCheck<f32>>,
    },
    /// Holding while the above-target candidates from `next` on are solved (next cycle),
    /// [`ABOVE_TARGET_SOLVES_PER_CYCLE`] a cycle, `best` the best so far.
    Above {
        /// Which candidates.
        search: AboveSearch,
        /// The candidate solved next.
        next: u8,
        /// The best move so far.
        best: AboveBest,
    },
}

/// An arm's place motion: its stage and the times it started again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placing {
    /// Where it is.
    pub stage: PlaceStage,
    /// Lines started again after one ended with the object not upright.
    pub retries: u8,
}

impl Placing {
    /// Not placing yet.
    pub const START: Placing = Placing { stage: PlaceStage::Line, retries: 0 };

    /// The place line of arm `side` for `job` to its target, from the first candidate (its
    /// entry to Place).
    pub fn start(
        &mut self,
        m: &MotionLimits<'_>,
        view: &CycleView<'_>,
        side: Side,
        job: PlaceJob<'_>,
    ) -> IkLine {
        let (line, stage) = place_line(m, view, side, job, true, 0);
        self.stage = stage;
        line
    }

    /// The place motion's next stage, in Place: the detour that has arrived hands over to the
    /// place line (no more detour); a candidate that did not pass has the next one checked.
    /// From where the arm is, aimed by the object and target as measured now. `None`: no
    /// change.
    pub fn advance(
        &mut self,
        m: &MotionLimits<'_>,
        view: &CycleView<'_>,
        side: Side,
        job: PlaceJob<'_>,
        line: &IkLine,
        tolerance_m: f32,
    ) -> Option<IkLine> {
        let f = view.frame.get();
        let (candidate, detour) = match self.stage {
            PlaceStage::AboveTarget
                if line.arrived(
                    &side.of(&view.tips).translation.vector,
                    side.of(&f.arm_qdot),
                    tolerance_m,
                ) =>
            {
                (0, false)
            }
            PlaceStage::Check { next, detour, under_way: Some(check) } => {
                let (line, stage) =
                    place_line_with(m, view, side, job, detour, next, Some(Resume::Check(check)));
                self.stage = stage;
                return Some(line);
            }
            PlaceStage::Check { next, detour, under_way: None } => (next, detour),
            PlaceStage::Above { search, next, best } => {
                let (next, stage) = place_line_resumed(m, view, side, job, Some((search, next, best)));
                self.stage = stage;
                return Some(next);
            }
            _ => return None,
        };
        let (next, stage) = place_line(m, view, side, job, detour, candidate);
        self.stage = stage;
        Some(next)
    }

    /// A searched place line that has finished with the object not upright (it turns in the
    /// fingers) starts again from where the arm is, aimed by the object as measured now
    /// (measured, task 3, dynamic mode: bolts let go 0.3 rad off upright fell over). `None`:
    /// no change.
    pub fn retry(
        &mut self,
        m: &MotionLimits<'_>,
        view: &CycleView<'_>,
        side: Side,
        job: PlaceJob<'_>,
        line: &IkLine,
        tolerance_m: f32,
    ) -> Option<IkLine> {
        let style_searches = job.style.is_some_and(|s| s.search);
        let f = view.frame.get();
        if !style_searches
            || self.retries >= MAX_PLACE_RETRIES
            || !line.finished(&side.of(&view.tips).translation.vector, side.of(&f.arm_qdot), tolerance_m)
        {
            return None;
        }
        let upright = f.objects.get(job.object_slot).is_some_and(|o| {
            let [_, _, axis_z] = axis_of(o.rotation);
            libm::fabsf(axis_z) >= libm::cosf(PLACE_UPRIGHT_TOLERANCE_RAD)
        });
        if upright {
            return None;
        }
        let (again, stage) = place_line(m, view, side, job, false, 0);
        self.stage = stage;
        self.retries += 1;
        Some(again)
    }
}

/// The smallest turn that stands the axis (z column) of `r_obj` upright, either way up,
/// whichever is nearer (at most a quarter turn; none when it is already upright).
pub fn upright_turn(r_obj: &Rotation3<f32>) -> Rotation3<f32> {
    let axis = r_obj.matrix().column(2).into_owned();
    let vertical = if axis.z >= 0.0 { Vector3::z() } else { -Vector3::z() };
    let normal = axis.cross(&vertical);
    let sin = normal.norm();
    if sin > 1e-6 {
        let angle = libm::atan2f(sin, axis.dot(&vertical));
        Rotation3::from_matrix_unchecked(marc_ik::pose::rot_axis(&(normal / sin), angle))
    } else {
        Rotation3::identity()
    }
}

/// The IK line that sets arm `side`'s object down at its target: the gripper turns so the
/// object stands upright again as `style` says, and the object's centre ends
/// [`PLACE_CLEARANCE_M`] above the target. With `detour`, the style's joint-space detour may
/// come first; a searched line checks candidate `candidate` (0 when the line starts) and holds
/// for the next cycle's check when it cannot be followed. Returns the line and the stage it
/// begins.
fn place_line(
    m: &MotionLimits<'_>,
    view: &CycleView<'_>,
    side: Side,
    job: PlaceJob<'_>,
    detour: bool,
    candidate: u8,
) -> (IkLine, PlaceStage) {
    place_line_with(m, view, side, job, detour, candidate, None)
}

/// Work a place line's choice left under way last cycle, taken up again.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Resume {
    /// An above-target search: which, the next candidate, the best so far.
    Above(AboveSearch, u8, AboveBest),
    /// The check of the candidate named beside it.
    Check(LineCheck<f32>),
}

/// [`place_line`] going on with an above-target search under way (`above`: which, the next
/// candidate, the best so far).
fn place_line_resumed(
    m: &MotionLimits<'_>,
    view: &CycleView<'_>,
    side: Side,
    job: PlaceJob<'_>,
    above: Option<(AboveSearch, u8, AboveBest)>,
) -> (IkLine, PlaceStage) {
    // An exhausted singular-wrist search goes on with the searched line's next candidate; a
    // no-line search ends with the line as chosen.
    let candidate = match above {
        Some((AboveSearch::FromSingularWrist { then }, ..)) => then,
        _ => PLACE_CANDIDATES,
    };
    place_line_with(m, view, side, job, true, candidate, above.map(|(s, n, b)| Resume::Above(s, n, b)))
}

/// [`place_line`], with an above-target search under way where `resume` says so. Not inlined:
/// one copy for its two callers (3.4 KB of Thumb-2 at opt-level "s"; inlined in both, the
/// firmware grew past 256 KiB with task 4's bundle).
#[inline(never)]
fn place_line_with(
    m: &MotionLimits<'_>,
    view: &CycleView<'_>,
    side: Side,
    job: PlaceJob<'_>,
    detour: bool,
    candidate: u8,
    resume: Option<Resume>,
) -> (IkLine, PlaceStage) {
    let f = view.frame.get();
    let tip = side.of(&view.tips);
    let target = *side.of(&view.targets);
    let Some((style, object)) = job.style.and_then(|s| Some((s, f.objects.get(job.object_slot)?))) else {
        return (IkLine::to_point(tip, target, m), PlaceStage::Line);
    };
    let [w, x, y, z] = object.rotation;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let r_obj = q.to_rotation_matrix();
    let yaw = match style.yaw {
        PlaceYaw::Fixed(yaw) => yaw,
        PlaceYaw::Kept => yaw_of(object.rotation),
    };
    let plain = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
    let flipped = plain * Rotation3::from_axis_angle(&Vector3::x_axis(), core::f32::consts::PI);
    // The turn that stands the object up as chosen, and the other way up.
    let (correction, other_way_up) = match style.upright {
        Upright::SmallestTurn => (upright_turn(&r_obj), None),
        Upright::NearerWayUp | Upright::GripperDown => {
            let flipped_first = if style.upright == Upright::GripperDown {
                // The gripper axis (rotation's z column), read entry by entry: `into_owned` of
                // the column view kept a length check (a panic path) in this function at
                // opt-level "s", which the `panic_never` image refuses to link.
                let r = tip.rotation.matrix();
                let axis = Vector3::new(r.m13, r.m23, r.m33);
                let down = |u: &Rotation3<f32>| (u * r_obj.inverse() * axis).z;
                down(&plain) > down(&flipped)
            } else {
                r_obj[(2, 2)] < 0.0
            };
            let (first, second) = if flipped_first { (flipped, plain) } else { (plain, flipped) };
            (first * r_obj.inverse(), Some(second * r_obj.inverse()))
        }
    };
    let p_obj = Vector3::from(object.position);
    let above = Vector3::from(target) + Vector3::z() * PLACE_CLEARANCE_M;
    // The gripper turned by `c` about the object's centre, which ends at `above`.
    let goal_for = |c: &Rotation3<f32>| {
        let offset = c * (p_obj - tip.translation.vector);
        Pose::from_parts(nalgebra::Translation3::from(above - offset), c * tip.rotation)
    };
    let mut goal = goal_for(&correction);
    let [.., q6, _] = *side.of(&f.arm_q);
    let singular_search = match resume {
        Some(Resume::Above(AboveSearch::FromSingularWrist { .. }, next, best)) => Some((next, best)),
        Some(_) => None,
        None if style.detour_from_singular_wrist && detour && libm::fabsf(q6) < PLACE_WRIST_SINGULAR_RAD => {
            Some((0, None))
        }
        None => None,
    };
    if let Some((from, best)) = singular_search {
        let goal_at = |c: u8| {
            let &yaw = PLACE_YAW_CANDIDATES_RAD.get(usize::from(c))?;
            Some(goal_for(&(Rotation3::from_axis_angle(&Vector3::z_axis(), yaw) * correction)))
        };
        match above_target_move(m, view, side, &goal_at, from, best) {
            AboveProgress::Found(over) => return (over, PlaceStage::AboveTarget),
            AboveProgress::Searching(next, best) => {
                let search = AboveSearch::FromSingularWrist { then: candidate };
                let stage = PlaceStage::Above { search, next, best };
                return (IkLine::hold_stage(tip, m), stage);
            }
            AboveProgress::NoneQualifies => {}
        }
    }
    if style.search {
        // Candidate 0 is the line as chosen, then the turns about the vertical, then the other
        // way up with each turn.
        let ups = [Some(correction), other_way_up];
        let goal_of = |c: u8| {
            let n = PLACE_YAW_CANDIDATES_RAD.len();
            let c = usize::from(c);
            if c == 0 {
                return Some(goal);
            }
            let up = ups.get(c / n).copied().flatten()?;
            let &yaw = PLACE_YAW_CANDIDATES_RAD.get(c % n)?;
            let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
            Some(goal_for(&(turn * up)))
        };
        let no_line_search = match resume {
            Some(Resume::Above(AboveSearch::NoLine, next, best)) => Some((next, best)),
            _ => None,
        };
        match (goal_of(candidate), no_line_search) {
            (Some(g), None) => {
                // A check under way goes on with the goal it began with (the arm has held
                // since, the object in its fingers).
                let mut under_way = match resume {
                    Some(Resume::Check(c)) => c,
                    _ => check::start(side.of(&f.arm_q), tip, &g),
                };
                let stage = match check::advance(m, side, &mut under_way) {
                    CheckProgress::Followable => None,
                    // The next candidate next cycle; the arm holds where it is meanwhile.
                    CheckProgress::NotFollowable => {
                        Some(PlaceStage::Check { next: candidate.saturating_add(1), detour, under_way: None })
                    }
                    CheckProgress::Pending => {
                        Some(PlaceStage::Check { next: candidate, detour, under_way: Some(under_way) })
                    }
                };
                match stage {
                    None => goal = *under_way.goal(),
                    Some(stage) => return (IkLine::hold_stage(tip, m), stage),
                }
            }
            // None can be followed: a joint-space move to above the target, the object
            // upright, then the line down (searched over cycles, the arm holding).
            (None, _) | (_, Some(_)) if detour => {
                let (from, best) = no_line_search.unwrap_or((0, None));
                match above_target_move(m, view, side, &goal_of, from, best) {
                    AboveProgress::Found(over) => return (over, PlaceStage::AboveTarget),
                    AboveProgress::Searching(next, best) => {
                        let stage = PlaceStage::Above { search: AboveSearch::NoLine, next, best };
                        return (IkLine::hold_stage(tip, m), stage);
                    }
                    AboveProgress::NoneQualifies => {}
                }
            }
            // Nor that: the line as chosen.
            _ => {}
        }
    }
    (IkLine::new(*tip, goal, m.ik_speed_m_s, style.turn_speed_rad_s, m.dt), PlaceStage::Line)
}

/// The joint-space move of arm `side` to [`PLACE_ABOVE_TARGET_M`] above the place line's goal,
/// of the candidate goals `goal_at(0)`, `goal_at(1)`, … (at most [`PLACE_CANDIDATES`], up to
/// the first `None`) the one the joints reach soonest with the wrist away from its singularity
/// there and every joint inside the filter's joint margin (or no deeper than now). `None` when
/// no candidate qualifies. One IK solve per candidate, [`ABOVE_TARGET_SOLVES_PER_CYCLE`] a
/// cycle: this cycle's go on from candidate `from` with `best` the best of the earlier ones
/// (each solved from where the arm was then; the arm holds meanwhile, so about the same place).
fn above_target_move(
    m: &MotionLimits<'_>,
    view: &CycleView<'_>,
    side: Side,
    goal_at: &dyn Fn(u8) -> Option<Pose<f32>>,
    from: u8,
    mut best: AboveBest,
) -> AboveProgress {
    let arm = side.of(m.arms);
    let q = side.of(&view.frame.get().arm_q);
    let tip = side.of(&view.tips);
    let vmax = arm.speed_limits();
    let upto = from.saturating_add(ABOVE_TARGET_SOLVES_PER_CYCLE).min(PLACE_CANDIDATES);
    let mut exhausted = false;
    for c in from..upto {
        let Some(mut above) = goal_at(c) else {
            exhausted = true;
            break;
        };
        above.translation.vector.z += PLACE_ABOVE_TARGET_M;
        let Ok(sol) = arm.solve_nearest(&above, marc_ik::ToolFrame::Fingertips, q) else { continue };
        let [.., q6, _] = sol.q;
        if !sol.within_limits
            || !marc_ik::path::within_margin(arm, q, &sol.q, m.joint_margin_rad)
            || libm::fabsf(q6) < PLACE_WRIST_SINGULAR_RAD
        {
            continue;
        }
        // Seconds the slowest joint needs at its speed limit.
        let time = sol
            .q
            .iter()
            .zip(q.iter())
            .zip(vmax.iter())
            .fold(0.0f32, |m, ((&a, &b), &v)| if v > 0.0 { m.max(libm::fabsf(a - b) / v) } else { m });
        if best.is_none_or(|(t, _, _)| time < t) {
            best = Some((time, above, sol.q));
        }
    }
    if !exhausted && upto < PLACE_CANDIDATES && goal_at(upto).is_some() {
        return AboveProgress::Searching(upto, best);
    }
    let Some((_, above, q_above)) = best else { return AboveProgress::NoneQualifies };
    let over = IkLine::joint_move(*tip, above, *q, q_above, vmax, PLACE_ABOVE_TARGET_SPEED_FRACTION, m.dt);
    AboveProgress::Found(over.as_stage())
}

/// Where an above-target search stands after this cycle's candidates.
enum AboveProgress {
    /// The move to the best candidate.
    Found(IkLine),
    /// More candidates from this one on next cycle; the best so far.
    Searching(u8, AboveBest),
    /// Every candidate solved, none qualifies.
    NoneQualifies,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotation(axis: [f32; 3], angle: f32) -> Rotation3<f32> {
        let k = Vector3::from(axis).normalize();
        Rotation3::from_matrix_unchecked(marc_ik::pose::rot_axis(&k, angle))
    }

    #[test]
    fn upright_turn_stands_the_axis_up_by_the_smallest_turn() {
        let mut cases = 0;
        for i in 0..24 {
            for j in 0..16 {
                let heading = i as f32 * 0.27;
                let axis = [libm::cosf(heading), libm::sinf(heading), 0.3 * (j as f32 - 8.0)];
                let tilted = rotation(axis, 0.2 * j as f32 + 0.05);
                let turn = upright_turn(&tilted);
                let z = (turn * tilted).matrix().column(2).into_owned();
                assert!(z.x.abs() < 1e-5 && z.y.abs() < 1e-5, "{z:?}");
                // The smallest turn to either way up: the tilt, or half a turn less it.
                let tilt = libm::acosf(tilted.matrix().m33.clamp(-1.0, 1.0));
                let smallest = tilt.min(core::f32::consts::PI - tilt);
                let identity = Pose::identity();
                let turned = Pose::from_parts(nalgebra::Translation3::identity(), turn);
                assert!((marc_ik::path::turn_angle(&identity, &turned) - smallest).abs() < 1e-4, "{i} {j}");
                cases += 1;
            }
        }
        assert_eq!(cases, 384);
        assert_eq!(upright_turn(&Rotation3::identity()), Rotation3::identity());
    }
}
