//! A dense dual active-set QP solver (Goldfarb & Idnani 1983) in a fixed-size workspace.
//!
//! Problem, `n ≤ N` variables, `m ≤ M` general rows:
//!
//! ```text
//!   minimise   ½ Σ_i w_i (x_i − r_i)²          (w_i > 0: a diagonal, positive Hessian)
//!   subject to lower_i ≤ x_i ≤ upper_i          (±∞ for "no bound")
//!              a_k · x ≥ b_k,  k < m
//! ```
//!
//! The variables are scaled by `√w` so that the Hessian is the identity; the problem is then the
//! nearest point of a polytope to `r`, and the Goldfarb-Idnani method keeps, for the active
//! constraints `N`, an orthogonal `J` and an upper-triangular `R` with `N = J[:, ..q] R`, updated
//! by Givens rotations when a constraint enters or leaves (O(n²) per change, no refactorisation).
//! Every iteration adds or drops one constraint; the count is capped.
//!
//! The outcome is a [`QpStatus`], not an error: the caller decides what to do when the problem is
//! infeasible or the cap is hit. Non-finite data is caught before the solver runs
//! ([`QpStatus::InvalidInput`]).
//!
//! Indexing: every array here has a const-generic length; each index is a loop variable bounded
//! by `n ≤ N`, `m ≤ M`, `q ≤ n` or a constraint id `< 2n + m`, all checked on entry, so no index
//! can be out of range. That is why this module alone allows `clippy::indexing_slicing`; the
//! proof that no bounds check survives is mechanical: the firmware's `panic_never` image
//! (controller/firmware) links only when no panic path is reachable from the control cycle,
//! and CI builds it. Where the compiler could not see a bound, the code says it with a `min`
//! or a checked access.
#![allow(clippy::indexing_slicing, clippy::needless_range_loop)]

use marc_ik::Real;
use marc_ik::real;

/// How the solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// Optimal within the tolerance.
    Solved,
    /// The iteration cap was reached first; `x` is the last (dual-feasible, maybe primal
    /// infeasible) iterate.
    MaxIterations,
    /// No point satisfies all constraints (found by the dual method: a violated constraint no
    /// combination of active ones can make room for).
    Infeasible,
    /// Sizes out of range, a non-positive or non-finite weight, NaN in the data, or a lower
    /// bound above its upper bound by more than the tolerance (that is reported as
    /// [`QpStatus::Infeasible`] instead when both are finite).
    InvalidInput,
}

/// Solver settings. Defaults: [`QpSettings::default`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings<T> {
    /// Hard cap on add/drop iterations.
    pub max_iterations: u32,
    /// A constraint counts as violated when `(a · x − b) / ‖a‖ < −feasibility_tolerance`, in the
    /// scaled variables (√w · x).
    pub feasibility_tolerance: T,
}

impl<T: Real> Default for QpSettings<T> {
    /// 200 iterations (several times the rows of a 14-variable, 64-pair filter problem that
    /// typically activates a dozen); tolerance 8 · eps (f64: 1.8e-15, f32: 9.5e-7), applied
    /// relative to the problem's scale.
    fn default() -> Self {
        Self { max_iterations: 200, feasibility_tolerance: T::EPSILON * T::of(8.0) }
    }
}

/// Identifies a constraint: bounds first (`2i`: lower bound of `x_i`, `2i + 1`: upper), then
/// rows (`2n + k`).
pub type ConstraintId = u16;

/// The problem data, in caller-owned fixed-size storage.
#[derive(Clone, Debug, PartialEq)]
pub struct QpProblem<T, const N: usize, const M: usize> {
    /// Number of variables in use (≤ N).
    pub n: usize,
    /// Number of rows in use (≤ M).
    pub m: usize,
    /// Diagonal weights `w_i` > 0.
    pub weight: [T; N],
    /// The reference (unconstrained minimiser) `r`.
    pub reference: [T; N],
    /// Lower bounds (−∞ for none).
    pub lower: [T; N],
    /// Upper bounds (+∞ for none).
    pub upper: [T; N],
    /// Row normals `a_k`.
    pub rows: [[T; N]; M],
    /// Row right-hand sides `b_k`.
    pub rhs: [T; M],
}

