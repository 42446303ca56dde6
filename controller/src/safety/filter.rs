//! The safety filter of one control cycle: geometry → QP → safe joint velocities.
//!
//! Decision variable: the joint velocities of both arms (14, rad/s) and, when the base is
//! commanded (box task), its planar twist `(vx, vy, ω)` in the robot base frame (m/s, rad/s).
//! Objective `½ ‖q̇ − q̇_ref‖²_W`. Constraints, all affine in `q̇`:
//!
//! - joint position limits with a margin over the cycle: `q_min + m ≤ q + q̇ dt ≤ q_max − m`;
//!   when `q` is already inside the margin the row only forbids moving further in;
//! - speed limits, and acceleration limits against the previous command when configured;
//! - for every pair of bodies closer than the activation distance, the discrete barrier
//!   `d + dt · nᵀ (J_a − J_b) q̇ ≥ (1 − γ)(d − d_safe) + d_safe`, with `n` the unit normal from b to
//!   a and `J` the point Jacobians at the witness points; when `d < d_safe` already the row only
//!   forbids getting closer (`nᵀ (J_a − J_b) q̇ ≥ 0`). Zero velocity satisfies every barrier row.
//!
//! Pairs: left-arm bodies × right-arm bodies (all 64), each arm's upper arm × its own wrist and
//! hand ([`same_arm_pair_guarded`], 8 per arm), each arm's bodies × the robot's static
//! bodies (minus the jointed neighbours: links 1-2 on their own mount), each arm × the scene's
//! obstacles, and a held object × everything it can touch. A pair enters when it is closer than
//! the activation distance or than d_safe plus how far its two bodies can move this cycle (so a
//! pair left out cannot reach d_safe before the next cycle looks again). At most [`MAX_PAIRS`]
//! enter the QP: the nearest, and the report says when more were close.
//!
//! Anything but [`FilterOutcome::Solved`] returns the fallback: brake towards zero velocity (at
//! the acceleration limit when one is configured, else at once), with the reason.

use crate::clock::{NoClock, Stage, StageClock};
use nalgebra::Vector3;

use marc_ik::real;
use marc_ik::{ARM_DOF, ArmModel, Link, LinkFrames, Real};

use super::collision_model::{
    ARM_BODIES, CollisionModelSpec, GRIPPER_BODY, STATIC_BODIES, StaticBodySpec, StaticOwner,
    is_mount_neighbour, same_arm_pair_guarded,
};
use super::contacts::{AllowedContact, Exemptions};
use super::geometry::{
    Capsule, Cuboid, Shape, Sphere, bounding_sphere, closest_point_segment, proximity_within,
};
use super::qp::{ConstraintId, QpProblem, QpSettings, QpSolver, QpStatus};

/// Number of arms.
pub const ARMS: usize = 2;
/// Arm joint variables (both arms).
pub const ARM_VARS: usize = ARMS * ARM_DOF;
/// Base twist variables `(vx, vy, ω)`.
pub const BASE_VARS: usize = 3;
/// Most decision variables: 14 arm joints and the base twist.
pub const MAX_VARS: usize = ARM_VARS + BASE_VARS;
/// Most body pairs (QP rows) per cycle.
pub const MAX_PAIRS: usize = 64;
/// Most scene obstacles per cycle.
pub const MAX_OBSTACLES: usize = 16;

/// Filter parameters (they travel in the policy bundle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterConfig<T> {
    /// Control period, s.
    pub dt: T,
    /// Smallest allowed distance between bodies, d_safe, m.
    pub safety_distance: T,
    /// Pairs closer than this enter the QP, m (≥ d_safe). A minimum: a pair whose bodies can
    /// close the gap down to d_safe within one cycle (bounded by the joint speed box and each
    /// joint's lever arm to the body) enters whatever this says, so a small value costs no
    /// safety.
    pub activation_distance: T,
    /// Barrier rate γ in (0, 1]: the fraction of the distance above d_safe that one cycle may
    /// close.
    pub gamma: T,
    /// Joint position margin inside the limits, rad.
    pub joint_margin: T,
    /// Joint acceleration limits, rad/s² (per joint, same for both arms); infinity disables.
    pub joint_acceleration: [T; ARM_DOF],
    /// Objective weights of the joints (per joint, same for both arms).
    pub joint_weight: [T; ARM_DOF],
    /// Base twist speed limits (vx m/s, vy m/s, ω rad/s).
    pub base_speed: [T; BASE_VARS],
    /// Base twist acceleration limits (m/s², m/s², rad/s²); infinity disables.
    pub base_acceleration: [T; BASE_VARS],
    /// Objective weights of the base twist.
    pub base_weight: [T; BASE_VARS],
    /// QP iteration cap.
    pub max_iterations: u32,
}

impl<T: Real> FilterConfig<T> {
    /// Defaults for a 100 Hz cycle: d_safe 2 cm, activation 15 cm, γ 0.2, margin 2°, no
    /// acceleration limit, unit weights, base 0.5 m/s and 1 rad/s.
    pub fn default_100hz() -> Self {
        let inf = T::of(f64::INFINITY);
        Self {
            dt: T::of(0.01),
            safety_distance: T::of(0.02),
            activation_distance: T::of(0.15),
            gamma: T::of(0.2),
            joint_margin: T::of(2.0f64.to_radians()),
            joint_acceleration: [inf; ARM_DOF],
            joint_weight: [T::one(); ARM_DOF],
            base_speed: [T::of(0.5), T::of(0.5), T::one()],
            base_acceleration: [inf; BASE_VARS],
            base_weight: [T::one(); BASE_VARS],
            max_iterations: 200,
        }
    }

    /// Checks ranges; the first problem found.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |x: T| x > T::zero() && real::is_finite(x);
        if !pos(self.dt) {
            return Err(ConfigError::Period);
        }
        if !(pos(self.safety_distance)
            && self.activation_distance >= self.safety_distance
            && real::is_finite(self.activation_distance))
        {
            return Err(ConfigError::Distances);
        }
        if !(self.gamma > T::zero() && self.gamma <= T::one()) {
            return Err(ConfigError::Gamma);
        }
        if !(self.joint_margin >= T::zero() && real::is_finite(self.joint_margin)) {
            return Err(ConfigError::JointMargin);
        }
        let limit_ok = |x: &T| *x > T::zero();
        if !(self.joint_acceleration.iter().all(limit_ok) && self.base_acceleration.iter().all(limit_ok)) {
            return Err(ConfigError::Acceleration);
        }
        if !(self.joint_weight.iter().chain(self.base_weight.iter()).all(|&w| pos(w))) {
            return Err(ConfigError::Weight);
        }
        if !self.base_speed.iter().all(|&v| pos(v)) {
            return Err(ConfigError::BaseSpeed);
        }
        if self.max_iterations == 0 {
            return Err(ConfigError::Iterations);
        }
        Ok(())
    }
}

