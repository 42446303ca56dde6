//! Acceptance: `solve_nearest` returns in-limits solutions, finds one whenever dense ψ sampling
//! finds one, and the closed-form feasible ψ intervals agree with sampling.

mod common;

use common::{Rng, left, max_joint_diff, pose_error};
use marc_ik::{ARM_DOF, ArmModel, Branch, IkError, Pose, SwivelSolver, ToolFrame, pose};
use nalgebra::Vector3;

/// A target pose: position in a box around the arm, random orientation (from random joint-free
/// Euler angles), so many targets need ψ away from the current one or are infeasible.
fn random_target(rng: &mut Rng) -> Pose<f64> {
    let r = pose::rot_z(rng.uniform(-3.1, 3.1))
        * pose::rot_y(rng.uniform(-3.1, 3.1))
        * pose::rot_x(rng.uniform(-3.1, 3.1));
    let p = Vector3::new(rng.uniform(-0.6, 1.2), rng.uniform(-0.7, 1.1), rng.uniform(0.2, 2.0));
    pose::pose(r, p)
}

const SAMPLES: usize = 2000;

fn sampled_feasible(solver: &SwivelSolver<'_, f64>, branch: Branch) -> Vec<(f64, bool)> {
    (0..SAMPLES)
        .map(|k| {
            let psi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / SAMPLES as f64;
            (psi, solver.solve(psi, branch).expect("finite").within_limits)
        })
        .collect()
}

#[test]
fn feasible_intervals_match_dense_sampling() {
    let arm: ArmModel<f64> = left();
    let mut rng = Rng::new(0xF0CA_0001);
    let (mut checked, mut disagreements, mut nonempty) = (0usize, 0usize, 0usize);
    for _ in 0..400 {
        let target = random_target(&mut rng);
        let Ok(solver) = SwivelSolver::new(&arm, &target, ToolFrame::Flange) else { continue };
        for branch in Branch::ALL {
            let set = solver.feasible_psi(branch);
            if !set.is_empty() {
                nonempty += 1;
            }
            for (psi, ok) in sampled_feasible(&solver, branch) {
                checked += 1;
                // Samples within 1e-6 rad of an interval end may legitimately disagree.
                let near_end = set.iter().any(|(a, b)| (psi - a).abs() < 1e-6 || (psi - b).abs() < 1e-6);
                if set.contains(psi) != ok && !near_end {
                    disagreements += 1;
                }
            }
        }
    }
    println!("{checked} samples, {nonempty} non-empty branch sets, {disagreements} disagreements");
    assert!(nonempty > 100, "the test must exercise feasible sets");
    assert_eq!(disagreements, 0);
}

#[test]
fn solve_nearest_finds_a_solution_whenever_sampling_does() {
    let arm: ArmModel<f64> = left();
    let mut rng = Rng::new(0xF0CA_0002);
    let (mut feasible, mut found) = (0, 0);
    for _ in 0..1500 {
        let target = random_target(&mut rng);
        let current: [f64; ARM_DOF] = rng.config(&arm);
        let sampled_any = match SwivelSolver::new(&arm, &target, ToolFrame::Fingertips) {
            Ok(solver) => Branch::ALL.iter().any(|&b| sampled_feasible(&solver, b).iter().any(|&(_, ok)| ok)),
            Err(_) => false,
        };
        let result = arm.solve_nearest(&target, ToolFrame::Fingertips, &current);
        if let Ok(sol) = &result {
            assert!(arm.within_limits(&sol.q), "solution outside limits: {:?}", sol.q);
            let (dp, dr) = pose_error(&arm.forward(&sol.q, ToolFrame::Fingertips), &target);
            assert!(dp < 1e-9 && dr < 1e-9, "pose error {dp} {dr}");
            found += 1;
        }
        if sampled_any {
            feasible += 1;
            assert!(result.is_ok(), "sampling found a solution, solve_nearest said {result:?}");
        } else if let Err(e) = result {
            assert!(matches!(e, IkError::Unreachable | IkError::OutsideJointLimits));
        }
    }
    println!("{feasible} targets feasible by sampling, {found} solved");
    assert!(feasible > 300, "the test must exercise feasible targets");
}

#[test]
fn solve_nearest_returns_the_current_configuration_for_its_own_pose() {
    let arm: ArmModel<f64> = left();
    let mut rng = Rng::new(0xF0CA_0003);
    for _ in 0..5000 {
        let q: [f64; ARM_DOF] = rng.config(&arm);
        if [q[1], q[3], q[5]].iter().any(|x| x.sin().abs() < 1e-6) {
            continue;
        }
        let target = arm.forward(&q, ToolFrame::Flange);
        let sol = arm.solve_nearest(&target, ToolFrame::Flange, &q).expect("own pose is feasible");
        assert!(max_joint_diff(&sol.q, &q) < 1e-9, "{:?} vs {:?}", sol.q, q);
    }
}

#[test]
fn solve_nearest_tracks_small_motions_continuously() {
    // A target 1 cm / 0.01 rad from the current pose gives a solution close to the current
    // configuration (no branch flip, no ψ jump) whenever the current branch can still reach it
    // (near a joint limit the step may leave the branch's workspace, or need a joint to travel the
    // long way round, so configurations within 0.3 rad of a limit are left out).
    let arm: ArmModel<f64> = left();
    let mut rng = Rng::new(0xF0CA_0004);
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        let q: [f64; ARM_DOF] = rng.config(&arm);
        let near_limit =
            (0..ARM_DOF).any(|i| q[i] - arm.lower_limits()[i] < 0.3 || arm.upper_limits()[i] - q[i] < 0.3);
        if near_limit || [q[1], q[3], q[5]].iter().any(|x| x.sin().abs() < 0.2) {
            continue;
        }
        let base = arm.forward(&q, ToolFrame::Fingertips);
        let dp = Vector3::new(rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01));
        let dr = pose::rot_x(rng.uniform(-0.01, 0.01)) * pose::rot_y(rng.uniform(-0.01, 0.01));
        let target = pose::pose(base.rotation.matrix() * dr, base.translation.vector + dp);
        let Ok(sol) = arm.solve_nearest(&target, ToolFrame::Fingertips, &q) else { continue };
        let solver = SwivelSolver::new(&arm, &target, ToolFrame::Fingertips).expect("reachable");
        if solver.feasible_psi(Branch::of(&q)).is_empty() {
            continue;
        }
        assert_eq!(sol.branch, Branch::of(&q));
        worst = worst.max(max_joint_diff(&sol.q, &q));
    }
    println!("largest joint change for a 1 cm / 0.01 rad step: {worst:.4} rad");
    assert!(worst < 0.5, "largest joint change {worst}");
}
