//! `marc fk` and `marc ik`: one arm's kinematics from the command line, on the firmware's
//! `const` arm models (the same numbers the controller runs).

use clap::{Args, ValueEnum};
use marc_ik::{ARM_DOF, ArmModel, Branch, LEFT_ARM, Pose, RIGHT_ARM, SwivelSolver, ToolFrame, pose};
use nalgebra::Vector3;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Side {
    Left,
    Right,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Frame {
    Flange,
    Palm,
    Fingertips,
}

impl From<Frame> for ToolFrame {
    fn from(f: Frame) -> Self {
        match f {
            Frame::Flange => ToolFrame::Flange,
            Frame::Palm => ToolFrame::Palm,
            Frame::Fingertips => ToolFrame::Fingertips,
        }
    }
}

#[derive(Debug, Args)]
pub struct FkArgs {
    /// Which arm.
    #[arg(long, value_enum, default_value = "left")]
    arm: Side,
    /// Tool frame whose pose is printed.
    #[arg(long, value_enum, default_value = "fingertips")]
    frame: Frame,
    /// Seven joint values, rad, comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    q: Vec<f64>,
}

#[derive(Debug, Args)]
pub struct IkArgs {
    /// Which arm.
    #[arg(long, value_enum, default_value = "left")]
    arm: Side,
    /// Tool frame the target pose is for.
    #[arg(long, value_enum, default_value = "fingertips")]
    frame: Frame,
    /// Target position in the robot base frame, m: x,y,z.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    xyz: Vec<f64>,
    /// Target orientation, URDF roll,pitch,yaw (R = Rz(yaw) Ry(pitch) Rx(roll)), rad.
    /// Default: gripper pointing straight down.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, default_value = "0,3.141592653589793,0")]
    rpy: Vec<f64>,
    /// Current configuration to stay near, rad, comma separated (default: a ready pose).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    from: Option<Vec<f64>>,
}

/// A ready pose: elbow bent, gripper in front of the arm.
const READY: [f64; ARM_DOF] = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];

fn arm(side: Side) -> Result<ArmModel<f64>, String> {
    let spec = match side {
        Side::Left => &LEFT_ARM,
        Side::Right => &RIGHT_ARM,
    };
    ArmModel::new(spec).map_err(|e| format!("arm model: {e}"))
}

fn joints(v: &[f64], what: &str) -> Result<[f64; ARM_DOF], String> {
    <[f64; ARM_DOF]>::try_from(v)
        .map_err(|_| format!("{what}: expected {ARM_DOF} joint values, got {}", v.len()))
}

fn three(v: &[f64], what: &str) -> Result<[f64; 3], String> {
    <[f64; 3]>::try_from(v).map_err(|_| format!("{what}: expected 3 values, got {}", v.len()))
}

fn rpy_of(r: &nalgebra::Matrix3<f64>) -> [f64; 3] {
    marc_sim::robot::rpy_from_rotation(r)
}

fn print_pose(p: &Pose<f64>) {
    let t = p.translation.vector;
    let [r, pi, y] = rpy_of(p.rotation.matrix());
    println!("  xyz ({:.6}, {:.6}, {:.6}) m, rpy ({r:.6}, {pi:.6}, {y:.6}) rad", t.x, t.y, t.z);
}

fn fmt_q(q: &[f64; ARM_DOF]) -> String {
    q.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(",")
}

pub fn fk(args: &FkArgs) -> Result<(), String> {
    let model = arm(args.arm)?;
    let q = joints(&args.q, "--q")?;
    if !model.within_limits(&q) {
        println!("note: the configuration is outside the joint limits");
    }
    println!("{:?} arm, {:?} frame at q = {}", args.arm, args.frame, fmt_q(&q));
    print_pose(&model.forward(&q, args.frame.into()));
    println!(
        "  arm angle psi = {:.6} rad, branch {}",
        model.arm_angle(&q).map_err(|e| e.to_string())?,
        Branch::of(&q)
    );
    Ok(())
}

pub fn ik(args: &IkArgs) -> Result<(), String> {
    let model = arm(args.arm)?;
    let [x, y, z] = three(&args.xyz, "--xyz")?;
    let [roll, pitch, yaw] = three(&args.rpy, "--rpy")?;
    let from = match &args.from {
        Some(v) => joints(v, "--from")?,
        None => READY,
    };
    let frame: ToolFrame = args.frame.into();
    let target = pose::pose(pose::rot_z(yaw) * pose::rot_y(pitch) * pose::rot_x(roll), Vector3::new(x, y, z));
    println!("{:?} arm, {:?} frame target:", args.arm, args.frame);
    print_pose(&target);
    let solver = SwivelSolver::new(&model, &target, frame).map_err(|e| format!("no solution: {e}"))?;
    match model.solve_nearest(&target, frame, &from) {
        Ok(sol) => {
            let psi = model.arm_angle(&sol.q).map_err(|e| e.to_string())?;
            println!(
                "nearest to {}:\n  q = {}  (branch {}, psi {psi:.4} rad)",
                fmt_q(&from),
                fmt_q(&sol.q),
                sol.branch
            );
            let reached = model.forward(&sol.q, frame);
            let dp = (reached.translation.vector - target.translation.vector).norm();
            let dr = pose::rotation_distance(reached.rotation.matrix(), target.rotation.matrix());
            println!("  pose error {dp:.1e} m, {dr:.1e} rad");
        }
        Err(e) => println!("no in-limit solution: {e}"),
    }
    println!("feasible arm angles per branch (signs of q2, q4, q6):");
    for (branch, set) in Branch::ALL.iter().zip(solver.feasible_psi_all()) {
        let intervals: Vec<String> = set.iter().map(|(a, b)| format!("[{a:.3}, {b:.3}]")).collect();
        println!(
            "  {branch}  {}",
            if intervals.is_empty() { "none".to_string() } else { intervals.join(" ") }
        );
    }
    Ok(())
}