/// Why a [`FilterConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `dt` must be positive and finite.
    Period,
    /// `0 < safety_distance ≤ activation_distance < ∞`.
    Distances,
    /// `0 < gamma ≤ 1`.
    Gamma,
    /// The joint margin must be finite and non-negative.
    JointMargin,
    /// Acceleration limits must be positive (infinity disables them).
    Acceleration,
    /// Weights must be positive and finite.
    Weight,
    /// Base speed limits must be positive and finite.
    BaseSpeed,
    /// The iteration cap must be at least 1.
    Iterations,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Period => "filter dt must be positive and finite",
            Self::Distances => "need 0 < safety_distance <= activation_distance < infinity",
            Self::Gamma => "gamma must be in (0, 1]",
            Self::JointMargin => "joint margin must be finite and >= 0",
            Self::Acceleration => "acceleration limits must be > 0 (infinity disables)",
            Self::Weight => "objective weights must be positive and finite",
            Self::BaseSpeed => "base speed limits must be positive and finite",
            Self::Iterations => "the QP iteration cap must be at least 1",
        })
    }
}

impl core::error::Error for ConfigError {}

/// A scene obstacle for one cycle, in the robot base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle<T: Real> {
    /// Its shape.
    pub shape: Shape<T>,
    /// Whether a held object is kept clear of it (false for the surface an object is being
    /// placed on or inserted into).
    pub collides_with_held: bool,
}

/// What one cycle's filter sees.
#[derive(Clone, Copy, Debug)]
pub struct FilterInput<'a, T: Real> {
    /// Joint positions, rad: `[left, right]`.
    pub q: [[T; ARM_DOF]; ARMS],
    /// Proposed joint velocities, rad/s.
    pub qdot_ref: [[T; ARM_DOF]; ARMS],
    /// Last cycle's commanded joint velocities, rad/s (for acceleration limits).
    pub qdot_prev: [[T; ARM_DOF]; ARMS],
    /// Proposed base twist `(vx, vy, ω)`, or `None` when the base is not commanded.
    pub base_ref: Option<[T; BASE_VARS]>,
    /// Last cycle's base twist.
    pub base_prev: [T; BASE_VARS],
    /// Obstacles (world-fixed), in the robot base frame; at most [`MAX_OBSTACLES`] are used.
    pub obstacles: &'a [Obstacle<T>],
    /// Held object per arm: a capsule in that arm's link-7 frame.
    pub held: [Option<Capsule<T>>; ARMS],
    /// The pairs of parts that may touch this cycle (a gripper on the object it grasps, task 3's
    /// exchange); every other pair keeps its margin.
    pub allowed: &'a [AllowedContact],
    /// Per arm, a multiplier of its joints' objective weights (1 = the configured weights;
    /// finite and > 0, else the input is refused as [`FilterOutcome::NonFiniteInput`]). A
    /// large value gives that arm priority: the filter then changes the other arm's motion
    /// first (an arm letting go of an object, or parked beside one, must not be pushed
    /// sideways into it).
    pub arm_weight: [T; ARMS],
}

/// How the cycle's filter ended. Anything but `Solved` means the fallback was commanded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FilterOutcome {
    /// The QP was solved: the command is the safe motion nearest the proposal.
    Solved,
    /// The QP hit its iteration cap.
    MaxIterations,
    /// No motion satisfies every constraint (e.g. acceleration limits cannot stop the arm
    /// before a joint limit).
    Infeasible,
    /// A position, proposal, previous command, obstacle or held-object number was NaN or
    /// infinite, or an arm weight was not a positive finite number (checked before any
    /// geometry).
    NonFiniteInput,
}

/// The cycle's safe motion and what the filter did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterOutput<T> {
    /// Joint velocities to command, rad/s.
    pub qdot: [[T; ARM_DOF]; ARMS],
    /// Base twist to command (zero when the base is not commanded).
    pub base: [T; BASE_VARS],
    /// What happened.
    pub report: FilterReport<T>,
}

/// Diagnostics of one filter call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterReport<T> {
    /// How it ended.
    pub outcome: FilterOutcome,
    /// QP iterations.
    pub iterations: u32,
    /// Active QP constraints at the solution (bounds and barrier rows).
    pub active_constraints: u8,
    /// Active barrier rows among them.
    pub active_pairs: u8,
    /// Barrier rows in the QP (pairs within the activation distance, less those the speed and
    /// limit bounds already make unreachable this cycle).
    pub pairs_in_qp: u8,
    /// More pairs were closer than the activation distance than fit; the farthest were left out.
    pub pairs_truncated: bool,
    /// Smallest signed distance over the pairs within their activation distance (those the QP
    /// considered, including any truncated away), m; +∞ when there was none.
    pub smallest_distance: T,
    /// The command differs from the proposal.
    pub intervened: bool,
}

impl<T: Real> FilterReport<T> {
    /// The report of a proposal that went out unchanged with nothing checked: solved, no
    /// iterations, no pairs, the smallest distance +∞.
    pub fn untouched() -> Self {
        FilterReport {
            outcome: FilterOutcome::Solved,
            iterations: 0,
            active_constraints: 0,
            active_pairs: 0,
            pairs_in_qp: 0,
            pairs_truncated: false,
            smallest_distance: T::of(f64::INFINITY),
            intervened: false,
        }
    }
}

/// One of the bodies the filter knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Body {
    /// Arm `arm`'s body `body` (0..7 = links 1..7, 7 = gripper).
    Arm { arm: u8, body: u8 },
    /// A static robot body.
    Static(u8),
    /// A scene obstacle (world-fixed).
    Obstacle(u8),
    /// The object held by arm `arm` (moves with its link 7).
    Held(u8),
}

/// A pair in the QP: `a` and `b`, witness points, unit normal from b to a, signed distance.
#[derive(Clone, Copy, Debug)]
struct Pair<T: Real> {
    a: Body,
    b: Body,
    distance: T,
    point_a: Vector3<T>,
    point_b: Vector3<T>,
    normal: Vector3<T>,
}

/// The filter: robot model, configuration and the solver's workspace. No heap; about
/// `(2 · MAX_PAIRS + 2 · MAX_VARS) · MAX_VARS` scalars of workspace.
#[derive(Clone, Debug)]
pub struct SafetyFilter<T: Real> {
    config: FilterConfig<T>,
    arms: [ArmModel<T>; ARMS],
    capsules: [[(T, T, T); ARM_BODIES]; ARMS],
    statics: [(Shape<T>, StaticOwner); STATIC_BODIES],
    /// The static bodies' bounding spheres and planar extents (constant in the base frame).
    static_spheres: [Option<Sphere<T>>; STATIC_BODIES],
    static_extents: [T; STATIC_BODIES],
    /// Per arm, body and joint `j` (joint `j + 1`): an upper bound on the distance from the
    /// joint's origin to any point of the body, m, for any `q` (see [`lever_bounds`]).
    lever_bounds: [[[T; ARM_DOF]; ARM_BODIES]; ARMS],
    /// Per arm and joint: the same bound to link 7's origin (a held object adds its extent).
    chain_to_link7: [[T; ARM_DOF]; ARMS],
    solver: QpSolver<T, MAX_VARS, MAX_PAIRS>,
    problem: QpProblem<T, MAX_VARS, MAX_PAIRS>,
    pairs: [Option<Pair<T>>; MAX_PAIRS],
    pair_count: usize,
    /// QP row r is the barrier of pair `row_pair[r]` (rows implied by the bounds are left out).
    row_pair: [u8; MAX_PAIRS],
    /// Last cycle's active barrier pairs, to warm-start the next solve.
    warm_pairs: [(Body, Body); MAX_VARS],
    /// How many of `warm_pairs` are set (a prefix).
    warm_pair_count: usize,
    warm_bounds: [ConstraintId; MAX_VARS],
    warm_bound_count: usize,
}

