//! `marc robot`: load, check and describe the robot.

use std::path::Path;

use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM, ToolFrame};
use marc_sim::robot::{ArmSide, RobotDescription, shipped_urdf_path};

/// Largest difference between the URDF arm and the firmware's `const` arm over a few
/// configurations: (position m, rotation rad) of the fingertip frame.
fn const_copy_difference(urdf_arm: &ArmModel<f64>, side: ArmSide) -> Result<(f64, f64), String> {
    let spec = match side {
        ArmSide::Left => &LEFT_ARM,
        ArmSide::Right => &RIGHT_ARM,
    };
    let firmware = ArmModel::<f64>::new(spec).map_err(|e| format!("firmware {side} arm: {e}"))?;
    let configs: [[f64; ARM_DOF]; 3] =
        [[0.0; ARM_DOF], [0.3, -0.7, 1.1, 1.3, -0.4, 0.9, -2.0], [-1.5, 1.2, -0.2, -1.7, 2.1, -1.5, 0.6]];
    let mut worst = (0.0f64, 0.0f64);
    for q in &configs {
        let a = urdf_arm.forward(q, ToolFrame::Fingertips);
        let b = firmware.forward(q, ToolFrame::Fingertips);
        worst.0 = worst.0.max((a.translation.vector - b.translation.vector).norm());
        worst.1 = worst.1.max(marc_ik::pose::rotation_distance(a.rotation.matrix(), b.rotation.matrix()));
    }
    Ok(worst)
}

pub fn run(urdf: Option<&Path>) -> Result<(), String> {
    let path = urdf.map(Path::to_path_buf).unwrap_or_else(shipped_urdf_path);
    let robot = RobotDescription::from_file(&path).map_err(|e| e.to_string())?;
    println!("robot '{}' from {}", robot.name(), path.display());
    println!(
        "  {} links, {} joints, root link '{}'",
        robot.links().len(),
        robot.joints().len(),
        robot.root_link()
    );
    for side in ArmSide::ALL {
        let arm = robot.arm(side);
        let model = arm.model();
        let d = model.dimensions();
        let s = model.shoulder();
        println!("\n{side} arm (SRS check passed)");
        println!(
            "  d_bs {:.4} m, d_se {:.4} m, d_ew {:.4} m, d_wf {:.4} m; shoulder centre ({:.3}, {:.3}, {:.3}) m",
            d.d_bs, d.d_se, d.d_ew, d.d_wf, s.x, s.y, s.z
        );
        println!("  joint            lower°   upper°   speed°/s");
        for (i, name) in arm.joint_names().iter().enumerate() {
            println!(
                "  {name:<15} {:>7.1}  {:>7.1}  {:>8.1}",
                model.lower_limits()[i].to_degrees(),
                model.upper_limits()[i].to_degrees(),
                model.speed_limits()[i].to_degrees()
            );
        }
        let (dp, dr) = const_copy_difference(model, side)?;
        println!("  firmware const copy differs by {dp:.1e} m / {dr:.1e} rad (fingertips, 3 configurations)");
    }
    println!("\nwheels:");
    for w in robot.wheels() {
        let [x, y, z] = w.steer_frame.xyz;
        println!(
            "  {:<12} steer '{}' + drive '{}', radius {:.3} m, at ({x:.3}, {y:.3}, {z:.3}) m",
            w.corner.to_string(),
            w.steer.name,
            w.drive.name,
            w.radius
        );
    }
    Ok(())
}
