//! Acceptance: hand-picked singular and boundary poses give a correct answer or the right error,
//! never NaN.

mod common;

use common::{left, pose_error};
use marc_ik::{ARM_DOF, ArmModel, Branch, IkError, SwivelSolver, ToolFrame, pose};
use nalgebra::Vector3;

fn check_pose_or_error(arm: &ArmModel<f64>, q: [f64; ARM_DOF], label: &str) {
    let target = arm.forward(&q, ToolFrame::Flange);
    let psi = arm.arm_angle(&q).expect("finite configuration");
    assert!(psi.is_finite(), "{label}: psi {psi}");
    let solver = SwivelSolver::new(arm, &target, ToolFrame::Flange).expect("FK pose is reachable");
    for sol in solver.solve_all(psi).expect("finite psi") {
        assert!(sol.q.iter().all(|x| x.is_finite()), "{label}: NaN in {:?}", sol.q);
        let (dp, dr) = pose_error(&arm.forward(&sol.q, ToolFrame::Flange), &target);
        assert!(dp < 1e-9 && dr < 1e-9, "{label}: pose error {dp} {dr} for {:?}", sol.q);
    }
    for branch in Branch::ALL {
        let set = solver.feasible_psi(branch);
        assert!(set.iter().all(|(a, b)| a.is_finite() && b.is_finite() && a <= b), "{label}");
    }
    let nearest = arm.solve_nearest(&target, ToolFrame::Flange, &q).expect("own pose is feasible");
    let (dp, dr) = pose_error(&arm.forward(&nearest.q, ToolFrame::Flange), &target);
    assert!(dp < 1e-9 && dr < 1e-9, "{label}: nearest pose error {dp} {dr}");
    assert!(arm.within_limits(&nearest.q), "{label}");
}

#[test]
fn shoulder_wrist_and_elbow_alignments() {
    let arm = left::<f64>();
    let cases: [([f64; ARM_DOF], &str); 8] = [
        ([0.0; ARM_DOF], "zero configuration (stretched, all aligned)"),
        ([0.4, 0.0, -0.3, 1.2, 0.5, 0.7, 0.1], "theta2 = 0"),
        ([0.4, 0.8, -0.3, 0.0, 0.5, 0.7, 0.1], "theta4 = 0 (stretched elbow)"),
        ([0.4, 0.8, -0.3, 1.2, 0.5, 0.0, 0.1], "theta6 = 0"),
        ([0.4, 0.0, -0.3, 1.2, 0.5, 0.0, 0.1], "theta2 = theta6 = 0"),
        ([1.0, 0.0, 0.5, 0.0, -0.2, 0.0, 0.3], "theta2 = theta4 = theta6 = 0"),
        ([0.4, 1e-12, -0.3, 1.2, 0.5, -1e-12, 0.1], "theta2, theta6 = ±1e-12"),
        (
            [0.4, 0.8, -0.3, 2.0943951023931953, 0.5, 2.0943951023931953, 0.1],
            "elbow and wrist at their limits",
        ),
    ];
    for (q, label) in cases {
        check_pose_or_error(&arm, q, label);
    }
}

#[test]
fn wrist_centre_on_the_shoulder_axis() {
    // Elbow bent, shoulder-wrist vector vertical: the reference plane's θ1° is undefined.
    let arm = left::<f64>();
    let d = arm.dimensions();
    // With θ2 = -(angle of the virtual arm), the wrist sits straight above the shoulder.
    let theta4: f64 = 1.0;
    let alpha = (d.d_ew * theta4.sin()).atan2(d.d_se + d.d_ew * theta4.cos());
    let q = [0.3, -alpha, 0.0, -theta4, 0.4, 0.9, 0.2]; // URDF q4 = -θ4 (axis -y)
    let w = arm.frames(&q).link(marc_ik::Link::L6).translation.vector;
    let s = arm.shoulder();
    assert!(((w - s).x).abs() < 1e-12 && ((w - s).y).abs() < 1e-12, "wrist is above the shoulder");
    check_pose_or_error(&arm, q, "wrist centre on the joint-1 axis");
}