/// Filler of the unused `warm_pairs` slots (never read: `warm_pair_count` bounds the reads).
const NO_WARM_PAIR: (Body, Body) = (Body::Static(0), Body::Static(0));

fn vec3<T: Real>(v: [f64; 3]) -> Vector3<T> {
    Vector3::new(T::of(v[0]), T::of(v[1]), T::of(v[2]))
}

fn static_shape<T: Real>(s: &StaticBodySpec) -> Shape<T> {
    match *s {
        StaticBodySpec::Box { center, half_extents } => Shape::Cuboid(Cuboid {
            pose: marc_ik::pose::pose(nalgebra::Matrix3::identity(), vec3(center)),
            half_extents: vec3(half_extents),
        }),
        StaticBodySpec::Capsule { a, b, radius } => {
            Shape::Capsule(Capsule { a: vec3(a), b: vec3(b), radius: T::of(radius) })
        }
    }
}

impl<T: Real> SafetyFilter<T> {
    /// A filter for two arms with the given collision model and configuration.
    pub fn new(
        left: ArmModel<T>,
        right: ArmModel<T>,
        collision: &CollisionModelSpec,
        config: FilterConfig<T>,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::with_valid_config(left, right, collision, config))
    }

    /// [`new`](Self::new) for a configuration that [`FilterConfig::validate`] accepted. No
    /// `Result` around the 19 KB value: built inline in the caller's destination (the
    /// controller's own field), the firmware's boot needs no temporary copy of it.
    #[inline(always)]
    pub fn with_valid_config(
        left: ArmModel<T>,
        right: ArmModel<T>,
        collision: &CollisionModelSpec,
        config: FilterConfig<T>,
    ) -> Self {
        let caps = collision.arm_bodies.map(|c| (T::of(c.z0), T::of(c.z1), T::of(c.radius)));
        let statics = collision.static_bodies.map(|(s, o)| (static_shape(&s), o));
        let (left_levers, left_chain) = lever_bounds(&left, &caps);
        let (right_levers, right_chain) = lever_bounds(&right, &caps);
        Self {
            config,
            arms: [left, right],
            capsules: [caps, caps],
            static_spheres: statics.map(|(s, _)| bounding_sphere(&s)),
            static_extents: statics.map(|(s, _)| planar_extent(&s)),
            statics,
            lever_bounds: [left_levers, right_levers],
            chain_to_link7: [left_chain, right_chain],
            solver: QpSolver::new(QpSettings {
                max_iterations: config.max_iterations,
                ..QpSettings::default()
            }),
            problem: QpProblem::new(ARM_VARS),
            pairs: [None; MAX_PAIRS],
            pair_count: 0,
            row_pair: [0; MAX_PAIRS],
            warm_pairs: [NO_WARM_PAIR; MAX_VARS],
            warm_pair_count: 0,
            warm_bounds: [0; MAX_VARS],
            warm_bound_count: 0,
        }
    }

    /// The two arm models, `[left, right]`.
    pub fn arms(&self) -> &[ArmModel<T>; ARMS] {
        &self.arms
    }

    /// The configuration in use.
    pub fn config(&self) -> &FilterConfig<T> {
        &self.config
    }

    /// The QP assembled by the last [`filter`](Self::filter) or
    /// [`build_problem`](Self::build_problem) call (variables: left joints 0..7, right joints
    /// 7..14, base twist 14..17 when commanded).
    pub fn problem(&self) -> &QpProblem<T, MAX_VARS, MAX_PAIRS> {
        &self.problem
    }

    /// Forgets the warm start (e.g. after a fault or a reset).
    pub fn reset(&mut self) {
        self.warm_pair_count = 0;
        self.warm_bound_count = 0;
    }

    /// One cycle: the safe motion nearest to the proposal, or the fallback.
    pub fn filter(&mut self, input: &FilterInput<'_, T>) -> FilterOutput<T> {
        self.filter_clocked(input, None, &mut NoClock)
    }

    /// [`filter`](Self::filter), with the arms' link frames at `input.q` where the caller has
    /// them already (`frames`: each arm's [`ArmModel::frames`] of its `input.q`, with this
    /// filter's [`arms`](Self::arms); `None`: computed here), telling `clock` the end of the
    /// assembly ([`Stage::Assembly`]) and of the QP ([`Stage::Qp`]). The same output bits
    /// either way.
    #[inline]
    pub fn filter_clocked(
        &mut self,
        input: &FilterInput<'_, T>,
        frames: Option<&[LinkFrames<T>; ARMS]>,
        clock: &mut impl StageClock,
    ) -> FilterOutput<T> {
        let mut report = FilterReport::untouched();
        let built = self.build_problem_with(input, frames);
        clock.lap(Stage::Assembly);
        let assembled = match built {
            Ok(a) => a,
            Err(outcome) => {
                report.outcome = outcome;
                self.reset();
                return self.fallback(input, report);
            }
        };
        report.pairs_in_qp = self.problem.m as u8;
        report.pairs_truncated = assembled.truncated;
        report.smallest_distance = assembled.smallest_distance;
        // Warm start: last cycle's active bounds, and the rows of pairs that were active.
        let mut warm = [0 as ConstraintId; MAX_VARS];
        let mut warm_len = 0;
        let n = self.problem.n;
        for &c in self.warm_bounds.iter().take(self.warm_bound_count) {
            if (c as usize) < 2 * n
                && let Some(w) = warm.get_mut(warm_len)
            {
                *w = c;
                warm_len += 1;
            }
        }
        for (k, &pair) in self.row_pair.iter().take(self.problem.m).enumerate() {
            let Some(Some(p)) = self.pairs.get(pair as usize) else { continue };
            let warm_pairs = self.warm_pairs.get(..self.warm_pair_count).unwrap_or(&[]);
            if warm_pairs.iter().any(|&(a, b)| a == p.a && b == p.b)
                && let Some(w) = warm.get_mut(warm_len)
            {
                *w = (2 * n + k) as ConstraintId;
                warm_len += 1;
            }
        }
        let sol = self.solver.solve(&self.problem, warm.get(..warm_len).unwrap_or(&[]));
        clock.lap(Stage::Qp);
        report.iterations = sol.iterations;
        report.outcome = match sol.status {
            QpStatus::Solved => FilterOutcome::Solved,
            QpStatus::MaxIterations => FilterOutcome::MaxIterations,
            QpStatus::Infeasible => FilterOutcome::Infeasible,
            QpStatus::InvalidInput => FilterOutcome::NonFiniteInput,
        };
        if report.outcome != FilterOutcome::Solved {
            self.reset();
            return self.fallback(input, report);
        }
        report.active_constraints = sol.active_count as u8;
        // Remember the active set for the next cycle.
        self.warm_pair_count = 0;
        self.warm_bound_count = 0;
        for &c in sol.active_set() {
            let c = c as usize;
            if c < 2 * n {
                if let Some(w) = self.warm_bounds.get_mut(self.warm_bound_count) {
                    *w = c as ConstraintId;
                    self.warm_bound_count += 1;
                }
            } else if let Some(Some(p)) =
                self.row_pair.get(c - 2 * n).and_then(|&k| self.pairs.get(k as usize))
            {
                report.active_pairs += 1;
                if let Some(w) = self.warm_pairs.get_mut(self.warm_pair_count) {
                    *w = (p.a, p.b);
                    self.warm_pair_count += 1;
                }
            }
        }
        let mut out =
            FilterOutput { qdot: [[T::zero(); ARM_DOF]; ARMS], base: [T::zero(); BASE_VARS], report };
        for (arm, qd) in out.qdot.iter_mut().enumerate() {
            for (j, v) in qd.iter_mut().enumerate() {
                *v = sol.x.get(arm * ARM_DOF + j).copied().unwrap_or(T::zero());
            }
        }
        if input.base_ref.is_some() {
            for (k, v) in out.base.iter_mut().enumerate() {
                *v = sol.x.get(ARM_VARS + k).copied().unwrap_or(T::zero());
            }
        }
        out.report.intervened = self.differs_from_proposal(input, &out);
        out
    }

    fn differs_from_proposal(&self, input: &FilterInput<'_, T>, out: &FilterOutput<T>) -> bool {
        let arms = out.qdot.iter().flatten().zip(input.qdot_ref.iter().flatten()).any(|(a, b)| a != b);
        let base = match input.base_ref {
            Some(r) => out.base.iter().zip(r.iter()).any(|(a, b)| a != b),
            None => false,
        };
        arms || base
    }

    /// Brake towards zero: at the acceleration limit when finite, else at once.
    fn fallback(&self, input: &FilterInput<'_, T>, report: FilterReport<T>) -> FilterOutput<T> {
        let dt = self.config.dt;
        let brake = |prev: T, accel: T| {
            if !real::is_finite(prev) || !real::is_finite(accel) {
                return T::zero();
            }
            let step = accel * dt;
            prev - real::clamp(prev, -step, step)
        };
        let mut out =
            FilterOutput { qdot: [[T::zero(); ARM_DOF]; ARMS], base: [T::zero(); BASE_VARS], report };
        for (qd, prev) in out.qdot.iter_mut().zip(input.qdot_prev.iter()) {
            for ((v, &p), &a) in qd.iter_mut().zip(prev.iter()).zip(self.config.joint_acceleration.iter()) {
                *v = brake(p, a);
            }
        }
        if input.base_ref.is_some() {
            for ((v, &p), &a) in
                out.base.iter_mut().zip(input.base_prev.iter()).zip(self.config.base_acceleration.iter())
            {
                *v = brake(p, a);
            }
        }
        out.report.intervened = true;
        out
    }

    /// Assembles the cycle's QP into [`problem`](Self::problem), in stages: the variables'
    /// bounds and weights, the bodies with how far each can move this cycle, the pairs near
    /// enough to matter (less the allowed contacts), and their barrier rows. `Err` for
    /// non-finite input.
    pub fn build_problem(&mut self, input: &FilterInput<'_, T>) -> Result<Assembly<T>, FilterOutcome> {
        self.build_problem_with(input, None)
    }

    /// [`build_problem`](Self::build_problem) with the link frames the caller computed (see
    /// [`filter_clocked`](Self::filter_clocked)).
    fn build_problem_with(
        &mut self,
        input: &FilterInput<'_, T>,
        frames: Option<&[LinkFrames<T>; ARMS]>,
    ) -> Result<Assembly<T>, FilterOutcome> {
        if !input_is_finite(input) {
            return Err(FilterOutcome::NonFiniteInput);
        }
        let with_base = input.base_ref.is_some();
        let n = if with_base { MAX_VARS } else { ARM_VARS };
        self.problem.clear(n);
        self.set_bounds(input);
        // Geometry.
        let computed;
        let frames = match frames {
            Some(f) => f,
            None => {
                let [left_model, right_model] = &self.arms;
                let [left_q, right_q] = &input.q;
                computed = [left_model.frames(left_q), right_model.frames(right_q)];
                &computed
            }
        };
        let (truncated, smallest) = self.collect_pairs(input, frames);
        self.push_barrier_rows(frames, n, with_base)?;
        Ok(Assembly { truncated, smallest_distance: smallest })
    }

    /// Stage 1: each variable's bounds (joint limits less the margin, speed and acceleration
    /// limits), objective weight and reference.
    #[allow(clippy::needless_range_loop)] // joint i of arm a is variable a·7 + i: indices are the point
    fn set_bounds(&mut self, input: &FilterInput<'_, T>) {
        let c = self.config;
        let dt = c.dt;
        for (arm, model) in self.arms.iter().enumerate() {
            for j in 0..ARM_DOF {
                let i = arm * ARM_DOF + j;
                let q = at2(&input.q, arm, j);
                let v = at(model.speed_limits(), j);
                let mut lo = (at(model.lower_limits(), j) + c.joint_margin - q) / dt;
                let mut hi = (at(model.upper_limits(), j) - c.joint_margin - q) / dt;
                // Already inside the margin: only forbid going further in.
                if lo > T::zero() {
                    lo = T::zero();
                }
                if hi < T::zero() {
                    hi = T::zero();
                }
                lo = max(lo, -v);
                hi = min(hi, v);
                let a = at(&c.joint_acceleration, j);
                if real::is_finite(a) {
                    let prev = at2(&input.qdot_prev, arm, j);
                    lo = max(lo, prev - a * dt);
                    hi = min(hi, prev + a * dt);
                }
                set(&mut self.problem.lower, i, lo);
                set(&mut self.problem.upper, i, hi);
                set(&mut self.problem.weight, i, at(&c.joint_weight, j) * at(&input.arm_weight, arm));
                set(&mut self.problem.reference, i, at2(&input.qdot_ref, arm, j));
            }
        }
        if let Some(base_ref) = input.base_ref {
            for k in 0..BASE_VARS {
                let i = ARM_VARS + k;
                let v = at(&c.base_speed, k);
                let (mut lo, mut hi) = (-v, v);
                let a = at(&c.base_acceleration, k);
                if real::is_finite(a) {
                    lo = max(lo, at(&input.base_prev, k) - a * dt);
                    hi = min(hi, at(&input.base_prev, k) + a * dt);
                }
                set(&mut self.problem.lower, i, lo);
                set(&mut self.problem.upper, i, hi);
                set(&mut self.problem.weight, i, at(&c.base_weight, k));
                set(&mut self.problem.reference, i, at(&base_ref, k));
            }
        }
    }

    /// Stages 2 and 3: every body with its shape, bounding sphere and reach this cycle, then
    /// the pairs within their activation distance into the pair buffer, less the allowed
    /// contacts. Returns whether the buffer overflowed and the smallest distance found, m.
    fn collect_pairs(&mut self, input: &FilterInput<'_, T>, frames: &[LinkFrames<T>; ARMS]) -> (bool, T) {
        let c = self.config;
        let dt = c.dt;
        let with_base = input.base_ref.is_some();
        let exempt = Exemptions::of(input.allowed);
        let arm_shapes = self.arm_shapes(frames);
        let held_shapes: [Option<Shape<T>>; ARMS] = core::array::from_fn(|arm| {
            let (Some(Some(h)), Some(f)) = (input.held.get(arm), frames.get(arm)) else { return None };
            let f = f.link(Link::L7);
            Some(Shape::Capsule(Capsule { a: apply(f, &h.a), b: apply(f, &h.b), radius: h.radius }))
        });
        // How far each body's points can move this cycle within the bounds just set (m): a pair
        // farther apart than d_safe plus both reaches cannot get within d_safe before the next
        // cycle, so it may stay out of the QP; a nearer one must be in, whatever the configured
        // activation distance (which is then only a minimum). A joint moves a point at most its
        // speed bound times the point's distance from the joint origin, and that distance is
        // bounded by constants of the arm (`lever_bounds`), so this costs no square roots.
        let (lower, upper) = (&self.problem.lower, &self.problem.upper);
        let speed_of = |i: usize| max(real::abs(at(lower, i)), real::abs(at(upper, i)));
        let speed_bound: [[T; ARM_DOF]; ARMS] =
            core::array::from_fn(|arm| core::array::from_fn(|j| speed_of(arm * ARM_DOF + j)));
        let sweep = |arm: usize, levers: &[T; ARM_DOF], joints: usize, extra: T| -> T {
            let mut speed = T::zero();
            let speeds = speed_bound.get(arm).map_or(&[][..], |s| &s[..]);
            for ((&v, &lever), _) in speeds.iter().zip(levers.iter()).zip(0..joints) {
                speed += v * (lever + extra);
            }
            speed * dt
        };
        // The base twist moves every robot body relative to the obstacles.
        let base_speed = |k: usize| speed_of(ARM_VARS + k);
        let base_reach = |extent: T| -> T { (base_speed(0) + base_speed(1) + base_speed(2) * extent) * dt };
        // Every body once, with its bounding sphere (computed once per cycle, not per pair).
        let mut arm_index = 0usize;
        let arm_bodies: [[Candidate<'_, T>; ARM_BODIES]; ARMS] = arm_shapes.each_ref().map(|shapes| {
            let arm = arm_index;
            arm_index += 1;
            let mut b = 0usize;
            shapes.each_ref().map(|shape| {
                let body = b;
                b += 1;
                let mut c = Candidate::new(Body::Arm { arm: arm as u8, body: body as u8 }, shape);
                let levers = self.lever_bounds.get(arm).and_then(|l| l.get(body));
                c.reach = levers.map_or(T::zero(), |l| sweep(arm, l, body_link(body).index(), T::zero()));
                if with_base {
                    c.reach += base_reach(c.planar_extent());
                }
                c
            })
        });
        let mut s_index = 0usize;
        let statics: [Candidate<'_, T>; STATIC_BODIES] = self.statics.each_ref().map(|(shape, _)| {
            let s = s_index;
            s_index += 1;
            let extent = self.static_extents.get(s).copied().unwrap_or(T::zero());
            Candidate {
                body: Body::Static(s as u8),
                shape,
                sphere: self.static_spheres.get(s).copied().flatten(),
                reach: if with_base { base_reach(extent) } else { T::zero() },
            }
        });
        let owners: [StaticOwner; STATIC_BODIES] = self.statics.map(|(_, owner)| owner);
        let obstacle_list = input.obstacles.get(..input.obstacles.len().min(MAX_OBSTACLES)).unwrap_or(&[]);
        let mut obstacles: [Option<(Candidate<'_, T>, bool)>; MAX_OBSTACLES] = [None; MAX_OBSTACLES];
        for (o, (slot, obstacle)) in obstacles.iter_mut().zip(obstacle_list.iter()).enumerate() {
            *slot =
                Some((Candidate::new(Body::Obstacle(o as u8), &obstacle.shape), obstacle.collides_with_held));
        }
        let held_bodies: [Option<Candidate<'_, T>>; ARMS] = core::array::from_fn(|arm| {
            let (Some(Some(shape)), Some(Some(local)), Some(chain)) =
                (held_shapes.get(arm), input.held.get(arm), self.chain_to_link7.get(arm))
            else {
                return None;
            };
            let mut c = Candidate::new(Body::Held(arm as u8), shape);
            // In link 7's frame: the object's farthest point from the frame origin.
            let extent = max(real::sqrt(local.a.norm_squared()), real::sqrt(local.b.norm_squared()))
                + real::abs(local.radius);
            c.reach = sweep(arm, chain, ARM_DOF, extent);
            if with_base {
                c.reach += base_reach(c.planar_extent());
            }
            Some(c)
        });
        let mut collect = Collector::new(c.activation_distance, c.safety_distance, &mut self.pairs);
        let [left_bodies, right_bodies] = &arm_bodies;
        // Left × right (in a hand-over the grippers may meet).
        for (i, a) in left_bodies.iter().enumerate() {
            for (j, b) in right_bodies.iter().enumerate() {
                if !(exempt.grippers_meet && i == GRIPPER_BODY && j == GRIPPER_BODY) {
                    collect.test(a, b);
                }
            }
        }
        // Each arm with itself: bodies far enough apart along the chain (a wrist folded back,
        // the fingers against the arm's own upper links).
        for bodies in &arm_bodies {
            for (i, a) in bodies.iter().enumerate() {
                for (j, b) in bodies.iter().enumerate().skip(i + 1) {
                    if same_arm_pair_guarded(i, j) {
                        collect.test(a, b);
                    }
                }
            }
        }
        for ((arm, bodies), held) in arm_bodies.iter().enumerate().zip(held_bodies.iter()) {
            let others = if arm == 0 { right_bodies } else { left_bodies };
            for (a, body) in bodies.iter().enumerate() {
                for (st, &owner) in statics.iter().zip(owners.iter()) {
                    if !is_mount_neighbour(arm, a, owner) {
                        collect.test(body, st);
                    }
                }
                let on_obstacles =
                    a == GRIPPER_BODY && exempt.gripper_obstacles.get(arm).copied().unwrap_or(false);
                for (ob, _) in obstacles.iter().flatten() {
                    if !on_obstacles {
                        collect.test(body, ob);
                    }
                }
            }
            if let Some(h) = held {
                let held_on_gripper = exempt.held_other_gripper.get(arm).copied().unwrap_or(false);
                for (b, body) in others.iter().enumerate() {
                    if !(held_on_gripper && b == GRIPPER_BODY) {
                        collect.test(h, body);
                    }
                }
                // Own arm: links 1-5 (link 6, 7 and the gripper hold it).
                for b in bodies.iter().take(5) {
                    collect.test(h, b);
                }
                for st in &statics {
                    collect.test(h, st);
                }
                for (ob, with_held) in obstacles.iter().flatten() {
                    if *with_held {
                        collect.test(h, ob);
                    }
                }
            }
        }
        if let [Some(h0), Some(h1)] = &held_bodies
            && !exempt.held_held
        {
            collect.test(h0, h1);
        }
        self.pair_count = collect.count;
        (collect.truncated, collect.smallest)
    }

    /// Stage 4: one barrier row per collected pair, left out where the bounds already imply
    /// it (exact presolve) or where no motion could change it.
    fn push_barrier_rows(
        &mut self,
        frames: &[LinkFrames<T>; ARMS],
        n: usize,
        with_base: bool,
    ) -> Result<(), FilterOutcome> {
        let c = self.config;
        let dt = c.dt;
        // Barrier rows. Per joint its axis `a` and origin `o`, looked up once.
        let screws: [[(Vector3<T>, Vector3<T>); ARM_DOF]; ARMS] = core::array::from_fn(|arm| {
            core::array::from_fn(|j| {
                let f = frames.get(arm);
                match (f.and_then(|f| f.joint_axis(j + 1)), f.and_then(|f| f.joint_position(j + 1))) {
                    (Some(a), Some(o)) => (a, o),
                    _ => (Vector3::zeros(), Vector3::zeros()),
                }
            })
        });
        // The speed / limit box of each variable as centre ± half-width, and a scale for the
        // presolve's rounding bound (zero past `n`: those columns are zero in every row).
        let half = T::of(0.5);
        let mut box_centre = [T::zero(); MAX_VARS];
        let mut box_half_width = [T::zero(); MAX_VARS];
        let mut box_scale = [T::zero(); MAX_VARS];
        for (i, ((centre, width), scale)) in
            box_centre.iter_mut().zip(box_half_width.iter_mut()).zip(box_scale.iter_mut()).enumerate().take(n)
        {
            let (lo, hi) = (at(&self.problem.lower, i), at(&self.problem.upper, i));
            *centre = (lo + hi) * half;
            *width = (hi - lo) * half;
            *scale = real::fabs(*centre) + *width;
        }
        // Presolve slack: a bound on the rounding error of the box minimum below, relative to
        // Σ |a_j| (|centre_j| + half-width_j); 64 ε covers the 17-term sums with room to spare.
        let presolve_slack = T::of(64.0) * T::EPSILON;
        for (k, pair) in self.pairs.iter().enumerate().take(self.pair_count) {
            let Some(p) = pair else { continue };
            let mut row = [T::zero(); MAX_VARS];
            // The base twist moves every robot body and no obstacle: it only enters the rows of
            // robot-obstacle pairs (between two robot bodies it cancels).
            let base = with_base && matches!(p.b, Body::Obstacle(_));
            add_motion(&mut row, p.a, &p.point_a, &p.normal, dt, &screws, base);
            add_motion(&mut row, p.b, &p.point_b, &p.normal, -dt, &screws, base);
            let excess = p.distance - c.safety_distance;
            // Inside the safety distance the row asks only that the gap not shrink, except
            // to the robot's own static bodies (deck, torso column, mounting plate, arm bases),
            // which it asks to reopen at the barrier's rate: measured, task 3's right wrist,
            // under the left arm holding the bolt out, drifted into the torso while "not
            // shrinking" held in the command but not in the lagging dynamic arm (0.01
            // self-collisions per episode over 1,000 dynamic episodes; 0.00 with this).
            // Between arms and with scene obstacles reopening starved the arms (task 1, right
            // placement 94 → 56 %, 8,849 fallback cycles).
            let recover = matches!(p.b, Body::Static(_)) && excess < T::zero();
            let rhs = if excess > T::zero() || recover { -c.gamma * excess } else { T::zero() };
            // One branch-free pass over the row (data-dependent jumps per entry, mispredicted
            // on signed data, cost more than the arithmetic): Σ|a| (finite check), max |a|,
            // and the minimum of a·q̇ over the box, min(a·lo, a·hi) = a·centre − |a|·half-width
            // per entry, with its rounding scale.
            let (mut sum_abs, mut lever, mut centre, mut spread, mut scale) =
                (T::zero(), T::zero(), T::zero(), T::zero(), T::zero());
            for (((&a, &m), &w), &s) in row.iter().zip(&box_centre).zip(&box_half_width).zip(&box_scale) {
                let magnitude = real::fabs(a);
                sum_abs += magnitude;
                lever = max(lever, magnitude);
                centre += a * m;
                spread += magnitude * w;
                scale += magnitude * s;
            }
            if !real::is_finite(sum_abs) {
                return Err(FilterOutcome::NonFiniteInput);
            }
            // A row whose lever arms are all below 1 µm says nothing no motion could change (a
            // link that cannot move along the normal); in f32 it would be rounding noise that
            // cuts the feasible set at random. Leave it out.
            if lever <= dt * T::of(1e-6) {
                continue;
            }
            // A reopening row asks at most half of what the box allows this row alone (the
            // most a·q̇ can be), so it never makes the problem infeasible on its own.
            let rhs = if recover { min(rhs, max(T::zero(), half * (centre + spread))) } else { rhs };
            // Implied by the bounds: even the worst motion inside the speed / limit box cannot
            // close the gap this cycle (min over the box of a·q̇ ≥ b, after rounding). Exact
            // presolve: the optimum does not change, the QP gets smaller.
            let worst = centre - spread - presolve_slack * scale;
            if worst >= rhs {
                continue;
            }
            if let Some(slot) = self.row_pair.get_mut(self.problem.m) {
                *slot = k as u8;
            }
            self.problem.push_row(&row, rhs);
        }
        Ok(())
    }

    /// World capsules of every arm body.
    fn arm_shapes(&self, frames: &[LinkFrames<T>; ARMS]) -> [[Shape<T>; ARM_BODIES]; ARMS] {
        let mut out =
            [[Shape::Capsule(Capsule { a: Vector3::zeros(), b: Vector3::zeros(), radius: T::zero() });
                ARM_BODIES]; ARMS];
        for ((shapes, capsules), f) in out.iter_mut().zip(self.capsules.iter()).zip(frames.iter()) {
            for (b, (slot, &(z0, z1, r))) in shapes.iter_mut().zip(capsules.iter()).enumerate() {
                let f = f.link(body_link(b));
                *slot = Shape::Capsule(Capsule {
                    a: apply(f, &Vector3::new(T::zero(), T::zero(), z0)),
                    b: apply(f, &Vector3::new(T::zero(), T::zero(), z1)),
                    radius: r,
                });
            }
        }
        out
    }
}

