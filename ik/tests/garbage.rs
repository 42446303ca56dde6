//! Acceptance: random poses and random garbage (NaN, inf, huge values) never panic and never
//! return NaN: an answer that reproduces the pose, or an error.

mod common;

use common::{left, pose_error};
use marc_ik::{ARM_DOF, ArmModel, ArmSpec, Branch, LEFT_ARM, SwivelSolver, ToolFrame, cartesian_line, pose};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -3.0..3.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-1e-300),
        1 => any::<f64>(),
    ]
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -3.0..3.0f32,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(3e38),
        1 => any::<f32>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn garbage_targets_never_panic_f64(m in prop::array::uniform9(any_f64()), t in prop::array::uniform3(any_f64()),
                                       psi in any_f64(), q in prop::array::uniform7(any_f64())) {
        let arm = left::<f64>();
        let target = pose::pose(Matrix3::from_row_slice(&m), Vector3::from_row_slice(&t));
        if let Ok(solver) = SwivelSolver::new(&arm, &target, ToolFrame::Fingertips) {
            if let Ok(all) = solver.solve_all(psi) {
                for s in all { prop_assert!(s.q.iter().all(|x| x.is_finite())); }
            }
            for b in Branch::ALL { let _ = solver.feasible_psi(b); }
        }
        if let Ok(sol) = arm.solve_nearest(&target, ToolFrame::Fingertips, &q) {
            prop_assert!(arm.within_limits(&sol.q));
        }
        let _ = arm.arm_angle(&q);
        let mut buf = [[0.0; ARM_DOF]; 5];
        let _ = cartesian_line(&arm, &q, &target, ToolFrame::Palm, 0.2, &mut buf);
    }

    #[test]
    fn garbage_targets_never_panic_f32(m in prop::array::uniform9(any_f32()), t in prop::array::uniform3(any_f32()),
                                       psi in any_f32(), q in prop::array::uniform7(any_f32())) {
        let arm = left::<f32>();
        let target = pose::pose(Matrix3::from_row_slice(&m), Vector3::from_row_slice(&t));
        if let Ok(all) = arm.solve_all(&target, ToolFrame::Flange, psi) {
            for s in all { prop_assert!(s.q.iter().all(|x| x.is_finite())); }
        }
        if let Ok(sol) = arm.solve_nearest(&target, ToolFrame::Flange, &q) {
            prop_assert!(arm.within_limits(&sol.q));
        }
    }

    #[test]
    fn random_valid_poses_solve_or_refuse(rx in -3.2..3.2f64, ry in -3.2..3.2f64, rz in -3.2..3.2f64,
                                          x in -1.5..1.5f64, y in -1.5..1.5f64, z in -0.5..2.5f64) {
        let arm = left::<f64>();
        let target = pose::pose(pose::rot_z(rz) * pose::rot_y(ry) * pose::rot_x(rx), Vector3::new(x, y, z));
        if let Ok(sol) = arm.solve_nearest(&target, ToolFrame::Fingertips, &[0.0; ARM_DOF]) {
            let (dp, dr) = pose_error(&arm.forward(&sol.q, ToolFrame::Fingertips), &target);
            prop_assert!(dp < 1e-9 && dr < 1e-9);
            prop_assert!(arm.within_limits(&sol.q));
        }
    }

    #[test]
    fn garbage_specs_are_refused_or_consistent(v in prop::array::uniform7(any_f64()), joint in 0usize..7) {
        let mut spec: ArmSpec = LEFT_ARM;
        spec.joints[joint].origin.xyz = [v[0], v[1], v[2]];
        spec.joints[joint].axis = [v[3], v[4], v[5]];
        spec.joints[joint].upper = v[6];
        // Whatever comes back, building never panics; an accepted model is self-consistent.
        if let Ok(arm) = ArmModel::<f64>::new(&spec) {
            let q = [0.3; ARM_DOF];
            let (dp, dr) = pose_error(&arm.forward(&q, ToolFrame::Flange), &arm.canonical_forward(&q));
            prop_assert!(dp < 1e-9 && dr < 1e-9);
        }
    }
}
