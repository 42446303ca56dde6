//! Closed-form inverse kinematics of the SRS arm, parameterised by the arm angle ψ.
//!
//! Method: Shimizu, Kakuya, Yoon, Kitagaki, Kosuge, "Analytical inverse kinematic computation for
//! 7-DOF redundant manipulators with joint limits and its application to redundancy resolution",
//! IEEE T-RO 24(5), 2008. All formulas run in the canonical frame of [`crate::model`]:
//!
//! 1. Wrist centre `W = p − R07 · t_wf`; `x_sw = W − S`; `cos θ4` from the law of cosines.
//! 2. Reference plane (ψ = 0): the virtual arm with θ3 = 0 reaching W gives `R03°`.
//!    Convention when `x_sw` is on the joint-1 axis (θ1° undefined): θ1° = 0.
//! 3. `R03(ψ) = As sin ψ + Bs cos ψ + Cs` and `R47(ψ) = Aw sin ψ + Bw cos ψ + Cw`; joints 1, 3, 5, 7
//!    are `atan2` of two entries ("tan type"), joints 2 and 6 `acos` of one entry ("cos type").
//! 4. Limits → ψ: each joint equals a limit where an expression `α sin ψ + β cos ψ + γ` vanishes,
//!    solved exactly (`asin`, `atan2`). Between consecutive roots a joint is inside or outside its
//!    limits throughout, so one evaluation per sub-interval classifies it. The feasible set of a
//!    branch is the intersection over the six ψ-dependent joints.
//!
//! Branches: the signs of q2 (shoulder), q4 (elbow) and q6 (wrist), in URDF joint values.
//!
//! Singular poses have answers, by convention: at θ2 = 0 (θ6 = 0) only θ1 + θ3 (θ5 + θ7) is
//! defined, and θ1 (θ5) is taken from the hint configuration when there is one, else half the
//! sum; at the stretched elbow both elbow branches coincide; with the wrist centre on the joint-1
//! axis the reference plane uses θ1° = 0.

use nalgebra::{Matrix3, Vector3};

use crate::error::IkError;
use crate::model::{ArmModel, ToolFrame};
use crate::pose::{self, Pose};
use crate::real::{self, Real};
use crate::spec::ARM_DOF;

/// One of the eight inverse-kinematics branches: the signs of joints 2, 4 and 6 (URDF values;
/// zero counts as positive).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Branch(u8);

impl Branch {
    /// All eight branches; index `i` has bit 0 = shoulder negative, bit 1 = elbow negative,
    /// bit 2 = wrist negative.
    pub const ALL: [Branch; 8] =
        [Branch(0), Branch(1), Branch(2), Branch(3), Branch(4), Branch(5), Branch(6), Branch(7)];

    /// The branch with the given signs of q2, q4, q6 (`true` = positive or zero).
    pub const fn new(shoulder_positive: bool, elbow_positive: bool, wrist_positive: bool) -> Self {
        Branch(
            (!shoulder_positive) as u8 | (((!elbow_positive) as u8) << 1) | (((!wrist_positive) as u8) << 2),
        )
    }

    /// The branch a configuration lies on.
    pub fn of<T: Real>(q: &[T; ARM_DOF]) -> Self {
        let z = T::zero();
        Self::new(q[1] >= z, q[3] >= z, q[5] >= z)
    }

    /// Index 0..8 (see [`Branch::ALL`]).
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// Sign of q2 on this branch (+1 or -1).
    pub fn shoulder<T: Real>(self) -> T {
        sign_bit(self.0 & 1)
    }
    /// Sign of q4 on this branch (+1 or -1).
    pub fn elbow<T: Real>(self) -> T {
        sign_bit(self.0 & 2)
    }
    /// Sign of q6 on this branch (+1 or -1).
    pub fn wrist<T: Real>(self) -> T {
        sign_bit(self.0 & 4)
    }
}

impl core::fmt::Display for Branch {
    /// The signs of q2, q4, q6, e.g. `+-+`.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        for bit in [1u8, 2, 4] {
            f.write_str(if self.0 & bit == 0 { "+" } else { "-" })?;
        }
        Ok(())
    }
}