/// Adds `scale · nᵀ v(p)` for the body's point `p` to the row: its arm joints' columns, and
/// (when `base`) the base twist's, for a robot body paired with a world-fixed obstacle.
/// `screws[arm][j]` is joint `j + 1`'s axis and origin.
fn add_motion<T: Real>(
    row: &mut [T; MAX_VARS],
    body: Body,
    p: &Vector3<T>,
    n: &Vector3<T>,
    scale: T,
    screws: &[[(Vector3<T>, Vector3<T>); ARM_DOF]; ARMS],
    base: bool,
) {
    let (arm, link) = match body {
        Body::Arm { arm, body } => (Some(arm as usize), body_link(body as usize)),
        Body::Held(arm) => (Some(arm as usize), Link::L7),
        Body::Static(_) | Body::Obstacle(_) => (None, Link::Base),
    };
    if let Some(arm) = arm
        && let Some(screws) = screws.get(arm)
        && let Some(cols) = row.get_mut(arm * ARM_DOF..(arm + 1) * ARM_DOF)
    {
        // nᵀ (a × (p − o)) = a · ((p − o) × n): the Jacobian column of the joint at p,
        // projected on the normal, without building the 3x7 matrix. (Expanding it to
        // a · (p × n) − n · (a × o) saves a cross product but cancels in f32.)
        for (x, (a, o)) in cols.iter_mut().zip(screws.iter()).take(link.index()) {
            *x += scale * a.dot(&(p - o).cross(n));
        }
    }
    if base && !matches!(body, Body::Obstacle(_)) {
        // v(p) = (vx − ω p_y, vy + ω p_x, 0) in the base frame.
        if let Some([vx, vy, omega]) = row.get_mut(ARM_VARS..ARM_VARS + BASE_VARS) {
            *vx += scale * n.x;
            *vy += scale * n.y;
            *omega += scale * (n.y * p.x - n.x * p.y);
        }
    }
}

