//! The straight-line Cartesian approach ("the last 10 cm"): pose interpolation from the current
//! pose to a target, solved into joint waypoints on one branch, continuous in the arm angle.

use core::fmt;

use nalgebra::{Matrix3, Vector3};

use crate::error::IkError;
use crate::model::{ArmModel, ToolFrame};
use crate::pose::{self, Pose};
use crate::real::{self, Real};
use crate::spec::ARM_DOF;
use crate::srs::{Branch, SwivelSolver};

/// Why a Cartesian line could not be followed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PathError {
    /// The waypoint buffer has no room for a single waypoint.
    EmptyBuffer,
    /// The start configuration, the target or the step bound is not finite.
    NonFiniteInput,
    /// Waypoint `index` (0-based) has no solution on the start branch.
    Waypoint {
        /// Index of the failing waypoint in the output buffer.
        index: usize,
        /// Why it failed.
        cause: IkError,
    },
    /// Between waypoint `index - 1` (or the start) and `index` a joint moves more than the
    /// allowed step: the line crosses a place where this branch cannot follow it smoothly.
    Discontinuous {
        /// Index of the waypoint after the jump.
        index: usize,
    },
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::EmptyBuffer => f.write_str("the waypoint buffer is empty"),
            Self::NonFiniteInput => f.write_str("start, target or step bound is not finite"),
            Self::Waypoint { index, cause } => write!(f, "waypoint {index}: {cause}"),
            Self::Discontinuous { index } => {
                write!(f, "waypoint {index}: a joint jumps more than the allowed step")
            }
        }
    }
}

impl core::error::Error for PathError {}

/// Axis (unit) and angle (rad, in [0, π]) of rotation `m`.
fn axis_angle<T: Real>(m: &Matrix3<T>) -> (Vector3<T>, T) {
    let half = T::one() / (T::one() + T::one());
    let v = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * half;
    let s = v.norm();
    let c = (m.trace() - T::one()) * half;
    let angle = real::atan2(s, c);
    let tiny = T::EPSILON * T::of(1e3);
    if s > tiny {
        return (v / s, angle);
    }
    if c > T::zero() {
        return (Vector3::z(), T::zero());
    }
    // Half a turn: (M + I) / 2 = k kᵀ; take the best-conditioned column.
    let sym = (m + Matrix3::identity()) * half;
    // The column with the largest diagonal entry (the first on ties), by constant indices: a
    // `column(best)` of a computed `best` left a panic path at opt-level "s".
    let column = |j: usize| Vector3::new(sym[(0, j)], sym[(1, j)], sym[(2, j)]);
    let mut best = (sym[(0, 0)], column(0));
    for (diagonal, col) in [(sym[(1, 1)], column(1)), (sym[(2, 2)], column(2))] {
        if diagonal > best.0 {
            best = (diagonal, col);
        }
    }
    let col = best.1;
    let n = col.norm();
    if n > T::zero() { (col / n, angle) } else { (Vector3::z(), angle) }
}

/// The angle of the turn from `a`'s rotation to `b`'s, rad, in [0, π] (atan2 of the relative
/// rotation's skew part and trace: accurate near no turn and near half a turn, where acos of
/// the trace is not). A turn whose skew part is under 1,000 ε reads as none.
pub fn turn_angle<T: Real>(a: &Pose<T>, b: &Pose<T>) -> T {
    axis_angle(&(a.rotation.matrix().transpose() * b.rotation.matrix())).1
}

/// Interpolates the pose a fraction `s` (0..=1) of the way from `a` to `b`: position linearly,
/// rotation along the geodesic (constant angular velocity about a fixed axis).
pub fn interpolate_pose<T: Real>(a: &Pose<T>, b: &Pose<T>, s: T) -> Pose<T> {
    let ra = a.rotation.matrix();
    let rel = ra.transpose() * b.rotation.matrix();
    let (k, angle) = axis_angle(&rel);
    let r = ra * pose::rot_axis(&k, angle * s);
    let p = a.translation.vector + (b.translation.vector - a.translation.vector) * s;
    pose::pose(r, p)
}