fn sign_bit<T: Real>(bit: u8) -> T {
    if bit == 0 { T::one() } else { -T::one() }
}

/// One inverse-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution<T> {
    /// Joint values, rad, each wrapped into (-π, π].
    pub q: [T; ARM_DOF],
    /// The branch it lies on.
    pub branch: Branch,
    /// Whether every joint is within its limits.
    pub within_limits: bool,
}

/// Most disjoint ψ intervals a feasible set can have: six joints with at most three allowed
/// arcs each bound the intersection by 6 · 3 = 18; 24 leaves headroom.
pub const MAX_PSI_INTERVALS: usize = 24;

/// A set of disjoint closed intervals of the arm angle ψ within [-π, π], sorted. The two ends of
/// the range are the same angle: an interval ending at π continues one starting at -π.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsiIntervals<T> {
    len: usize,
    lo: [T; MAX_PSI_INTERVALS],
    hi: [T; MAX_PSI_INTERVALS],
}

impl<T: Real> PsiIntervals<T> {
    /// No ψ at all.
    pub fn empty() -> Self {
        Self { len: 0, lo: [T::zero(); MAX_PSI_INTERVALS], hi: [T::zero(); MAX_PSI_INTERVALS] }
    }

    /// Every ψ.
    pub fn full() -> Self {
        let mut s = Self::empty();
        s.push(-T::pi(), T::pi());
        s
    }

    /// Number of intervals.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no ψ is feasible.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The intervals as `(lo, hi)` pairs, rad.
    pub fn iter(&self) -> impl Iterator<Item = (T, T)> + '_ {
        self.lo.iter().zip(self.hi.iter()).take(self.len).map(|(&a, &b)| (a, b))
    }

    /// Total length of the feasible set, rad.
    pub fn measure(&self) -> T {
        self.iter().fold(T::zero(), |acc, (a, b)| acc + (b - a))
    }

    /// Whether `psi` lies in the set.
    pub fn contains(&self, psi: T) -> bool {
        self.iter().any(|(a, b)| psi >= a && psi <= b)
    }

    /// Appends an interval after the last one (merging when they touch). Silently drops it when
    /// full, which the capacity bound above rules out.
    fn push(&mut self, lo: T, hi: T) {
        if let Some(last_hi) = self.len.checked_sub(1).and_then(|i| self.hi.get_mut(i))
            && lo <= *last_hi
        {
            if hi > *last_hi {
                *last_hi = hi;
            }
            return;
        }
        if let (Some(l), Some(h)) = (self.lo.get_mut(self.len), self.hi.get_mut(self.len)) {
            *l = lo;
            *h = hi;
            self.len += 1;
        }
    }

    /// The intersection of two sets.
    pub fn intersect(&self, other: &Self) -> Self {
        let mut out = Self::empty();
        let (mut i, mut j) = (0, 0);
        // Each pass advances i or j: at most len + other.len passes.
        while let (Some(&a0), Some(&a1), Some(&b0), Some(&b1)) = (
            self.lo.get(i).filter(|_| i < self.len),
            self.hi.get(i),
            other.lo.get(j).filter(|_| j < other.len),
            other.hi.get(j),
        ) {
            let lo = if a0 > b0 { a0 } else { b0 };
            let hi = if a1 < b1 { a1 } else { b1 };
            if lo <= hi {
                out.push(lo, hi);
            }
            if a1 < b1 { i += 1 } else { j += 1 }
        }
        out
    }

    /// The point of the set nearest to `psi` along the circle, and the interval it lies in.
    pub fn nearest(&self, psi: T) -> Option<(T, (T, T))> {
        let mut best: Option<(T, T, (T, T))> = None;
        for (a, b) in self.iter() {
            let (x, d) = if psi >= a && psi <= b {
                (psi, T::zero())
            } else {
                let da = real::abs(real::wrap_angle(a - psi));
                let db = real::abs(real::wrap_angle(b - psi));
                if da <= db { (a, da) } else { (b, db) }
            };
            if best.is_none_or(|(_, bd, _)| d < bd) {
                best = Some((x, d, (a, b)));
            }
        }
        best.map(|(x, _, iv)| (x, iv))
    }
}