/// Per body and joint, an upper bound on the distance from the joint's origin to any point of
/// the body (m), valid at every `q`: joint `k + 1`'s origin lies on its axis, which is fixed in
/// link `k` as joint `k`'s origin is, so `|o_{k+1} − o_k|` never changes; the sum of these
/// along the chain plus the body's extent from its own link origin bounds the distance
/// (triangle inequality). Also, per joint, the chain sum to link 7's origin.
fn lever_bounds<T: Real>(
    arm: &ArmModel<T>,
    capsules: &[(T, T, T); ARM_BODIES],
) -> ([[T; ARM_DOF]; ARM_BODIES], [T; ARM_DOF]) {
    let f = arm.frames(&[T::zero(); ARM_DOF]);
    let origin = |j: usize| f.joint_position(j).unwrap_or_else(Vector3::zeros);
    // chain(j, l): Σ_{k=j}^{l−1} |o_{k+1} − o_k|, joints 1-based.
    let chain = |j: usize, l: usize| -> T {
        let mut s = T::zero();
        for k in j..l {
            s += real::sqrt((origin(k + 1) - origin(k)).norm_squared());
        }
        s
    };
    let mut body = 0usize;
    let levers = capsules.map(|(z0, z1, r)| {
        let link = body_link(body);
        body += 1;
        let l = link.index();
        let frame = f.link(link);
        let o = origin(l);
        let far =
            |z: T| real::sqrt((apply(frame, &Vector3::new(T::zero(), T::zero(), z)) - o).norm_squared());
        let extent = max(far(z0), far(z1)) + real::abs(r);
        core::array::from_fn(|j| if j < l { chain(j + 1, l) + extent } else { T::zero() })
    });
    (levers, core::array::from_fn(|j| chain(j + 1, ARM_DOF)))
}

