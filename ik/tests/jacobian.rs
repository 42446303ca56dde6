//! Acceptance: the geometric Jacobian matches finite differences of forward kinematics.

mod common;

use common::{Rng, left, right};
use marc_ik::{ARM_DOF, ArmModel, Link, ToolFrame, pose};
use nalgebra::Vector3;

/// Central-difference 6x7 Jacobian of a point fixed on `link` (given in that link's frame).
fn finite_difference(
    arm: &ArmModel<f64>,
    q: &[f64; ARM_DOF],
    link: Link,
    local: &Vector3<f64>,
) -> nalgebra::SMatrix<f64, 6, ARM_DOF> {
    let h = 1e-6;
    let mut j = nalgebra::SMatrix::<f64, 6, ARM_DOF>::zeros();
    for i in 0..ARM_DOF {
        let (mut qp, mut qm) = (*q, *q);
        qp[i] += h;
        qm[i] -= h;
        let fp = arm.frames(&qp);
        let fm = arm.frames(&qm);
        let (tp, tm) = (fp.link(link), fm.link(link));
        let v = (tp * nalgebra::Point3::from(*local) - tm * nalgebra::Point3::from(*local)) / (2.0 * h);
        // Angular velocity: vee of Ṙ Rᵀ.
        let rdot = (tp.rotation.matrix() - tm.rotation.matrix()) / (2.0 * h);
        let w = rdot * arm.frames(q).link(link).rotation.matrix().transpose();
        let omega = Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5;
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&omega);
    }
    j
}

#[test]
fn jacobian_matches_finite_differences_on_every_link() {
    let mut rng = Rng::new(0x0ACB_0001);
    for arm in [left::<f64>(), right::<f64>()] {
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            let q: [f64; ARM_DOF] = rng.config(&arm);
            let frames = arm.frames(&q);
            for link in Link::ALL {
                let local =
                    Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.25));
                let p = frames.link(link) * nalgebra::Point3::from(local);
                let analytic = frames.jacobian(link, &p.coords);
                let numeric = finite_difference(&arm, &q, link, &local);
                let scale = analytic.norm().max(1.0);
                let rel = (analytic - numeric).norm() / scale;
                worst = worst.max(rel);
                // Columns of joints beyond the link are exactly zero.
                for i in link.index()..ARM_DOF {
                    assert!(analytic.column(i).iter().all(|&x| x == 0.0));
                }
                let pj = frames.point_jacobian(link, &p.coords);
                assert_eq!(pj, analytic.fixed_rows::<3>(0).into_owned());
            }
        }
        println!("worst relative Jacobian error {worst:.3e}");
        assert!(worst < 1e-6, "relative error {worst}");
    }
}

#[test]
fn tool_jacobian_is_the_link7_jacobian_at_the_tool_point() {
    let arm = left::<f64>();
    let q = [0.2, -0.5, 0.9, 1.4, -0.3, 0.8, 0.1];
    let frames = arm.frames(&q);
    let tip = frames.tool(ToolFrame::Fingertips);
    assert_eq!(
        frames.tool_jacobian(ToolFrame::Fingertips),
        frames.jacobian(Link::L7, &tip.translation.vector)
    );
    // Moving joint 1 moves the tip tangentially about the joint-1 axis.
    let j = frames.tool_jacobian(ToolFrame::Fingertips);
    let axis = frames.joint_axis(1).expect("joint 1");
    let col = j.fixed_view::<3, 1>(0, 0).into_owned();
    assert!(col.dot(&axis).abs() < 1e-12);
    let _ = pose::rot_z(0.0_f64);
}