/// The ψ-dependent terms of one elbow sign: `R03(ψ) = as sψ + bs cψ + cs`,
/// `R47(ψ) = aw sψ + bw cψ + cw` (canonical frame).
#[derive(Clone, Copy, Debug, PartialEq)]
struct ElbowTerms<T> {
    /// Canonical elbow angle θ4, rad.
    theta4: T,
    as_: Matrix3<T>,
    bs: Matrix3<T>,
    cs: Matrix3<T>,
    aw: Matrix3<T>,
    bw: Matrix3<T>,
    cw: Matrix3<T>,
}

/// The reference shoulder rotation `R03°` (θ3 = 0) that reaches wrist centre `w` (canonical, m)
/// with canonical elbow angle `theta4`, and the unit shoulder-wrist direction.
fn reference_shoulder<T: Real>(arm: &ArmModel<T>, w: &Vector3<T>, theta4: T) -> (Matrix3<T>, Vector3<T>) {
    let d = &arm.dims;
    let vx = d.d_ew * real::sin(theta4);
    let vz = d.d_se + d.d_ew * real::cos(theta4);
    let r = real::hypot(w.x, w.y);
    let theta1 =
        if r > T::EPSILON * T::of(16.0) * (d.d_se + d.d_ew) { real::atan2(w.y, w.x) } else { T::zero() };
    let theta2 = real::atan2(r, w.z) - real::atan2(vx, vz);
    let l = w.norm();
    (pose::rot_z(theta1) * pose::rot_y(theta2), w / l)
}

/// Decomposes `m = Rz(a) Ry(b) Rz(c)` with `sign(b) = sigma`. Near `b = 0` (or π) only `a + c`
/// (or `a − c`) is defined: `a` is then taken from `hint` (or split evenly) and `c` from the sum,
/// which is accurate to rounding whatever the conditioning of `a`.
fn zyz<T: Real>(m: &Matrix3<T>, sigma: T, hint: Option<T>) -> [T; 3] {
    let sxy = real::hypot(m[(0, 2)], m[(1, 2)]);
    // atan2, not acos(m22): acos loses half the digits near b = 0 (f32: 5e-4 rad).
    let b = sigma * real::atan2(sxy, m[(2, 2)]);
    let upright = m[(2, 2)] >= T::zero();
    let combined = if upright {
        real::atan2(m[(1, 0)] - m[(0, 1)], m[(0, 0)] + m[(1, 1)])
    } else {
        real::atan2(-(m[(1, 0)] + m[(0, 1)]), m[(1, 1)] - m[(0, 0)])
    };
    let half = T::one() / (T::one() + T::one());
    let a = if sxy > T::EPSILON * T::of(64.0) {
        real::atan2(sigma * m[(1, 2)], sigma * m[(0, 2)])
    } else {
        hint.unwrap_or(combined * half)
    };
    let c = if upright { real::wrap_angle(combined - a) } else { real::wrap_angle(a - combined) };
    [real::wrap_angle(a), b, c]
}

/// Where the tan-type or cos-type joint functions read their matrix entries.
#[derive(Clone, Copy)]
enum JointFunction {
    /// `θ = atan2(σ N, σ · d_sign · D)` with N = m[n], D = m[d].
    Tan { n: (usize, usize), d: (usize, usize), d_sign: i8 },
    /// `θ = σ acos(m[e])`.
    Cos { e: (usize, usize) },
}

/// The six ψ-dependent canonical joints: (joint index, wrist?, function).
const PSI_JOINTS: [(usize, bool, JointFunction); 6] = [
    (0, false, JointFunction::Tan { n: (1, 2), d: (0, 2), d_sign: 1 }),
    (1, false, JointFunction::Cos { e: (2, 2) }),
    (2, false, JointFunction::Tan { n: (2, 1), d: (2, 0), d_sign: -1 }),
    (4, true, JointFunction::Tan { n: (1, 2), d: (0, 2), d_sign: 1 }),
    (5, true, JointFunction::Cos { e: (2, 2) }),
    (6, true, JointFunction::Tan { n: (2, 1), d: (2, 0), d_sign: -1 }),
];