/// Facts about an assembled problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assembly<T> {
    /// More pairs were close than fit into the QP.
    pub truncated: bool,
    /// Smallest signed distance over the pairs within their activation distance, m (+∞ when
    /// none).
    pub smallest_distance: T,
}

/// The link an arm body rides on (the gripper on link 7).
fn body_link(body: usize) -> Link {
    match body {
        0 => Link::L1,
        1 => Link::L2,
        2 => Link::L3,
        3 => Link::L4,
        4 => Link::L5,
        5 => Link::L6,
        _ => Link::L7,
    }
}

/// Squared Euclidean distance from `p` to the box (0 inside), m².
fn point_box_distance_squared<T: Real>(p: &Vector3<T>, c: &Cuboid<T>) -> T {
    let local = c.pose.rotation.matrix().transpose() * (p - c.pose.translation.vector);
    let mut s = T::zero();
    for (&x, &h) in local.iter().zip(c.half_extents.iter()) {
        let e = real::abs(x) - real::abs(h);
        if e > T::zero() {
            s += e * e;
        }
    }
    s
}

/// A point given in a frame, expressed in the frame's parent.
fn apply<T: Real>(f: &marc_ik::Pose<T>, p: &Vector3<T>) -> Vector3<T> {
    f.rotation.matrix() * p + f.translation.vector
}