#[test]
fn just_inside_and_just_outside_reach() {
    let arm = left::<f64>();
    let d = *arm.dimensions();
    let s = arm.shoulder();
    let reach = d.d_se + d.d_ew;
    let fold = d.d_se - d.d_ew;
    // Flange pointing along +x, wrist centre at distance `l` from the shoulder along +x.
    let target_at = |l: f64| {
        let r = pose::rot_y(std::f64::consts::FRAC_PI_2);
        let w = s + Vector3::new(l, 0.0, 0.0);
        pose::pose(r, w + r * Vector3::new(0.0, 0.0, d.d_wf))
    };
    let inside = arm.solve_all(&target_at(reach - 1e-9), ToolFrame::Flange, 0.0).expect("just inside reach");
    for sol in inside {
        let (dp, dr) = pose_error(&arm.forward(&sol.q, ToolFrame::Flange), &target_at(reach - 1e-9));
        assert!(dp < 1e-9 && dr < 1e-9);
    }
    let exact = arm.solve_all(&target_at(reach), ToolFrame::Flange, 0.0).expect("exactly stretched");
    assert!(exact.iter().all(|s| s.q[3].abs() < 1e-6 && s.q.iter().all(|x| x.is_finite())));
    assert_eq!(
        arm.solve_all(&target_at(reach + 1e-9), ToolFrame::Flange, 0.0).err(),
        Some(IkError::Unreachable)
    );
    assert_eq!(
        arm.solve_all(&target_at(reach + 0.5), ToolFrame::Flange, 0.0).err(),
        Some(IkError::Unreachable)
    );
    // Folded: the wrist closer to the shoulder than d_se - d_ew = 0.02 m cannot be reached.
    assert!(arm.solve_all(&target_at(fold + 1e-6), ToolFrame::Flange, 0.0).is_ok());
    assert_eq!(
        arm.solve_all(&target_at(fold - 1e-6), ToolFrame::Flange, 0.0).err(),
        Some(IkError::Unreachable)
    );
    // The folded arm needs |q4| ≈ 180°, beyond the 120° limit: nearest says so.
    let q0 = [0.1; ARM_DOF];
    assert_eq!(
        arm.solve_nearest(&target_at(fold + 1e-6), ToolFrame::Flange, &q0).err(),
        Some(IkError::OutsideJointLimits)
    );
}

#[test]
fn non_finite_inputs_are_errors() {
    let arm = left::<f64>();
    let good = arm.forward(&[0.1; ARM_DOF], ToolFrame::Flange);
    let mut bad = good;
    bad.translation.vector.x = f64::NAN;
    assert_eq!(arm.solve_all(&bad, ToolFrame::Flange, 0.0).err(), Some(IkError::NonFiniteInput));
    assert_eq!(arm.solve_all(&good, ToolFrame::Flange, f64::INFINITY).err(), Some(IkError::NonFiniteInput));
    assert_eq!(arm.arm_angle(&[f64::NAN; ARM_DOF]).err(), Some(IkError::NonFiniteInput));
    assert_eq!(
        arm.solve_nearest(&good, ToolFrame::Flange, &[0.0, 0.0, f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0.0]).err(),
        Some(IkError::NonFiniteInput)
    );
}

#[test]
fn shipped_arm_dimensions_are_the_iiwa14s() {
    for arm in [left::<f64>(), common::right::<f64>()] {
        let d = arm.dimensions();
        assert!((d.d_bs - 0.360).abs() < 1e-12, "d_bs {}", d.d_bs);
        assert!((d.d_se - 0.420).abs() < 1e-12);
        assert!((d.d_ew - 0.400).abs() < 1e-12);
        assert!((d.d_wf - 0.126).abs() < 1e-12);
    }
}