/// `a sin ψ + b cos ψ + c` coefficients of one matrix entry.
fn entry<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>, c: &Matrix3<T>, rc: (usize, usize)) -> [T; 3] {
    // `rc` comes from the constant JOINT_FUNCTIONS table (rows and columns < 3); `get` keeps
    // the bounds check out of the firmware (a miss would give NaN, and no solution).
    let at = |m: &Matrix3<T>| m.get(rc).copied().unwrap_or(T::of(f64::NAN));
    [at(a), at(b), at(c)]
}

fn eval<T: Real>(k: &[T; 3], s: T, c: T) -> T {
    k[0] * s + k[1] * c + k[2]
}

/// Roots in (-π, π] of `α sin ψ + β cos ψ + γ = 0`; returns how many (0..=2) were written.
fn sinusoid_roots<T: Real>(alpha: T, beta: T, gamma: T, out: &mut [T; 2]) -> usize {
    let rho = real::hypot(alpha, beta);
    if !(rho > T::EPSILON * T::of(16.0)) {
        return 0;
    }
    let k = -gamma / rho;
    if real::abs(k) > T::one() {
        return 0;
    }
    let phi = real::atan2(beta, alpha);
    let s = real::asin_clamped(k);
    out[0] = real::wrap_angle(s - phi);
    out[1] = real::wrap_angle(T::pi() - s - phi);
    2
}

/// Inverse kinematics for one target pose, for any arm angle and branch. Build it once per
/// target: the ψ-independent work (wrist centre, elbow angle, the A/B/C matrices) is done here.
#[derive(Clone, Copy, Debug)]
pub struct SwivelSolver<'m, T: Real> {
    arm: &'m ArmModel<T>,
    /// Index 0: elbow-positive branches (URDF q4 ≥ 0), 1: elbow-negative.
    elbow: [ElbowTerms<T>; 2],
}

impl<'m, T: Real> SwivelSolver<'m, T> {
    /// Prepares the solution for `target` (the pose of `frame` in the robot base frame).
    pub fn new(arm: &'m ArmModel<T>, target: &Pose<T>, frame: ToolFrame) -> Result<Self, IkError> {
        if !pose::pose_is_finite(target) {
            return Err(IkError::NonFiniteInput);
        }
        let flange = target * arm.tool_offset(frame).inverse();
        let p = arm.base_to_canonical.inverse() * flange;
        let wf = &arm.wrist_to_flange;
        let r07 = p.rotation.matrix() * wf.rotation.matrix().transpose();
        let w = p.translation.vector - r07 * wf.translation.vector;
        let d = &arm.dims;
        let l2 = w.norm_squared();
        let two = T::one() + T::one();
        let c4 = (l2 - d.d_se * d.d_se - d.d_ew * d.d_ew) / (two * d.d_se * d.d_ew);
        // Rounding may put the stretched or folded arm a few ulps beyond ±1; farther is out of
        // reach. Huge inputs give huge c4 and land here too.
        let tol = T::EPSILON * T::of(64.0);
        if !real::is_finite(c4) || c4 > T::one() + tol || c4 < -T::one() - tol {
            return Err(IkError::Unreachable);
        }
        let theta4_abs = real::acos_clamped(c4);
        let s4 = arm.sign[3];
        let make = |urdf_elbow_sign: T| {
            let theta4 = urdf_elbow_sign * s4 * theta4_abs;
            let (r03_ref, u) = reference_shoulder(arm, &w, theta4);
            let skew = pose::skew(&u);
            let as_ = skew * r03_ref;
            let bs = -(skew * skew) * r03_ref;
            let cs = (u * u.transpose()) * r03_ref;
            let r34t = pose::rot_y(theta4).transpose();
            ElbowTerms {
                theta4,
                aw: r34t * as_.transpose() * r07,
                bw: r34t * bs.transpose() * r07,
                cw: r34t * cs.transpose() * r07,
                as_,
                bs,
                cs,
            }
        };
        Ok(Self { arm, elbow: [make(T::one()), make(-T::one())] })
    }

