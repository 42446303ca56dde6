//! Shared test helpers: a seeded RNG and the clarabel oracle for QP problems.
#![allow(dead_code, clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use marc_controller::safety::qp::{QpProblem, QpSolution, QpStatus};

#[path = "../../../tests/support/seeded_rng.rs"]
mod seeded_rng;
#[allow(unused_imports)] // not every test crate that includes this module draws numbers
pub use seeded_rng::Rng;

/// What clarabel says about a problem.
pub enum Oracle {
    Solved(Vec<f64>),
    Infeasible,
    Other(String),
}

/// Solves `problem` with clarabel (tight tolerances).
pub fn clarabel_solve<const N: usize, const M: usize>(p: &QpProblem<f64, N, M>) -> Oracle {
    let n = p.n;
    let pd: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| if i == j { p.weight[i] } else { 0.0 }).collect()).collect();
    let pm = CscMatrix::from(&pd).to_triu();
    let q: Vec<f64> = (0..n).map(|i| -p.weight[i] * p.reference[i]).collect();
    let mut a: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    for i in 0..n {
        if p.lower[i].is_finite() {
            let mut row = vec![0.0; n];
            row[i] = -1.0;
            a.push(row);
            b.push(-p.lower[i]);
        }
        if p.upper[i].is_finite() {
            let mut row = vec![0.0; n];
            row[i] = 1.0;
            a.push(row);
            b.push(p.upper[i]);
        }
    }
    for k in 0..p.m {
        a.push((0..n).map(|i| -p.rows[k][i]).collect());
        b.push(-p.rhs[k]);
    }
    let am = CscMatrix::from(&a);
    let cones = [NonnegativeConeT(b.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .max_iter(400)
        .build()
        .expect("settings");
    let mut solver = match DefaultSolver::new(&pm, &q, &am, &b, &cones, settings) {
        Ok(s) => s,
        Err(e) => return Oracle::Other(format!("{e:?}")),
    };
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Oracle::Solved(polish(p, &solver.solution.x)),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Oracle::Infeasible,
        s => Oracle::Other(format!("{s:?}")),
    }
}

/// Polishes an interior-point answer (accurate to ~1e-6 on hard instances) into the exact
/// optimum, as OSQP's polish does: start from the constraints clarabel left nearly active, solve
/// the equality-constrained problem `min ½‖x − r‖²_W, A x = b` exactly (an independent subset,
/// by Gram-Schmidt in the W-scaled space), drop a constraint with a negative multiplier or add
/// the most violated one, and repeat (a small primal active-set method, bounded). Kept only if it
/// ends feasible with non-negative multipliers and is no worse than the raw answer.
fn polish<const N: usize, const M: usize>(p: &QpProblem<f64, N, M>, raw: &[f64]) -> Vec<f64> {
    let n = p.n;
    let xr: [f64; N] = core::array::from_fn(|i| if i < n { raw[i] } else { 0.0 });
    let normal = |c: usize| -> (Vec<f64>, f64) {
        if c < 2 * n {
            let mut a = vec![0.0; n];
            let i = c / 2;
            if c.is_multiple_of(2) {
                a[i] = 1.0;
                (a, p.lower[i])
            } else {
                a[i] = -1.0;
                (a, -p.upper[i])
            }
        } else {
            let k = c - 2 * n;
            (p.rows[k][..n].to_vec(), p.rhs[k])
        }
    };
    let mut set: Vec<usize> = (0..p.constraint_count())
        .filter(|&c| {
            let (a, b) = normal(c);
            let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
            b.is_finite() && norm > 0.0 && p.slack(c as u16, &xr) / norm <= 1e-5
        })
        .collect();
    let r: Vec<f64> = (0..n).map(|i| p.reference[i]).collect();
    let obj = |v: &[f64]| (0..n).map(|i| 0.5 * p.weight[i] * (v[i] - r[i]).powi(2)).sum::<f64>();
    for _ in 0..60 {
        // Independent subset of the working set.
        let mut basis: Vec<Vec<f64>> = Vec::new();
        let mut kept: Vec<usize> = Vec::new();
        for &c in &set {
            let (a, _) = normal(c);
            let mut v: Vec<f64> = (0..n).map(|i| a[i] / p.weight[i].sqrt()).collect();
            let v_norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            for e in &basis {
                let d: f64 = v.iter().zip(e).map(|(x, y)| x * y).sum();
                for (x, y) in v.iter_mut().zip(e) {
                    *x -= d * y;
                }
            }
            let res = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if res > 1e-9 * v_norm {
                basis.push(v.iter().map(|x| x / res).collect());
                kept.push(c);
            }
        }
        set = kept;
        let rows: Vec<(Vec<f64>, f64)> = set.iter().map(|&c| normal(c)).collect();
        let k = rows.len();
        let mut g = vec![vec![0.0; k + 1]; k];
        for i in 0..k {
            for j in 0..k {
                g[i][j] = (0..n).map(|t| rows[i].0[t] * rows[j].0[t] / p.weight[t]).sum();
            }
            g[i][k] = rows[i].1 - (0..n).map(|t| rows[i].0[t] * r[t]).sum::<f64>();
        }
        for col in 0..k {
            let piv = (col..k).max_by(|&a, &b| g[a][col].abs().total_cmp(&g[b][col].abs())).unwrap_or(col);
            g.swap(col, piv);
            if g[col][col].abs() < 1e-300 {
                return raw.to_vec();
            }
            for row in 0..k {
                if row != col {
                    let f = g[row][col] / g[col][col];
                    for t in col..=k {
                        g[row][t] -= f * g[col][t];
                    }
                }
            }
        }
        let lambda: Vec<f64> = (0..k).map(|i| g[i][k] / g[i][i]).collect();
        if let Some((worst, &l)) = lambda.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))
            && l < -1e-10
        {
            set.remove(worst);
            continue;
        }
        let x: Vec<f64> = (0..n)
            .map(|t| r[t] + (0..k).map(|i| rows[i].0[t] * lambda[i]).sum::<f64>() / p.weight[t])
            .collect();
        let xa: [f64; N] = core::array::from_fn(|i| if i < n { x[i] } else { 0.0 });
        let most = (0..p.constraint_count())
            .filter(|c| !set.contains(c))
            .map(|c| (c, p.slack(c as u16, &xa)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match most {
            Some((c, s)) if s < -1e-10 => set.push(c),
            _ => return if obj(&x) <= obj(raw) + 1e-12 { x } else { raw.to_vec() },
        }
    }
    raw.to_vec()
}