impl<T: Real, const N: usize, const M: usize> QpProblem<T, N, M> {
    /// An empty problem with `n` variables: unit weights, zero reference, no bounds, no rows.
    // `inline`: at the firmware's opt-level "s" the controller's boot then builds the 5 KB
    // problem in place, not in a temporary (controller/firmware/README.md, RAM).
    #[inline]
    pub fn new(n: usize) -> Self {
        Self {
            n: if n > N { N } else { n },
            m: 0,
            weight: [T::one(); N],
            reference: [T::zero(); N],
            lower: [T::of(f64::NEG_INFINITY); N],
            upper: [T::of(f64::INFINITY); N],
            rows: [[T::zero(); N]; M],
            rhs: [T::zero(); M],
        }
    }

    /// Empties the problem for `n` variables (unit weights, zero reference, no bounds, no rows)
    /// without touching the row storage: O(N), not O(N · M).
    pub fn clear(&mut self, n: usize) {
        self.n = if n > N { N } else { n };
        self.m = 0;
        self.weight = [T::one(); N];
        self.reference = [T::zero(); N];
        self.lower = [T::of(f64::NEG_INFINITY); N];
        self.upper = [T::of(f64::INFINITY); N];
    }

    /// Appends the row `a · x ≥ b`; returns `false` (and adds nothing) when all `M` are in use.
    pub fn push_row(&mut self, a: &[T; N], b: T) -> bool {
        match (self.rows.get_mut(self.m), self.rhs.get_mut(self.m)) {
            (Some(row), Some(r)) => {
                *row = *a;
                *r = b;
                self.m += 1;
                true
            }
            _ => false,
        }
    }

    /// `a_c · x − b_c` of constraint `c` in the original variables (≥ 0 when satisfied).
    pub fn slack(&self, c: ConstraintId, x: &[T; N]) -> T {
        let c = c as usize;
        let n = self.n;
        if c < 2 * n {
            let i = c / 2;
            if c.is_multiple_of(2) { x[i] - self.lower[i] } else { self.upper[i] - x[i] }
        } else if c - 2 * n < self.m {
            let k = c - 2 * n;
            dot(&self.rows[k], x, n) - self.rhs[k]
        } else {
            T::zero()
        }
    }

    /// Number of constraint ids (`2n + m`).
    pub fn constraint_count(&self) -> usize {
        2 * self.n + self.m
    }
}

/// `a[..n] · b[..n]` with four partial sums in a fixed order: the same bits on every target,
/// and four independent chains instead of one (a single running sum is latency-bound).
#[inline]
fn dot<T: Real, const N: usize>(a: &[T; N], b: &[T; N], n: usize) -> T {
    let n = if n > N { N } else { n };
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [T::zero(); 4];
    let (mut ca, mut cb) = (a.chunks_exact(4), b.chunks_exact(4));
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = T::zero();
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += *x * *y;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail
}

/// `√(a² + b²)` for a Givens rotation, `b ≠ 0`: scaled by the larger magnitude so neither
/// square overflows or underflows (libm's `hypot` is exact to the last bit but several times
/// slower, and a rotation needs no more than a correctly rounded square root gives).
#[inline]
fn givens_norm<T: Real>(a: T, b: T) -> T {
    let (fa, fb) = (real::abs(a), real::abs(b));
    let big = if fa > fb { fa } else { fb };
    let (x, y) = (fa / big, fb / big);
    big * real::sqrt(x * x + y * y)
}

/// The result of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSolution<T, const N: usize> {
    /// How it ended.
    pub status: QpStatus,
    /// The solution (original variables).
    pub x: [T; N],
    /// Add/drop iterations used.
    pub iterations: u32,
    /// Number of active constraints.
    pub active_count: usize,
    /// Active constraint ids (first `active_count` entries).
    pub active: [ConstraintId; N],
    /// Their multipliers (≥ 0), for the constraints as stated in [`QpProblem`]:
    /// `W (x − r) = Σ multiplier_c · a_c` with `a_c = ±e_i` for bounds.
    pub multiplier: [T; N],
}

impl<T: Real, const N: usize> QpSolution<T, N> {
    /// The active constraint ids.
    pub fn active_set(&self) -> &[ConstraintId] {
        self.active.get(..self.active_count).unwrap_or(&[])
    }
}