    fn terms(&self, branch: Branch) -> &ElbowTerms<T> {
        if branch.elbow::<T>() > T::zero() { &self.elbow[0] } else { &self.elbow[1] }
    }

    /// The solution on `branch` at arm angle `psi` (rad), whether or not it is within limits.
    /// `hint` (a configuration) chooses θ1/θ3 and θ5/θ7 at the exact θ2 = 0 / θ6 = 0
    /// singularities, where only their sum is defined.
    pub fn solve_with_hint(
        &self,
        psi: T,
        branch: Branch,
        hint: Option<&[T; ARM_DOF]>,
    ) -> Result<Solution<T>, IkError> {
        if !real::is_finite(psi) {
            return Err(IkError::NonFiniteInput);
        }
        let arm = self.arm;
        let t = self.terms(branch);
        let (s, c) = real::sin_cos(psi);
        let r03 = t.as_ * s + t.bs * c + t.cs;
        let r47 = t.aw * s + t.bw * c + t.cw;
        let sigma_s = branch.shoulder::<T>() * arm.sign[1];
        let sigma_w = branch.wrist::<T>() * arm.sign[5];
        let hint_c = hint.map(|q| arm.to_canonical(q));
        let sh = zyz(&r03, sigma_s, hint_c.map(|h| h[0]));
        let wr = zyz(&r47, sigma_w, hint_c.map(|h| h[4]));
        let theta = [sh[0], sh[1], sh[2], t.theta4, wr[0], wr[1], wr[2]];
        let mut q = [T::zero(); ARM_DOF];
        for i in 0..ARM_DOF {
            q[i] = real::wrap_angle(arm.sign[i] * theta[i]);
        }
        // A finite target whose numbers overflow the computation (a "rotation" with entries
        // near f32::MAX, say) must not come back as a NaN configuration.
        if !q.iter().all(|&x| real::is_finite(x)) {
            return Err(IkError::NonFiniteInput);
        }
        Ok(Solution { q, branch, within_limits: arm.within_limits(&q) })
    }

    /// The solution on `branch` at arm angle `psi` (rad), whether or not it is within limits.
    pub fn solve(&self, psi: T, branch: Branch) -> Result<Solution<T>, IkError> {
        self.solve_with_hint(psi, branch, None)
    }

    /// All eight branches at arm angle `psi`.
    pub fn solve_all(&self, psi: T) -> Result<[Solution<T>; 8], IkError> {
        let mut out = [Solution { q: [T::zero(); ARM_DOF], branch: Branch(0), within_limits: false }; 8];
        for (o, b) in out.iter_mut().zip(Branch::ALL) {
            *o = self.solve(psi, b)?;
        }
        Ok(out)
    }

    /// The arm angles (rad) at which `branch` keeps every joint within its limits, in closed form.
    pub fn feasible_psi(&self, branch: Branch) -> PsiIntervals<T> {
        let elbow = self.elbow_feasibility(branch.elbow::<T>() > T::zero());
        elbow.branch(self.arm, branch)
    }

    /// The feasible ψ sets of all eight branches (index = [`Branch::index`]). Cheaper than eight
    /// [`feasible_psi`](Self::feasible_psi) calls: the roots and classifications are shared by
    /// the four branches of each elbow sign.
    pub fn feasible_psi_all(&self) -> [PsiIntervals<T>; 8] {
        let up = self.elbow_feasibility(true);
        let down = self.elbow_feasibility(false);
        Branch::ALL.map(|b| {
            if b.elbow::<T>() > T::zero() { up.branch(self.arm, b) } else { down.branch(self.arm, b) }
        })
    }

