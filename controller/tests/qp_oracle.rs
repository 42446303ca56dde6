//! The QP solver against clarabel on random dense problems shaped like the safety filter's:
//! 14-17 variables, box bounds, up to 64 rows, with degenerate (duplicated, dependent, zero) rows
//! and infeasible instances on purpose.
#![allow(clippy::needless_range_loop)] // variable indices are the data's structure

mod support;

use marc_controller::safety::qp::{QpProblem, QpSolver};
use support::{OracleTally, Rng};

const N: usize = 17;
const M: usize = 64;

fn random_problem(rng: &mut Rng) -> QpProblem<f64, N, M> {
    let n = if rng.chance(0.5) { 14 } else { 17 };
    let mut p = QpProblem::<f64, N, M>::new(n);
    for i in 0..n {
        p.weight[i] = rng.uniform(0.1, 10.0);
        p.reference[i] = rng.uniform(-2.0, 2.0);
        if rng.chance(0.9) {
            let c = rng.uniform(-0.5, 0.5);
            let h = rng.uniform(0.05, 1.5);
            p.lower[i] = c - h;
            p.upper[i] = c + h;
        }
    }
    // Rows: a ≥ b with the origin-ish region feasible most of the time.
    let m = rng.below(M + 1);
    let feasible_point: Vec<f64> =
        (0..n).map(|i| if p.lower[i].is_finite() { 0.5 * (p.lower[i] + p.upper[i]) } else { 0.0 }).collect();
    for _ in 0..m {
        let mut a = [0.0; N];
        let kind = rng.below(10);
        match kind {
            0 if p.m > 0 => {
                // Duplicate of an existing row (degenerate active set).
                let k = rng.below(p.m);
                a = p.rows[k];
                let b = p.rhs[k];
                p.push_row(&a, b);
                continue;
            }
            1 if p.m > 1 => {
                // A combination of two rows (linearly dependent).
                let (k1, k2) = (rng.below(p.m), rng.below(p.m));
                for i in 0..n {
                    a[i] = p.rows[k1][i] + 0.5 * p.rows[k2][i];
                }
            }
            2 => {
                // Sparse: a few joints of one arm (as a collision row is).
                for _ in 0..3 {
                    a[rng.below(n)] = rng.uniform(-1.0, 1.0);
                }
            }
            _ => {
                for i in 0..n {
                    a[i] = rng.uniform(-1.0, 1.0);
                }
            }
        }
        let at_feasible: f64 = (0..n).map(|i| a[i] * feasible_point[i]).sum();
        let b = if rng.chance(0.03) {
            at_feasible + rng.uniform(0.5, 3.0)
        } else {
            at_feasible - rng.uniform(0.0, 0.5)
        };
        p.push_row(&a, b);
    }
    p
}

#[test]
fn matches_clarabel_on_10000_random_problems() {
    let mut rng = Rng::new(0x0A5E_0001);
    let mut solver = QpSolver::<f64, N, M>::default();
    let mut tally = OracleTally::default();
    for case in 0..10_000 {
        let p = random_problem(&mut rng);
        let ours = solver.solve(&p, &[]);
        tally.check(case, &p, &ours);
    }
    println!("{}", tally.summary());
    assert!(tally.infeasible > 50, "the corpus must contain infeasible problems");
    assert!(tally.kkt_ok());
    assert!(tally.worst_iterations < solver.settings().max_iterations);
}