/// The solver's workspace: `J`, `R` and the scaled rows, sized at compile time.
#[derive(Clone, Debug)]
pub struct QpSolver<T, const N: usize, const M: usize> {
    settings: QpSettings<T>,
    /// √w_i.
    sqrt_w: [T; N],
    /// Scaled rows a_k / √w (per column).
    scaled_rows: [[T; N]; M],
    /// ‖scaled row‖ (bounds have norm 1).
    row_norm: [T; M],
    /// `J` stored by columns: `jt[k]` is column k of J (every J operation works on columns, so
    /// this keeps them contiguous).
    jt: [[T; N]; N],
    r: [[T; N]; N],
    active: [ConstraintId; N],
    u: [T; N],
    /// Constraints set aside for this solve: violated only at rounding level and dependent on
    /// the active ones (bit 0: lower bound / row, bit 1: upper bound).
    ignored_bounds: [u8; N],
    ignored_rows: [bool; M],
    /// Active flags, so the violation scan does not search the active list (bits as above).
    active_bounds: [u8; N],
    active_rows: [bool; M],
}

impl<T: Real, const N: usize, const M: usize> Default for QpSolver<T, N, M> {
    fn default() -> Self {
        Self::new(QpSettings::default())
    }
}

impl<T: Real, const N: usize, const M: usize> QpSolver<T, N, M> {
    /// A solver with the given settings.
    // `inline`: as `QpProblem::new`, for the 7 KB solver.
    #[inline]
    pub fn new(settings: QpSettings<T>) -> Self {
        let z = T::zero();
        Self {
            settings,
            sqrt_w: [T::one(); N],
            scaled_rows: [[z; N]; M],
            row_norm: [T::one(); M],
            jt: [[z; N]; N],
            r: [[z; N]; N],
            active: [0; N],
            u: [z; N],
            ignored_bounds: [0; N],
            ignored_rows: [false; M],
            active_bounds: [0; N],
            active_rows: [false; M],
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &QpSettings<T> {
        &self.settings
    }

    /// Solves `problem`. `warm` lists constraint ids to try first (e.g. last cycle's active set);
    /// ids out of range are ignored. The result does not depend on `warm` beyond rounding and
    /// the order of ties.
    pub fn solve(&mut self, problem: &QpProblem<T, N, M>, warm: &[ConstraintId]) -> QpSolution<T, N> {
        let n = problem.n;
        let m = problem.m;
        let mut out = QpSolution {
            status: QpStatus::InvalidInput,
            x: problem.reference,
            iterations: 0,
            active_count: 0,
            active: [0; N],
            multiplier: [T::zero(); N],
        };
        if n > N || m > M || 2 * n + m > ConstraintId::MAX as usize || !self.prepare(problem) {
            return out;
        }
        // Scaled unconstrained minimiser.
        let mut x = [T::zero(); N];
        for i in 0..n {
            x[i] = problem.reference[i] * self.sqrt_w[i];
        }
        let tol = self.settings.feasibility_tolerance * self.scale(problem, &x);
        // Crossed bounds: infeasible without iterating (the dual method would find it too).
        for i in 0..n {
            if problem.lower[i] > problem.upper[i]
                && (problem.lower[i] - problem.upper[i]) * self.sqrt_w[i] > tol
            {
                out.status = QpStatus::Infeasible;
                return out;
            }
        }
        for (row, col) in self.jt.iter_mut().enumerate() {
            for (k, v) in col.iter_mut().enumerate() {
                *v = if row == k { T::one() } else { T::zero() };
            }
        }
        self.ignored_bounds = [0; N];
        self.ignored_rows = [false; M];
        self.active_bounds = [0; N];
        self.active_rows = [false; M];
        // A dependent constraint violated by less than this (normalised, eps^¾ · scale; f64
        // 1.8e-12, f32 6.4e-6) is numerically ambiguous, not infeasible: after a few
        // near-degenerate steps the slack of a constraint exactly implied by the active ones
        // carries ~1e-13 of noise in f64.
        let eps_3_2 = T::EPSILON * real::sqrt(T::EPSILON);
        let rounding = real::sqrt(eps_3_2) * self.scale(problem, &x);
        let mut q = 0usize;
        let mut iterations = 0u32;
        let status = 'outer: loop {
            // Step 1: the most violated constraint (warm-start ids first).
            let Some((p, _)) = self.most_violated(problem, &x, warm, tol) else {
                break QpStatus::Solved;
            };
            let mut u_p = T::zero();
            // Step 2: move towards satisfying p, dropping blocking constraints on the way.
            loop {
                if iterations >= self.settings.max_iterations {
                    break 'outer QpStatus::MaxIterations;
                }
                iterations += 1;
                let mut d = [T::zero(); N];
                self.jt_times_normal(problem, p, &mut d);
                // z = J[:, q..n] d[q..n]: the step in the null space of the active normals.
                let mut z = [T::zero(); N];
                let mut z_dot_np = T::zero();
                for k in q..n {
                    z_dot_np += d[k] * d[k];
                    let col = &self.jt[k];
                    for i in 0..n {
                        z[i] += col[i] * d[k];
                    }
                }
                // r = R⁻¹ d[..q]: how the active multipliers change per unit of u_p. (`q ≤ n ≤ N`
                // always; saying so lets the compiler drop the bounds checks.)
                q = q.min(n).min(N);
                let mut r = [T::zero(); N];
                for i in (0..q).rev() {
                    let mut s = d[i];
                    for k in i + 1..q {
                        s -= self.r[i][k] * r[k];
                    }
                    r[i] = s / self.r[i][i];
                }
                // Partial step: the first active multiplier to reach zero.
                let mut t1: Option<(T, usize)> = None;
                for (k, (&rk, &uk)) in r.iter().zip(self.u.iter()).enumerate().take(q) {
                    if rk > T::zero() {
                        let t = uk / rk;
                        if t1.is_none_or(|(b, _)| t < b) {
                            t1 = Some((t, k));
                        }
                    }
                }
                let norm_p = self.normal_norm(problem, p);
                // ‖z‖ ≤ 100 eps · ‖ñ_p‖: p lies in the span of the active normals to rounding.
                let z_is_zero = z_dot_np <= T::EPSILON * T::EPSILON * T::of(1e4) * norm_p * norm_p;
                // A (nearly) dependent p violated only at rounding level: set it aside. Its step
                // would divide rounding noise by rounding noise (steps of 1e17 were seen): both
                // tests are looser than the strict one above (‖z‖ ≤ eps^¾ · ‖ñ_p‖).
                let nearly_dependent = z_dot_np <= eps_3_2 * norm_p * norm_p;
                if nearly_dependent && -self.scaled_slack(problem, p, &x) <= rounding * norm_p {
                    self.ignore(p, n);
                    continue 'outer;
                }
                // Full step: p becomes satisfied with equality.
                let t2 = if z_is_zero { None } else { Some(-self.scaled_slack(problem, p, &x) / z_dot_np) };
                let (t, full) = match (t1, t2) {
                    // p depends on the active constraints and nothing can make room.
                    (None, None) => break 'outer QpStatus::Infeasible,
                    (Some((a, _)), Some(b)) => {
                        if b <= a {
                            (b, true)
                        } else {
                            (a, false)
                        }
                    }
                    (Some((a, _)), None) => (a, false),
                    (None, Some(b)) => (b, true),
                };
                for i in 0..n {
                    x[i] += t * z[i];
                }
                for (uk, &rk) in self.u.iter_mut().zip(r.iter()).take(q) {
                    *uk -= t * rk;
                }
                u_p += t;
                if full {
                    // Add p: rotate d so that only its first q+1 entries are non-zero.
                    if q < n && self.add_constraint(&mut d, q, n) {
                        self.active[q] = p;
                        self.set_active(p, n, true);
                        self.u[q] = u_p;
                        q += 1;
                        // A new active set: what was dependent before may not be now.
                        self.ignored_bounds = [0; N];
                        self.ignored_rows = [false; M];
                    }
                    continue 'outer;
                }
                let Some((_, drop)) = t1 else { break 'outer QpStatus::Infeasible };
                let Some(&dropped) = self.active.get(drop) else { break 'outer QpStatus::Infeasible };
                self.set_active(dropped, n, false);
                q = self.drop_constraint(drop, q, n);
            }
        };
        // Original variables and multipliers.
        for i in 0..n {
            out.x[i] = x[i] / self.sqrt_w[i];
        }
        for (k, (&id, &u)) in self.active.iter().zip(self.u.iter()).enumerate().take(q) {
            let c = id as usize;
            out.active[k] = id;
            out.multiplier[k] =
                if c < 2 * n { u * self.sqrt_w.get(c / 2).copied().unwrap_or(T::one()) } else { u };
        }
        out.active_count = q;
        out.iterations = iterations;
        out.status = status;
        out
    }

    /// Scales the rows, checks the data. `false` on invalid input.
    fn prepare(&mut self, p: &QpProblem<T, N, M>) -> bool {
        // `solve` checked both; the `min` tells the compiler, which then drops the bounds checks.
        let (n, m) = (p.n.min(N), p.m.min(M));
        for i in 0..n {
            let w = p.weight[i];
            if !(w > T::zero()) || !real::is_finite(w) || !real::is_finite(p.reference[i]) {
                return false;
            }
            // NaN bounds are invalid; infinite ones mean "no bound".
            if p.lower[i].to_f64().is_nan() || p.upper[i].to_f64().is_nan() {
                return false;
            }
            self.sqrt_w[i] = real::sqrt(w);
        }
        // One division per variable, not per row entry.
        let mut inv_sqrt_w = [T::one(); N];
        for i in 0..n {
            inv_sqrt_w[i] = T::one() / self.sqrt_w[i];
        }
        for k in 0..m {
            if !real::is_finite(p.rhs[k]) {
                return false;
            }
            let mut s = T::zero();
            for i in 0..n {
                let a = p.rows[k][i];
                if !real::is_finite(a) {
                    return false;
                }
                let v = a * inv_sqrt_w[i];
                self.scaled_rows[k][i] = v;
                s += v * v;
            }
            self.row_norm[k] = real::sqrt(s);
        }
        true
    }

    /// The problem's magnitude, so the tolerance is relative: 1 + max |scaled reference|.
    /// (Not the rows' `|b| / ‖a‖`: a nearly zero row, such as a barrier between a link that
    /// cannot move along the normal and an obstacle, would blow it up.)
    fn scale(&self, p: &QpProblem<T, N, M>, x: &[T; N]) -> T {
        let mut s = T::zero();
        for i in 0..p.n.min(N) {
            let v = real::abs(x[i]);
            if v > s {
                s = v;
            }
        }
        T::one() + s
    }

    /// Scaled slack `ñ_c · x̃ − b̃_c` (negative when violated).
    #[inline]
    fn scaled_slack(&self, p: &QpProblem<T, N, M>, c: ConstraintId, x: &[T; N]) -> T {
        // Ids are `< 2n + m` by construction; an id past the arrays reads NaN (the constraint
        // then counts as not violated) instead of panicking.
        let c = c as usize;
        let n = p.n.min(N);
        let nan = T::of(f64::NAN);
        if c < 2 * n {
            let i = c / 2;
            let (xi, w) = (x.get(i).copied().unwrap_or(nan), self.sqrt_w.get(i).copied().unwrap_or(nan));
            if c.is_multiple_of(2) {
                xi - p.lower.get(i).copied().unwrap_or(nan) * w
            } else {
                p.upper.get(i).copied().unwrap_or(nan) * w - xi
            }
        } else {
            let k = c - 2 * n;
            match (self.scaled_rows.get(k), p.rhs.get(k)) {
                (Some(row), Some(&b)) => dot(row, x, n) - b,
                _ => nan,
            }
        }
    }

    fn normal_norm(&self, p: &QpProblem<T, N, M>, c: ConstraintId) -> T {
        let c = c as usize;
        let n = p.n.min(N);
        if c < 2 * n { T::one() } else { self.row_norm.get(c - 2 * n).copied().unwrap_or(T::zero()) }
    }

    /// `d = Jᵀ ñ_c`.
    fn jt_times_normal(&self, p: &QpProblem<T, N, M>, c: ConstraintId, d: &mut [T; N]) {
        let c = c as usize;
        let n = p.n.min(N);
        if c < 2 * n {
            let i = c / 2;
            let sign = if c.is_multiple_of(2) { T::one() } else { -T::one() };
            for (dk, col) in d.iter_mut().zip(self.jt.iter()).take(n) {
                *dk = sign * col.get(i).copied().unwrap_or(T::zero());
            }
        } else if let Some(a) = self.scaled_rows.get(c - 2 * n) {
            for (dk, col) in d.iter_mut().zip(self.jt.iter()).take(n) {
                *dk = dot(col, a, n);
            }
        }
    }

    fn is_active(&self, c: ConstraintId, n: usize) -> bool {
        let c = c as usize;
        if c < 2 * n {
            self.active_bounds.get(c / 2).is_some_and(|&f| f & (1 << (c % 2)) != 0)
        } else {
            self.active_rows.get(c - 2 * n).copied().unwrap_or(false)
        }
    }

    fn set_active(&mut self, c: ConstraintId, n: usize, on: bool) {
        let c = c as usize;
        if c < 2 * n {
            if let Some(f) = self.active_bounds.get_mut(c / 2) {
                if on {
                    *f |= 1 << (c % 2);
                } else {
                    *f &= !(1 << (c % 2));
                }
            }
        } else if let Some(r) = self.active_rows.get_mut(c - 2 * n) {
            *r = on;
        }
    }

    fn ignore(&mut self, c: ConstraintId, n: usize) {
        let c = c as usize;
        if c < 2 * n {
            if let Some(f) = self.ignored_bounds.get_mut(c / 2) {
                *f |= 1 << (c % 2);
            }
        } else if let Some(r) = self.ignored_rows.get_mut(c - 2 * n) {
            *r = true;
        }
    }

    fn is_ignored(&self, c: ConstraintId, n: usize) -> bool {
        let c = c as usize;
        if c < 2 * n {
            self.ignored_bounds.get(c / 2).is_none_or(|&f| f & (1 << (c % 2)) != 0)
        } else {
            self.ignored_rows.get(c - 2 * n).copied().unwrap_or(true)
        }
    }

    /// The constraint to add next: the first violated one of `warm` (in its order), else the most
    /// violated by normalised slack (lowest id on ties). Infinite bounds are never violated.
    fn most_violated(
        &self,
        p: &QpProblem<T, N, M>,
        x: &[T; N],
        warm: &[ConstraintId],
        tol: T,
    ) -> Option<(ConstraintId, T)> {
        let count = p.constraint_count();
        let violation = |c: ConstraintId| {
            let norm = self.normal_norm(p, c);
            if !(norm > T::zero()) {
                return None;
            }
            let s = self.scaled_slack(p, c, x) / norm;
            // -inf - x = -inf for an absent lower bound: `is_finite` keeps it out.
            if real::is_finite(s) && s < -tol { Some(s) } else { None }
        };
        for &c in warm {
            if (c as usize) < count
                && !self.is_active(c, p.n)
                && !self.is_ignored(c, p.n)
                && let Some(s) = violation(c)
            {
                return Some((c, s));
            }
        }
        // Full scan, in id order (lowest id wins ties): bounds first, then rows; the same
        // choice as evaluating `violation` for every id, without a call per constraint.
        let mut best: Option<(ConstraintId, T)> = None;
        let n = p.n.min(N);
        for i in 0..n {
            let w = self.sqrt_w[i];
            let flags = self.active_bounds[i] | self.ignored_bounds[i];
            // Lower bound (id 2i), then upper (2i + 1); ±∞ bounds give ±∞ slacks (never chosen).
            let lower = x[i] - p.lower[i] * w;
            if flags & 1 == 0 && real::is_finite(lower) && lower < -tol && best.is_none_or(|(_, b)| lower < b)
            {
                best = Some(((2 * i) as ConstraintId, lower));
            }
            let upper = p.upper[i] * w - x[i];
            if flags & 2 == 0 && real::is_finite(upper) && upper < -tol && best.is_none_or(|(_, b)| upper < b)
            {
                best = Some(((2 * i + 1) as ConstraintId, upper));
            }
        }
        for k in 0..p.m.min(M) {
            let norm = self.row_norm[k];
            if self.active_rows[k] || self.ignored_rows[k] || !(norm > T::zero()) {
                continue;
            }
            let s = (dot(&self.scaled_rows[k], x, n) - p.rhs[k]) / norm;
            if real::is_finite(s) && s < -tol && best.is_none_or(|(_, b)| s < b) {
                best = Some(((2 * n + k) as ConstraintId, s));
            }
        }
        let _ = count;
        best
    }

    /// Givens rotations on columns q..n of J that zero `d[q+1..n]`; then `d[..=q]` is the new
    /// column of R. Returns `false` for a dependent constraint (nothing added).
    fn add_constraint(&mut self, d: &mut [T; N], q: usize, n: usize) -> bool {
        // `q < n ≤ N` by the caller; the `min` and the checked accesses say so to the compiler
        // (at opt-level "s" it did not see `n ≤ N` here and kept a bounds check).
        let n = n.min(N);
        for k in (q + 1..n).rev() {
            let (Some(&a), Some(&b)) = (d.get(k - 1), d.get(k)) else { continue };
            if b == T::zero() {
                continue;
            }
            let Ok([dk0, dk1]) = d.get_disjoint_mut([k - 1, k]) else { continue };
            let Ok([jk0, jk1]) = self.jt.get_disjoint_mut([k - 1, k]) else { continue };
            let h = givens_norm(a, b);
            let (c, s) = (a / h, b / h);
            *dk0 = h;
            *dk1 = T::zero();
            for (t1, t2) in jk0.iter_mut().zip(jk1.iter_mut()).take(n) {
                let (a1, a2) = (*t1, *t2);
                *t1 = c * a1 + s * a2;
                *t2 = c * a2 - s * a1;
            }
        }
        // |d[q]|² = ‖d[q..n]‖² = zᵀñ_p, which the caller checked is not zero: never dependent.
        if d.get(q).is_none_or(|&dq| dq == T::zero()) {
            return false;
        }
        // Column q of R: d[..=q] above the diagonal and on it, zero below (rows q+1..n).
        for (i, (row, &di)) in self.r.iter_mut().zip(d.iter()).enumerate().take(n.max(q + 1)) {
            if let Some(x) = row.get_mut(q) {
                *x = if i <= q { di } else { T::zero() };
            }
        }
        true
    }

    /// Removes active constraint `l` (of `q`), restores R's triangle by Givens rotations on its
    /// rows (and the same on J's columns). Returns the new count.
    fn drop_constraint(&mut self, l: usize, q: usize, n: usize) -> usize {
        // `l < q ≤ n ≤ N` by the caller; the `min`s say so to the compiler (no bounds checks).
        let (n, q) = (n.min(N), q.min(n.min(N)));
        if q == 0 {
            return 0;
        }
        for k in l..q - 1 {
            if let (Some(&a), Some(&u)) = (self.active.get(k + 1), self.u.get(k + 1)) {
                self.active[k] = a;
                self.u[k] = u;
            }
            for row in self.r.iter_mut().take(q) {
                if let Some(&v) = row.get(k + 1) {
                    row[k] = v;
                }
            }
        }
        let q = q - 1;
        for row in self.r.iter_mut().take(n) {
            if let Some(x) = row.get_mut(q) {
                *x = T::zero();
            }
        }
        for k in l..q {
            // Rows k and k + 1 of R, and columns k and k + 1 of J (k + 1 ≤ q < N).
            let Ok([rk, rk1]) = self.r.get_disjoint_mut([k, k + 1]) else { continue };
            let (Some(&a), Some(&b)) = (rk.get(k), rk1.get(k)) else { continue };
            if b == T::zero() {
                continue;
            }
            let h = givens_norm(a, b);
            let (c, s) = (a / h, b / h);
            for (col, (t1, t2)) in rk.iter_mut().zip(rk1.iter_mut()).enumerate().take(q).skip(k) {
                if col == k {
                    *t1 = h;
                    *t2 = T::zero();
                } else {
                    let (a1, a2) = (*t1, *t2);
                    *t1 = c * a1 + s * a2;
                    *t2 = c * a2 - s * a1;
                }
            }
            let Ok([jk, jk1]) = self.jt.get_disjoint_mut([k, k + 1]) else { continue };
            for (t1, t2) in jk.iter_mut().zip(jk1.iter_mut()).take(n) {
                let (a1, a2) = (*t1, *t2);
                *t1 = c * a1 + s * a2;
                *t2 = c * a2 - s * a1;
            }
        }
        q
    }
}