    /// Allowed ψ per side (shoulder joints 1-3, wrist joints 5-7) and per sign of the middle joint
    /// of that side, for one elbow sign.
    fn elbow_feasibility(&self, elbow_positive: bool) -> ElbowFeasibility<T> {
        let arm = self.arm;
        let t = if elbow_positive { &self.elbow[0] } else { &self.elbow[1] };
        let q4 = arm.sign[3] * t.theta4;
        let mut out = ElbowFeasibility {
            elbow_ok: q4 >= arm.lower[3] && q4 <= arm.upper[3],
            shoulder: [PsiIntervals::full(); 2],
            wrist: [PsiIntervals::full(); 2],
        };
        if !out.elbow_ok {
            return out;
        }
        for &(j, wrist, f) in PSI_JOINTS.iter() {
            let (a, b, c) = if wrist { (&t.aw, &t.bw, &t.cw) } else { (&t.as_, &t.bs, &t.cs) };
            let pair = self.joint_intervals(j, f, a, b, c);
            let side = if wrist { &mut out.wrist } else { &mut out.shoulder };
            for (s, p) in side.iter_mut().zip(pair.iter()) {
                *s = s.intersect(p);
            }
        }
        out
    }

    /// Allowed ψ of canonical joint `j`, for σ = +1 (index 0) and σ = −1 (index 1), where σ is
    /// the canonical sign of the middle joint (θ2 or θ6) of its side. σ flips both arguments of
    /// the tan-type `atan2` (θ moves by π) and the sign of the cos-type angle, but not the roots:
    /// one set of roots and one evaluation per sub-interval serve both.
    fn joint_intervals(
        &self,
        j: usize,
        f: JointFunction,
        a: &Matrix3<T>,
        b: &Matrix3<T>,
        c: &Matrix3<T>,
    ) -> [PsiIntervals<T>; 2] {
        let arm = self.arm;
        let nan = T::of(f64::NAN);
        let [lo, hi] = arm.canonical_limits.get(j).copied().unwrap_or([nan, nan]);
        let [(sin_lo, cos_lo), (sin_hi, cos_hi)] =
            arm.canonical_limit_sin_cos.get(j).copied().unwrap_or([(nan, nan), (nan, nan)]);
        let mut points = [T::zero(); 6];
        points[0] = -T::pi();
        let mut n = 1;
        let mut roots = [T::zero(); 2];
        let mut add_roots = |k: [T; 3], points: &mut [T; 6]| {
            let m = sinusoid_roots(k[0], k[1], k[2], &mut roots);
            for &r in roots.iter().take(m) {
                if let Some(p) = points.get_mut(n) {
                    *p = r;
                    n += 1;
                }
            }
        };
        let value: [[T; 3]; 2] = match f {
            JointFunction::Tan { n: ni, d: di, d_sign } => {
                let ds = if d_sign < 0 { -T::one() } else { T::one() };
                let num = entry(a, b, c, ni);
                let den = entry(a, b, c, di).map(|x| x * ds);
                // θ = limit  ⇔  N cos(limit) − D sin(limit) = 0 (on one of the two half-lines).
                // Destructured, not indexed: no bounds check survives at opt-level "s".
                let ([n0, n1, n2], [d0, d1, d2]) = (num, den);
                for (sl, cl) in [(sin_lo, cos_lo), (sin_hi, cos_hi)] {
                    add_roots([n0 * cl - d0 * sl, n1 * cl - d1 * sl, n2 * cl - d2 * sl], &mut points);
                }
                [num, den]
            }
            JointFunction::Cos { e } => {
                let x = entry(a, b, c, e);
                for cl in [cos_lo, cos_hi] {
                    add_roots([x[0], x[1], x[2] - cl], &mut points);
                }
                [x, [T::zero(); 3]]
            }
        };
        if let Some(p) = points.get_mut(n) {
            *p = T::pi();
            n += 1;
        }
        let pts = points.get_mut(..n).unwrap_or(&mut []);
        insertion_sort(pts);
        let half = T::one() / (T::one() + T::one());
        let mut out = [PsiIntervals::empty(); 2];
        for w in pts.windows(2) {
            let (p0, p1) = (w[0], w[1]);
            if !(p1 > p0) {
                continue;
            }
            let mid = (p0 + p1) * half;
            let (sm, cm) = real::sin_cos(mid);
            let (theta_pos, theta_neg) = match f {
                JointFunction::Tan { .. } => {
                    let th = real::atan2(eval(&value[0], sm, cm), eval(&value[1], sm, cm));
                    // atan2(−y, −x) = θ ∓ π, to rounding (the classification only needs that).
                    (th, if th > T::zero() { th - T::pi() } else { th + T::pi() })
                }
                JointFunction::Cos { .. } => {
                    let th = real::acos_clamped(eval(&value[0], sm, cm));
                    (th, -th)
                }
            };
            for (o, th) in out.iter_mut().zip([theta_pos, theta_neg]) {
                if th >= lo && th <= hi {
                    o.push(p0, p1);
                }
            }
        }
        out
    }
}