/// Solves the straight Cartesian line from `q_start`'s pose of `frame` to `target` into
/// `waypoints.len()` joint configurations, evenly spaced along the line; the last one reaches
/// `target`. Every waypoint stays on `q_start`'s branch; the arm angle starts at `q_start`'s and
/// only moves when the limits force it (to the nearest feasible value). A joint moving more than
/// `max_joint_step` (rad) between consecutive waypoints is refused as
/// [`PathError::Discontinuous`]. Returns the number of waypoints written.
pub fn cartesian_line<T: Real>(
    arm: &ArmModel<T>,
    q_start: &[T; ARM_DOF],
    target: &Pose<T>,
    frame: ToolFrame,
    max_joint_step: T,
    waypoints: &mut [[T; ARM_DOF]],
) -> Result<usize, PathError> {
    let n = waypoints.len();
    if n == 0 {
        return Err(PathError::EmptyBuffer);
    }
    if !(q_start.iter().all(|&x| real::is_finite(x))
        && pose::pose_is_finite(target)
        && real::is_finite(max_joint_step))
    {
        return Err(PathError::NonFiniteInput);
    }
    let start = arm.forward(q_start, frame);
    let branch = Branch::of(q_start);
    let mut psi = arm.arm_angle(q_start).map_err(|_| PathError::NonFiniteInput)?;
    let mut previous = *q_start;
    let count = T::of(n as f64);
    for (index, out) in waypoints.iter_mut().enumerate() {
        let s = T::of((index + 1) as f64) / count;
        let pose_k = if index + 1 == n { *target } else { interpolate_pose(&start, target, s) };
        let fail = |cause| PathError::Waypoint { index, cause };
        let solver = SwivelSolver::new(arm, &pose_k, frame).map_err(fail)?;
        let mut sol = solver.solve_with_hint(psi, branch, Some(&previous)).map_err(fail)?;
        if !sol.within_limits {
            let set = solver.feasible_psi(branch);
            let (nearest, (lo, hi)) = set.nearest(psi).ok_or(fail(IkError::OutsideJointLimits))?;
            let inset = T::EPSILON * T::of(1e4);
            let clamped =
                if hi - lo > inset + inset { real::clamp(nearest, lo + inset, hi - inset) } else { nearest };
            sol = solver.solve_with_hint(clamped, branch, Some(&previous)).map_err(fail)?;
            if !sol.within_limits {
                return Err(fail(IkError::OutsideJointLimits));
            }
            psi = clamped;
        }
        let jump = sol.q.iter().zip(previous.iter()).any(|(&a, &b)| real::abs(a - b) > max_joint_step);
        if jump {
            return Err(PathError::Discontinuous { index });
        }
        *out = sol.q;
        previous = sol.q;
    }
    Ok(n)
}

/// Whether the straight line of `frame` from `from` to `to` can be followed the way a
/// controller follows it one cycle at a time: solved at `points` evenly spaced points (the
/// last at `to`), each with [`ArmModel::solve_nearest`] from the previous point's solution
/// (the first from `q`), every solution within the limits less `joint_margin` (rad) or no
/// deeper into that margin than `q` already is, and no joint moving more than `max_step` (rad)
/// between two points (a wrist that flips or swings through its singularity jumps by more).
/// Unlike [`cartesian_line`], the branch and arm angle may change on the way, as they may for
/// a controller that solves each cycle from the measured joints.
#[allow(clippy::too_many_arguments)]
pub fn nearest_line_followable<T: Real>(
    arm: &ArmModel<T>,
    q: &[T; ARM_DOF],
    from: &Pose<T>,
    to: &Pose<T>,
    frame: ToolFrame,
    points: usize,
    max_step: T,
    joint_margin: T,
) -> bool {
    let points = u8::try_from(points).unwrap_or(u8::MAX);
    let mut check = LineCheck::new(q, from, to, points);
    let limits = CheckLimits { frame, max_step, joint_margin };
    check.advance(arm, &limits, points) == CheckProgress::Followable
}