fn max<T: Real>(a: T, b: T) -> T {
    if a > b { a } else { b }
}

fn min<T: Real>(a: T, b: T) -> T {
    if a < b { a } else { b }
}

fn input_is_finite<T: Real>(input: &FilterInput<'_, T>) -> bool {
    let arrays = input
        .q
        .iter()
        .chain(input.qdot_ref.iter())
        .chain(input.qdot_prev.iter())
        .flatten()
        .chain(input.base_prev.iter())
        .chain(input.base_ref.iter().flatten())
        .all(|&x| real::is_finite(x));
    let obstacles = input.obstacles.iter().take(MAX_OBSTACLES).all(|o| o.shape.is_finite());
    let held = input.held.iter().flatten().all(|h| Shape::Capsule(*h).is_finite());
    let weights = input.arm_weight.iter().all(|&w| w > T::zero() && real::is_finite(w));
    arrays && obstacles && held && weights
}

/// A body of this cycle with its shape and bounding sphere.
#[derive(Clone, Copy, Debug)]
struct Candidate<'s, T: Real> {
    body: Body,
    shape: &'s Shape<T>,
    sphere: Option<Sphere<T>>,
    /// How far its points can move this cycle, m.
    reach: T,
}

impl<'s, T: Real> Candidate<'s, T> {
    fn new(body: Body, shape: &'s Shape<T>) -> Self {
        Self { body, sphere: bounding_sphere(shape), shape, reach: T::zero() }
    }

    /// Bound on the body's distance from the base's vertical axis, m (how far a base rotation
    /// swings it).
    fn planar_extent(&self) -> T {
        sphere_planar_extent(&self.sphere)
    }
}

fn sphere_planar_extent<T: Real>(sphere: &Option<Sphere<T>>) -> T {
    match sphere {
        Some(sp) => real::sqrt(sp.center.x * sp.center.x + sp.center.y * sp.center.y) + sp.radius,
        None => T::zero(),
    }
}

fn planar_extent<T: Real>(shape: &Shape<T>) -> T {
    sphere_planar_extent(&bounding_sphere(shape))
}

/// Cheap rejection of a pair farther apart than `activation` (m), before the exact query: A's
/// bounding sphere against B's exact shape for a box (a large deck or table has a useless
/// bounding sphere), else sphere against sphere and, for a capsule B (a long beam's bounding
/// sphere is useless too), against B's core segment (one division instead of the full
/// segment-segment search). Never true for a pair nearer than `activation`
/// (`clearly_apart_never_drops_a_near_pair`). Compared squared, no square root: distance −
/// radii > activation ⇔ distance² > (activation + radii)², all terms non-negative; the segment
/// test keeps a 1e-4 relative margin on the square, far above rounding, as `proximity_within`
/// does.
fn clearly_apart<T: Real>(a: &Candidate<'_, T>, b: &Candidate<'_, T>, activation: T) -> bool {
    let Some(ba) = &a.sphere else { return false };
    match (b.shape, &b.sphere) {
        (Shape::Cuboid(c), _) => {
            let reach = activation + ba.radius;
            point_box_distance_squared(&ba.center, c) > reach * reach
        }
        (shape, Some(bb)) => {
            let reach = activation + ba.radius + bb.radius;
            if (ba.center - bb.center).norm_squared() > reach * reach {
                return true;
            }
            let Shape::Capsule(cb) = shape else { return false };
            let (_, near) = closest_point_segment(&ba.center, &cb.a, &cb.b);
            let reach = activation + ba.radius + real::fabs(cb.radius);
            (ba.center - near).norm_squared() > reach * reach * T::of(1.0001)
        }
        (_, None) => false,
    }
}

/// Collects the nearest pairs within the activation distance into the filter's fixed buffer.
struct Collector<'p, T: Real> {
    activation: T,
    safety_distance: T,
    pairs: &'p mut [Option<Pair<T>>; MAX_PAIRS],
    count: usize,
    truncated: bool,
    smallest: T,
}