/// Allowed ψ of both sides of the arm for one elbow sign (see
/// [`SwivelSolver::elbow_feasibility`]).
#[derive(Clone, Copy, Debug)]
struct ElbowFeasibility<T> {
    /// θ4 of this elbow sign is within its limits.
    elbow_ok: bool,
    /// Joints 1-3, for canonical sign(θ2) = +1 (index 0) and −1 (index 1).
    shoulder: [PsiIntervals<T>; 2],
    /// Joints 5-7, for canonical sign(θ6) = +1 and −1.
    wrist: [PsiIntervals<T>; 2],
}

impl<T: Real> ElbowFeasibility<T> {
    fn branch(&self, arm: &ArmModel<T>, branch: Branch) -> PsiIntervals<T> {
        if !self.elbow_ok {
            return PsiIntervals::empty();
        }
        let index = |s: T| if s > T::zero() { 0 } else { 1 };
        let s = index(branch.shoulder::<T>() * arm.sign[1]);
        let w = index(branch.wrist::<T>() * arm.sign[5]);
        self.shoulder[s].intersect(&self.wrist[w])
    }
}

fn insertion_sort<T: Real>(v: &mut [T]) {
    for i in 1..v.len() {
        let mut j = i;
        while j > 0 && v[j - 1] > v[j] {
            v.swap(j - 1, j);
            j -= 1;
        }
    }
}

impl<T: Real> ArmModel<T> {
    /// The arm angle ψ (rad, in (-π, π]) of configuration `q`: the rotation of the
    /// shoulder-elbow-wrist plane about the shoulder-wrist axis, measured from the reference plane
    /// of `q`'s elbow branch. Defined for every finite `q` (at the stretched elbow it is still the
    /// rotation of the upper arm about that axis).
    pub fn arm_angle(&self, q: &[T; ARM_DOF]) -> Result<T, IkError> {
        if !q.iter().all(|&x| real::is_finite(x)) {
            return Err(IkError::NonFiniteInput);
        }
        let th = self.to_canonical(q);
        let r03 = pose::rot_z(th[0]) * pose::rot_y(th[1]) * pose::rot_z(th[2]);
        let d = &self.dims;
        let v = Vector3::new(d.d_ew * real::sin(th[3]), T::zero(), d.d_se + d.d_ew * real::cos(th[3]));
        let w = r03 * v;
        let (r03_ref, u) = reference_shoulder(self, &w, th[3]);
        let m = r03 * r03_ref.transpose();
        let half = T::one() / (T::one() + T::one());
        let sin_psi =
            (u.x * (m[(2, 1)] - m[(1, 2)]) + u.y * (m[(0, 2)] - m[(2, 0)]) + u.z * (m[(1, 0)] - m[(0, 1)]))
                * half;
        let cos_psi = (m.trace() - T::one()) * half;
        Ok(real::atan2(sin_psi, cos_psi))
    }

    /// The solution on `branch` at arm angle `psi` for `target` (pose of `frame`), if it is within
    /// the joint limits.
    pub fn solve(
        &self,
        target: &Pose<T>,
        frame: ToolFrame,
        psi: T,
        branch: Branch,
    ) -> Result<[T; ARM_DOF], IkError> {
        let sol = SwivelSolver::new(self, target, frame)?.solve(psi, branch)?;
        if sol.within_limits { Ok(sol.q) } else { Err(IkError::OutsideJointLimits) }
    }