/// KKT residuals of a solution of `p`: (primal violation, most negative multiplier,
/// stationarity ∞-norm, complementarity max |u·s|).
pub fn kkt<const N: usize, const M: usize>(
    p: &QpProblem<f64, N, M>,
    sol: &marc_controller::safety::qp::QpSolution<f64, N>,
) -> (f64, f64, f64, f64) {
    let n = p.n;
    let mut primal: f64 = 0.0;
    for c in 0..p.constraint_count() {
        let s = p.slack(c as u16, &sol.x);
        if s.is_finite() {
            primal = primal.max(-s);
        }
    }
    let mut grad: Vec<f64> = (0..n).map(|i| p.weight[i] * (sol.x[i] - p.reference[i])).collect();
    let mut dual: f64 = 0.0;
    let mut comp: f64 = 0.0;
    for (k, &c) in sol.active_set().iter().enumerate() {
        let u = sol.multiplier[k];
        dual = dual.min(u);
        comp = comp.max((u * p.slack(c, &sol.x)).abs());
        let c = c as usize;
        if c < 2 * n {
            let sign = if c.is_multiple_of(2) { 1.0 } else { -1.0 };
            grad[c / 2] -= u * sign;
        } else {
            for i in 0..n {
                grad[i] -= u * p.rows[c - 2 * n][i];
            }
        }
    }
    let stat = grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
    (primal, dual, stat, comp)
}

/// Condition number of the active constraint normals at `x` (rows normalised, in the W-scaled
/// space): sqrt(λmax / λmin) of their Gram matrix, by cyclic Jacobi sweeps. 1 for an empty or
/// orthogonal set; large when active rows are nearly dependent (a thin wedge of feasible
/// motions, where the optimum moves a lot under rounding).
pub fn active_condition<const N: usize, const M: usize>(p: &QpProblem<f64, N, M>, active: &[u16]) -> f64 {
    let n = p.n;
    let rows: Vec<Vec<f64>> = active
        .iter()
        .map(|&c| {
            let c = c as usize;
            let v: Vec<f64> = (0..n)
                .map(|i| {
                    if c < 2 * n {
                        if i == c / 2 { 1.0 } else { 0.0 }
                    } else {
                        p.rows[c - 2 * n][i] / p.weight[i].sqrt()
                    }
                })
                .collect();
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.iter().map(|x| x / norm).collect()
        })
        .collect();
    let k = rows.len();
    if k == 0 {
        return 1.0;
    }
    let mut g: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| rows[i].iter().zip(&rows[j]).map(|(a, b)| a * b).sum()).collect())
        .collect();
    for _ in 0..100 {
        let mut off = 0.0;
        for i in 0..k {
            for j in i + 1..k {
                off += g[i][j] * g[i][j];
                if g[i][j].abs() < 1e-300 {
                    continue;
                }
                let theta = (g[j][j] - g[i][i]) / (2.0 * g[i][j]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..k {
                    let (a, b) = (g[r][i], g[r][j]);
                    g[r][i] = c * a - s * b;
                    g[r][j] = s * a + c * b;
                }
                for r in 0..k {
                    let (a, b) = (g[i][r], g[j][r]);
                    g[i][r] = c * a - s * b;
                    g[j][r] = s * a + c * b;
                }
            }
        }
        if off < 1e-30 {
            break;
        }
    }
    let ev: Vec<f64> = (0..k).map(|i| g[i][i]).collect();
    let max = ev.iter().cloned().fold(f64::MIN, f64::max);
    let min = ev.iter().cloned().fold(f64::MAX, f64::min);
    if min <= 0.0 { f64::INFINITY } else { (max / min).sqrt() }
}