impl<'p, T: Real> Collector<'p, T> {
    fn new(activation: T, safety_distance: T, pairs: &'p mut [Option<Pair<T>>; MAX_PAIRS]) -> Self {
        Self {
            activation,
            safety_distance,
            pairs,
            count: 0,
            truncated: false,
            smallest: T::of(f64::INFINITY),
        }
    }

    fn test(&mut self, a: &Candidate<'_, T>, b: &Candidate<'_, T>) {
        // This pair's activation: the configured one, or more when the two bodies can close
        // the gap down to d_safe within this cycle.
        let activation = max(self.activation, self.safety_distance + a.reach + b.reach);
        if clearly_apart(a, b, activation) {
            return;
        }
        let (sa, sb) = (a.shape, b.shape);
        let (a, b) = (a.body, b.body);
        let Some(prox) = proximity_within(sa, sb, activation) else { return };
        if prox.distance < self.smallest {
            self.smallest = prox.distance;
        }
        let pair = Pair {
            a,
            b,
            distance: prox.distance,
            point_a: prox.point_a,
            point_b: prox.point_b,
            normal: prox.normal,
        };
        if let Some(slot) = self.pairs.get_mut(self.count) {
            *slot = Some(pair);
            self.count += 1;
            return;
        }
        // Full: replace the farthest if this one is nearer.
        self.truncated = true;
        let mut far: Option<(usize, T)> = None;
        for (k, p) in self.pairs.iter().enumerate() {
            if let Some(p) = p
                && far.is_none_or(|(_, d)| p.distance > d)
            {
                far = Some((k, p.distance));
            }
        }
        if let Some((k, d)) = far
            && pair.distance < d
            && let Some(slot) = self.pairs.get_mut(k)
        {
            *slot = Some(pair);
        }
    }
}

/// `a[i]`, or NaN when `i` is out of range. Never out of range by construction (every index is
/// a joint or variable of a fixed-size array); should it ever be, NaN makes the QP refuse the
/// problem and the filter brake, instead of a panic.
#[inline]
fn at<T: Real>(a: &[T], i: usize) -> T {
    a.get(i).copied().unwrap_or(T::of(f64::NAN))
}

/// `a[arm][j]`, as [`at`].
#[inline]
fn at2<T: Real>(a: &[[T; ARM_DOF]; ARMS], arm: usize, j: usize) -> T {
    a.get(arm).map_or(T::of(f64::NAN), |row| at(row, j))
}

/// `a[i] = v` when `i` is in range (it always is: see [`at`]).
#[inline]
fn set<T: Copy>(a: &mut [T], i: usize, v: T) {
    if let Some(x) = a.get_mut(i) {
        *x = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::SHIPPED_COLLISION_MODEL;
    use marc_ik::{LEFT_ARM, RIGHT_ARM};

    /// A seeded LCG: uniform numbers in `[lo, hi)`.
    fn seeded_uniform(mut state: u64) -> impl FnMut(f64, f64) -> f64 {
        move |lo, hi| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// The cheap rejection never drops a pair that the exact query finds within the
    /// activation distance: random capsules (links, a 1.2 m beam), spheres and boxes, at
    /// random activation distances, many of them close to the pair's distance.
    #[test]
    fn clearly_apart_never_drops_a_near_pair() {
        use crate::safety::geometry::proximity;
        let mut uniform = seeded_uniform(0x0bad_5eed_1234_5678);
        let (mut near, mut rejected) = (0usize, 0usize);
        for k in 0..200_000 {
            let mut point = |spread: f64| {
                Vector3::new(uniform(-spread, spread), uniform(-spread, spread), uniform(-spread, spread))
            };
            let (c, d) = (point(0.6), point(0.6));
            let shapes = [
                Shape::Capsule(Capsule { a: c, b: c + point(0.15), radius: 0.05 }),
                Shape::Capsule(Capsule { a: c, b: c + point(0.7), radius: 0.05 }),
                Shape::Sphere(Sphere { center: c, radius: 0.03 }),
                Shape::Cuboid(Cuboid {
                    pose: marc_ik::pose::pose(marc_ik::pose::rot_z(1.0 + (k % 7) as f64), d),
                    half_extents: Vector3::new(0.3, 0.2, 0.05),
                }),
            ];
            let other = Shape::Capsule(Capsule { a: d, b: d + point(0.2), radius: 0.08 });
            for shape in &shapes {
                let (sa, sb) = if k % 2 == 0 { (&other, shape) } else { (shape, &other) };
                let Some(exact) = proximity(sa, sb) else { continue };
                // Two thirds of the activations just above the exact distance: the tightest case.
                let activation = if k % 3 == 0 {
                    uniform(0.02, 0.3)
                } else {
                    exact.distance.max(0.0) + uniform(0.0, 1e-6)
                };
                let (ca, cb) = (Candidate::new(Body::Static(0), sa), Candidate::new(Body::Static(1), sb));
                let apart = clearly_apart(&ca, &cb, activation);
                if exact.distance < activation {
                    near += 1;
                    assert!(!apart, "near pair rejected: {exact:?} activation {activation}: {sa:?} {sb:?}");
                } else if apart {
                    rejected += 1;
                }
            }
        }
        assert!(near > 100_000 && rejected > 50_000, "{near} near, {rejected} rejected");
    }

    /// The constant lever bounds hold at any configuration: no point of any body is farther
    /// from a joint's origin than the bound says.
    #[test]
    #[allow(clippy::needless_range_loop)] // j is joint j + 1 in two arrays and a frame query
    fn lever_bounds_hold_over_random_configurations() {
        let mut uniform = seeded_uniform(0x1234_5678_9abc_def0);
        let caps = SHIPPED_COLLISION_MODEL.arm_bodies.map(|c| (c.z0, c.z1, c.radius));
        for spec in [&LEFT_ARM, &RIGHT_ARM] {
            let arm = ArmModel::<f64>::new(spec).expect("arm");
            let (levers, chain) = lever_bounds(&arm, &caps);
            let mut tightest = f64::INFINITY;
            for _ in 0..2000 {
                let q: [f64; ARM_DOF] =
                    core::array::from_fn(|j| uniform(arm.lower_limits()[j], arm.upper_limits()[j]));
                let f = arm.frames(&q);
                for (b, &(z0, z1, r)) in caps.iter().enumerate() {
                    let link = body_link(b);
                    let frame = f.link(link);
                    let ends = [z0, z1].map(|z| apply(frame, &Vector3::new(0.0, 0.0, z)));
                    for j in 0..link.index() {
                        let o = f.joint_position(j + 1).expect("joint");
                        let far = ends.iter().map(|p| (p - o).norm()).fold(0.0, f64::max) + r;
                        assert!(far <= levers[b][j] + 1e-12, "body {b} joint {j}: {far} > {}", levers[b][j]);
                        tightest = tightest.min(levers[b][j] - far);
                    }
                }
                let l7 = f.link(Link::L7).translation.vector;
                for (j, &bound) in chain.iter().enumerate() {
                    let o = f.joint_position(j + 1).expect("joint");
                    assert!((l7 - o).norm() <= bound + 1e-12);
                }
            }
            // Not vacuous: at some configuration a bound is nearly reached.
            assert!(tightest < 1e-3, "bounds never tight: {tightest}");
        }
    }
}