    /// All eight branches at arm angle `psi` (some may be outside the limits: see
    /// [`Solution::within_limits`]).
    pub fn solve_all(&self, target: &Pose<T>, frame: ToolFrame, psi: T) -> Result<[Solution<T>; 8], IkError> {
        SwivelSolver::new(self, target, frame)?.solve_all(psi)
    }

    /// The in-limits solution for `target` (pose of `frame`) nearest to `q_current`.
    ///
    /// For each branch the arm angle is `q_current`'s own ψ when that is feasible, else the
    /// nearest point of the branch's feasible ψ set (a hair inside it); the branch whose
    /// solution is closest to `q_current` (Euclidean, rad) wins. Branches that flip the sign of
    /// q2, q4 or q6 are at least `|q_current_j|` away in that joint, which prunes them cheaply.
    pub fn solve_nearest(
        &self,
        target: &Pose<T>,
        frame: ToolFrame,
        q_current: &[T; ARM_DOF],
    ) -> Result<Solution<T>, IkError> {
        let psi0 = self.arm_angle(q_current)?;
        let solver = SwivelSolver::new(self, target, frame)?;
        let own = Branch::of(q_current);
        let distance = |q: &[T; ARM_DOF]| {
            q.iter().zip(q_current.iter()).fold(T::zero(), |acc, (&a, &b)| acc + (a - b) * (a - b))
        };
        // Lower bound of each branch's distance; visit in increasing order (the own branch, bound
        // 0, first: it is usually the answer and then prunes the other seven).
        // q2, q4, q6 destructured, not indexed: no bounds check survives at opt-level "s".
        let [_, q2, _, q4, _, q6, _] = *q_current;
        let mut order = Branch::ALL.map(|b| {
            let flipped = b.0 ^ own.0;
            let mut bound = T::zero();
            for (bit, qj) in [(1u8, q2), (2, q4), (4, q6)] {
                if flipped & bit != 0 {
                    bound += qj * qj;
                }
            }
            (bound, b)
        });
        for i in 1..order.len() {
            let mut j = i;
            while j > 0 && order[j - 1].0 > order[j].0 {
                order.swap(j - 1, j);
                j -= 1;
            }
        }
        let mut feasibility: [Option<ElbowFeasibility<T>>; 2] = [None, None];
        let mut best: Option<(T, Solution<T>)> = None;
        for (bound, branch) in order {
            if best.is_some_and(|(d, _)| bound >= d) {
                break;
            }
            let Some(sol) = self.nearest_on_branch(&solver, branch, psi0, q_current, &mut feasibility)?
            else {
                continue;
            };
            let d = distance(&sol.q);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, sol));
            }
        }
        best.map(|(_, s)| s).ok_or(IkError::OutsideJointLimits)
    }

    fn nearest_on_branch(
        &self,
        solver: &SwivelSolver<'_, T>,
        branch: Branch,
        psi0: T,
        hint: &[T; ARM_DOF],
        feasibility: &mut [Option<ElbowFeasibility<T>>; 2],
    ) -> Result<Option<Solution<T>>, IkError> {
        let direct = solver.solve_with_hint(psi0, branch, Some(hint))?;
        if direct.within_limits {
            return Ok(Some(direct));
        }
        let up = branch.elbow::<T>() > T::zero();
        let slot = if up { &mut feasibility[0] } else { &mut feasibility[1] };
        let elbow = *slot.get_or_insert_with(|| solver.elbow_feasibility(up));
        let set = elbow.branch(self, branch);
        let Some((psi, (lo, hi))) = set.nearest(psi0) else {
            return Ok(None);
        };
        // Step a hair inside the interval: at its very end one joint sits exactly on its limit
        // and rounding may put it just outside.
        let half = T::one() / (T::one() + T::one());
        let inset = {
            let e = T::EPSILON * T::of(1e4);
            let w = (hi - lo) * half;
            if e < w { e } else { w }
        };
        let candidates = [real::clamp(psi, lo + inset, hi - inset), (lo + hi) * half];
        for c in candidates {
            let sol = solver.solve_with_hint(c, branch, Some(hint))?;
            if sol.within_limits {
                return Ok(Some(sol));
            }
        }
        Ok(None)
    }
}