/// Running comparison of our QP solutions with the oracle: same verdict (solved / infeasible),
/// solutions within 1e-6 (∞-norm), and the worst KKT residuals and iteration count seen.
#[derive(Default)]
pub struct OracleTally {
    pub solved: usize,
    pub infeasible: usize,
    pub worst_diff: f64,
    pub worst_iterations: u32,
    /// (primal violation, most negative multiplier, stationarity, complementarity).
    pub worst_kkt: (f64, f64, f64, f64),
}

impl OracleTally {
    /// Solves `p` with the oracle and checks `ours` against it (panics with the details of the
    /// case otherwise). Returns the oracle's solution when there is one.
    pub fn check<const N: usize, const M: usize>(
        &mut self,
        case: usize,
        p: &QpProblem<f64, N, M>,
        ours: &QpSolution<f64, N>,
    ) -> Option<Vec<f64>> {
        self.worst_iterations = self.worst_iterations.max(ours.iterations);
        match clarabel_solve(p) {
            Oracle::Solved(x) => {
                assert_eq!(
                    ours.status,
                    QpStatus::Solved,
                    "case {case}: clarabel solved, we said {:?}",
                    ours.status
                );
                let diff = (0..p.n).fold(0.0f64, |a, i| a.max((x[i] - ours.x[i]).abs()));
                self.worst_diff = self.worst_diff.max(diff);
                if diff > 1e-6 {
                    let obj = |v: &[f64]| {
                        (0..p.n).map(|i| 0.5 * p.weight[i] * (v[i] - p.reference[i]).powi(2)).sum::<f64>()
                    };
                    let xa: [f64; N] = core::array::from_fn(|i| if i < p.n { x[i] } else { 0.0 });
                    let viol = |v: &[f64; N]| {
                        (0..p.constraint_count()).map(|c| -p.slack(c as u16, v)).fold(f64::MIN, f64::max)
                    };
                    panic!(
                        "case {case}: differs from clarabel by {diff}: n {} m {}, ours obj {} viol {} iterations {} \
                         active {:?} KKT {:?}; clarabel obj {} viol {}",
                        p.n,
                        p.m,
                        obj(&ours.x),
                        viol(&ours.x),
                        ours.iterations,
                        ours.active_set(),
                        kkt(p, ours),
                        obj(&x),
                        viol(&xa)
                    );
                }
                let r = kkt(p, ours);
                let w = self.worst_kkt;
                self.worst_kkt = (w.0.max(r.0), w.1.min(r.1), w.2.max(r.2), w.3.max(r.3));
                self.solved += 1;
                Some(x)
            }
            Oracle::Infeasible => {
                assert_eq!(ours.status, QpStatus::Infeasible, "case {case}: clarabel says infeasible");
                self.infeasible += 1;
                None
            }
            Oracle::Other(e) => panic!("case {case}: clarabel {e}"),
        }
    }

    /// One line for the test log.
    pub fn summary(&self) -> String {
        format!(
            "{} solved, {} infeasible; worst |x - x_clarabel| {:.2e}; worst iterations {}; KKT: primal {:.1e}, \
             min multiplier {:.1e}, stationarity {:.1e}, complementarity {:.1e}",
            self.solved,
            self.infeasible,
            self.worst_diff,
            self.worst_iterations,
            self.worst_kkt.0,
            self.worst_kkt.1,
            self.worst_kkt.2,
            self.worst_kkt.3
        )
    }

    /// The KKT residuals are below the stated tolerances.
    pub fn kkt_ok(&self) -> bool {
        let w = self.worst_kkt;
        w.0 <= 1e-9 && w.1 >= -1e-12 && w.2 <= 1e-9 && w.3 <= 1e-9
    }
}