/// What a [`LineCheck`] tests each point against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckLimits<T: Real> {
    /// The tool frame that follows the line.
    pub frame: ToolFrame,
    /// Largest joint step between two points, rad.
    pub max_step: T,
    /// The joint margin inside the limits, rad (see [`within_margin`]).
    pub joint_margin: T,
}

/// Where a [`LineCheck`] stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckProgress {
    /// Every point passed.
    Followable,
    /// A point failed; the check is over.
    NotFollowable,
    /// Points are left to solve.
    Pending,
}

/// [`nearest_line_followable`] a few points at a time, so that a controller can spread its
/// IK solves over cycles (one `solve_nearest` is the largest piece of work in a cycle): the
/// same points, solved in the same order from the same starts, give the same answer bit for bit
/// however the solves are split.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineCheck<T: Real> {
    /// The joints where the check began (the margin rule compares with them).
    start_q: [T; ARM_DOF],
    /// The last passed point's solution (the start for the next).
    previous: [T; ARM_DOF],
    from: Pose<T>,
    to: Pose<T>,
    /// Points solved and passed so far.
    passed: u8,
    /// Points in all (the last at `to`).
    points: u8,
    /// Whether a point has failed.
    failed: bool,
}

impl<T: Real> LineCheck<T> {
    /// A check of the line from `from` to `to` at `points` points, the arm at `q`.
    pub fn new(q: &[T; ARM_DOF], from: &Pose<T>, to: &Pose<T>, points: u8) -> Self {
        LineCheck { start_q: *q, previous: *q, from: *from, to: *to, passed: 0, points, failed: false }
    }

    /// The line's end.
    pub fn goal(&self) -> &Pose<T> {
        &self.to
    }

    /// Solves up to `solves` more points and says where the check stands. A check that is over
    /// stays where it ended (no more solves).
    pub fn advance(&mut self, arm: &ArmModel<T>, limits: &CheckLimits<T>, solves: u8) -> CheckProgress {
        let count = T::of(f64::from(self.points));
        let mut left = solves;
        while !self.failed && self.passed < self.points && left > 0 {
            left -= 1;
            let k = self.passed + 1;
            let pose_k = interpolate_pose(&self.from, &self.to, T::of(f64::from(k)) / count);
            self.failed = match arm.solve_nearest(&pose_k, limits.frame, &self.previous) {
                Ok(sol)
                    if sol.within_limits
                        && within_margin(arm, &self.start_q, &sol.q, limits.joint_margin) =>
                {
                    let step = sol.q.iter().zip(self.previous.iter()).fold(T::zero(), |m, (&a, &b)| {
                        let d = real::fabs(a - b);
                        if d > m { d } else { m }
                    });
                    self.previous = sol.q;
                    !(step <= limits.max_step)
                }
                _ => true,
            };
            if !self.failed {
                self.passed = k;
            }
        }
        if self.failed {
            CheckProgress::NotFollowable
        } else if self.passed >= self.points {
            CheckProgress::Followable
        } else {
            CheckProgress::Pending
        }
    }
}

/// Every joint of `w` within `arm`'s limits less `joint_margin` (rad), or no deeper into that
/// margin than in `q`.
pub fn within_margin<T: Real>(
    arm: &ArmModel<T>,
    q: &[T; ARM_DOF],
    w: &[T; ARM_DOF],
    joint_margin: T,
) -> bool {
    w.iter().zip(q.iter()).zip(arm.lower_limits().iter().zip(arm.upper_limits().iter())).all(
        |((&x, &x0), (&lo, &hi))| {
            let low = if lo + joint_margin < x0 { lo + joint_margin } else { x0 };
            let high = if hi - joint_margin > x0 { hi - joint_margin } else { x0 };
            x >= low && x <= high
        },
    )
}
