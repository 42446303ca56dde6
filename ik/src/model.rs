//! The arm model: the URDF joint chain, and the SRS structure the closed-form solver works in.
//!
//! [`ArmModel::new`] takes an [`ArmSpec`], checks in `f64` that it is an SRS arm (shoulder axes
//! 1-2-3 meet in a point S, wrist axes 5-6-7 meet in a point W, the elbow axis 4 crosses the
//! straight S-W line at the zero configuration) and derives the *canonical* arm the solver uses:
//!
//! ```text
//!   frame C at S, z along S→W at q = 0, y along axis 2:
//!   T_C_flange(q) = Rz(θ1) Ry(θ2) Rz(θ3) · Tz(d_se) · Ry(θ4) · Tz(d_ew) · Rz(θ5) Ry(θ6) Rz(θ7) · T_W_flange
//!   with θi = sign_i · q_i  (sign_i = ±1: which way the URDF axis points)
//! ```
//!
//! Both descriptions are the same product of exponentials, so they agree exactly in exact
//! arithmetic; the constructor also checks that on a fixed set of configurations.

use nalgebra::{Matrix3, Vector3};

use crate::error::ModelError;
use crate::pose::{self, Pose};
use crate::real::Real;
use crate::spec::{ARM_DOF, ArmSpec, FrameSpec};

/// Tolerance of the SRS structure checks, m (axes must meet within this distance).
pub const SRS_TOLERANCE_M: f64 = 1e-9;
/// Tolerance of the axis direction checks (sine of the angle between directions).
const DIRECTION_TOLERANCE: f64 = 1e-9;

/// A frame fixed on the end of the arm that targets and Jacobians can refer to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ToolFrame {
    /// The flange (end of link 7).
    Flange,
    /// Palm centre of the gripper.
    Palm,
    /// Centre between the fingertips: the grasp point.
    Fingertips,
}

/// A link of the arm: `Base` is the fixed link joint 1 is mounted on, `Link(i)` is moved by
/// joints 1..=i.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Link {
    /// The arm's base link (does not move with the joints).
    Base,
    /// Link 1 (moved by joint 1).
    L1,
    /// Link 2.
    L2,
    /// Link 3.
    L3,
    /// Link 4.
    L4,
    /// Link 5.
    L5,
    /// Link 6.
    L6,
    /// Link 7 (carries the flange and the gripper).
    L7,
}

impl Link {
    /// All links, base first.
    pub const ALL: [Link; ARM_DOF + 1] =
        [Link::Base, Link::L1, Link::L2, Link::L3, Link::L4, Link::L5, Link::L6, Link::L7];

    /// Number of joints that move this link (0 for the base, i for link i).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The SRS constants of the arm, m. The solver's formulas use these.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrsDimensions<T> {
    /// Arm base (the origin of the link joint 1 is mounted on) to shoulder centre S.
    pub d_bs: T,
    /// Shoulder centre S to elbow centre E.
    pub d_se: T,
    /// Elbow centre E to wrist centre W.
    pub d_ew: T,
    /// Wrist centre W to the flange origin.
    pub d_wf: T,
}

/// One arm: joint chain, limits and the derived closed-form structure. Build it once with
/// [`ArmModel::new`]; every query after that is allocation-free and panic-free.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmModel<T: Real> {
    pub(crate) mount: Pose<T>,
    pub(crate) joint_origin: [Pose<T>; ARM_DOF],
    pub(crate) joint_axis: [Vector3<T>; ARM_DOF],
    pub(crate) lower: [T; ARM_DOF],
    pub(crate) upper: [T; ARM_DOF],
    pub(crate) velocity: [T; ARM_DOF],
    pub(crate) flange: Pose<T>,
    pub(crate) palm: Pose<T>,
    pub(crate) fingertips: Pose<T>,
    /// Robot base frame → canonical frame C (origin at S).
    pub(crate) base_to_canonical: Pose<T>,
    /// sign_i: canonical θi = sign_i · q_i.
    pub(crate) sign: [T; ARM_DOF],
    pub(crate) dims: SrsDimensions<T>,
    /// Limits of the canonical angles θi = sign_i · q_i: `[lo, hi]`, rad.
    pub(crate) canonical_limits: [[T; 2]; ARM_DOF],
    /// `(sin, cos)` of `canonical_limits`, precomputed for the ψ-interval roots.
    pub(crate) canonical_limit_sin_cos: [[(T, T); 2]; ARM_DOF],
    /// Canonical wrist frame (at W, axes of C) → flange. Its translation is W → flange origin.
    pub(crate) wrist_to_flange: Pose<T>,
}

/// Closest points of two lines `p + s·u`, `q + t·v` (unit directions, not parallel).
fn closest_points(
    p: &Vector3<f64>,
    u: &Vector3<f64>,
    q: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let w = p - q;
    let b = u.dot(v);
    let d = u.dot(&w);
    let e = v.dot(&w);
    let den = 1.0 - b * b;
    let s = (b * e - d) / den;
    let t = (e - b * d) / den;
    (p + u * s, q + v * t)
}

fn point_line_distance(x: &Vector3<f64>, p: &Vector3<f64>, u: &Vector3<f64>) -> f64 {
    let w = x - p;
    (w - u * w.dot(u)).norm()
}

/// Limits `(lo, hi)` of canonical joint `i` (θ = sign · q), f64.
fn canonical_limits(spec: &ArmSpec, srs: &Srs64, i: usize) -> (f64, f64) {
    let (a, b) = match (spec.joints.get(i), srs.sign.get(i)) {
        (Some(j), Some(&s)) => (s * j.lower, s * j.upper),
        _ => (0.0, 0.0),
    };
    if a < b { (a, b) } else { (b, a) }
}

fn spec_is_finite(f: &FrameSpec) -> bool {
    f.xyz.iter().chain(f.rpy.iter()).all(|x| x.is_finite())
}

impl<T: Real> ArmModel<T> {
    /// Checks the spec and builds the model. All geometry checks run in `f64`; the stored model is
    /// then rounded to `T`.
    pub fn new(spec: &ArmSpec) -> Result<Self, ModelError> {
        let chain = Chain64::new(spec)?;
        let srs = chain.srs_structure()?;
        Self::self_check(spec, &chain, &srs)?;
        Ok(Self::from_parts(spec, &chain, &srs))
    }

    fn from_parts(spec: &ArmSpec, chain: &Chain64, srs: &Srs64) -> Self {
        let t = T::of;
        Self {
            mount: pose::convert_pose(&chain.mount),
            joint_origin: chain.origin.map(|p| pose::convert_pose(&p)),
            joint_axis: chain.axis.map(|a| a.map(t)),
            lower: spec.joints.map(|j| t(j.lower)),
            upper: spec.joints.map(|j| t(j.upper)),
            velocity: spec.joints.map(|j| t(j.velocity)),
            flange: pose::convert_pose(&chain.flange),
            palm: pose::pose_from_spec(&spec.palm),
            fingertips: pose::pose_from_spec(&spec.fingertips),
            base_to_canonical: pose::convert_pose(&srs.base_to_canonical),
            sign: srs.sign.map(t),
            dims: SrsDimensions {
                d_bs: t(srs.d_bs),
                d_se: t(srs.d_se),
                d_ew: t(srs.d_ew),
                d_wf: t(srs.d_wf),
            },
            canonical_limits: core::array::from_fn(|i| {
                let (lo, hi) = canonical_limits(spec, srs, i);
                [t(lo), t(hi)]
            }),
            canonical_limit_sin_cos: core::array::from_fn(|i| {
                let (lo, hi) = canonical_limits(spec, srs, i);
                [(t(libm::sin(lo)), t(libm::cos(lo))), (t(libm::sin(hi)), t(libm::cos(hi)))]
            }),
            wrist_to_flange: pose::convert_pose(&srs.wrist_to_flange),
        }
    }

    /// Compares the canonical product with the URDF chain on fixed configurations, in `f64`
    /// before rounding (no RNG: the same check on every target). Guards the derivation above.
    fn self_check(spec: &ArmSpec, chain: &Chain64, srs: &Srs64) -> Result<(), ModelError> {
        let model64 = ArmModel::<f64>::from_parts(spec, chain, srs);
        const CHECKS: [[f64; ARM_DOF]; 4] = [
            [0.0; ARM_DOF],
            [0.3, -0.7, 1.1, 1.3, -0.4, 0.9, -2.0],
            [-2.5, 1.9, -0.2, -1.7, 2.8, -1.5, 0.6],
            [1.0, 0.5, -1.0, 0.5, 1.0, -0.5, 3.0],
        ];
        for q in &CHECKS {
            let a = model64.forward(q, ToolFrame::Flange);
            let b = model64.canonical_forward(q);
            let dp = (a.translation.vector - b.translation.vector).norm();
            let dr = pose::rotation_distance(a.rotation.matrix(), b.rotation.matrix());
            if !(dp < 1e-9 && dr < 1e-9) {
                return Err(ModelError::SelfCheckFailed);
            }
        }
        Ok(())
    }

    /// Lower joint limits, rad.
    pub fn lower_limits(&self) -> &[T; ARM_DOF] {
        &self.lower
    }
    /// Upper joint limits, rad.
    pub fn upper_limits(&self) -> &[T; ARM_DOF] {
        &self.upper
    }
    /// Joint speed limits, rad/s.
    pub fn speed_limits(&self) -> &[T; ARM_DOF] {
        &self.velocity
    }
    /// The SRS link lengths, m.
    pub fn dimensions(&self) -> &SrsDimensions<T> {
        &self.dims
    }
    /// The arm's base link in the robot base frame.
    pub fn mount(&self) -> &Pose<T> {
        &self.mount
    }
    /// Shoulder centre S in the robot base frame, m.
    pub fn shoulder(&self) -> Vector3<T> {
        self.base_to_canonical.translation.vector
    }
    /// The fixed transform from the flange to `frame`.
    pub fn tool_offset(&self, frame: ToolFrame) -> Pose<T> {
        match frame {
            ToolFrame::Flange => Pose::identity(),
            ToolFrame::Palm => self.palm,
            ToolFrame::Fingertips => self.fingertips,
        }
    }

    /// True when every joint of `q` is finite and within `[lower, upper]`.
    pub fn within_limits(&self, q: &[T; ARM_DOF]) -> bool {
        q.iter().zip(self.lower.iter().zip(self.upper.iter())).all(|(&x, (&lo, &hi))| x >= lo && x <= hi)
    }

    /// Pose of `frame` in the robot base frame at configuration `q` (rad), through the URDF chain.
    pub fn forward(&self, q: &[T; ARM_DOF], frame: ToolFrame) -> Pose<T> {
        let f = self.frames(q);
        f.tool(frame)
    }

    /// Every link frame at `q`, for positions, collision capsules and Jacobians.
    pub fn frames(&self, q: &[T; ARM_DOF]) -> LinkFrames<T> {
        let mut link = [self.mount; ARM_DOF + 1];
        let mut axis = [Vector3::zeros(); ARM_DOF];
        let mut current = self.mount;
        for i in 0..ARM_DOF {
            // The child link frame of a URDF joint is the joint frame rotated about the axis.
            let joint_frame = current * self.joint_origin[i];
            let r = pose::rot_axis(&self.joint_axis[i], q[i]);
            current = pose::pose(joint_frame.rotation.matrix() * r, joint_frame.translation.vector);
            axis[i] = current.rotation.matrix() * self.joint_axis[i];
            link[i + 1] = current;
        }
        let flange = current * self.flange;
        LinkFrames { link, axis, flange, palm: flange * self.palm, fingertips: flange * self.fingertips }
    }

    /// Flange pose through the canonical SRS product (what the solver inverts). Agrees with
    /// [`forward`](Self::forward) to rounding.
    pub fn canonical_forward(&self, q: &[T; ARM_DOF]) -> Pose<T> {
        let th = self.to_canonical(q);
        let r03 = pose::rot_z(th[0]) * pose::rot_y(th[1]) * pose::rot_z(th[2]);
        let r04 = r03 * pose::rot_y(th[3]);
        let r07 = r04 * pose::rot_z(th[4]) * pose::rot_y(th[5]) * pose::rot_z(th[6]);
        let z = Vector3::z();
        let w = r03 * z * self.dims.d_se + r04 * z * self.dims.d_ew;
        self.base_to_canonical * pose::pose(r07, w) * self.wrist_to_flange
    }

    /// URDF joint values → canonical angles θ.
    pub(crate) fn to_canonical(&self, q: &[T; ARM_DOF]) -> [T; ARM_DOF] {
        let mut th = *q;
        for (t, s) in th.iter_mut().zip(self.sign.iter()) {
            *t *= *s;
        }
        th
    }
}

/// All frames of an arm at one configuration, in the robot base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkFrames<T: Real> {
    link: [Pose<T>; ARM_DOF + 1],
    axis: [Vector3<T>; ARM_DOF],
    flange: Pose<T>,
    palm: Pose<T>,
    fingertips: Pose<T>,
}

impl<T: Real> LinkFrames<T> {
    /// The frame of `link` (for `Link::Base`, the mount).
    pub fn link(&self, link: Link) -> &Pose<T> {
        // `Link::index` is at most ARM_DOF, the array has ARM_DOF + 1 entries.
        &self.link[link.index()]
    }
    /// The pose of a tool frame.
    pub fn tool(&self, frame: ToolFrame) -> Pose<T> {
        match frame {
            ToolFrame::Flange => self.flange,
            ToolFrame::Palm => self.palm,
            ToolFrame::Fingertips => self.fingertips,
        }
    }
    /// Joint origins (on the joint axes) in the robot base frame, m: joint i's origin is the
    /// origin of link i's frame.
    pub fn joint_position(&self, joint: usize) -> Option<Vector3<T>> {
        self.link.get(joint).filter(|_| joint >= 1).map(|p| p.translation.vector)
    }
    /// Unit axis of joint `joint` (1..=7) in the robot base frame.
    pub fn joint_axis(&self, joint: usize) -> Option<Vector3<T>> {
        joint.checked_sub(1).and_then(|i| self.axis.get(i)).copied()
    }

    /// The 3x7 position Jacobian of the point `p` (robot base frame, m) fixed on `link`:
    /// `ṗ = J q̇`. Columns of joints beyond the link are zero.
    pub fn point_jacobian(&self, link: Link, p: &Vector3<T>) -> nalgebra::SMatrix<T, 3, ARM_DOF> {
        let mut j = nalgebra::SMatrix::<T, 3, ARM_DOF>::zeros();
        for i in 0..link.index() {
            let o = self.link[i + 1].translation.vector;
            let c = self.axis[i].cross(&(p - o));
            j.set_column(i, &c);
        }
        j
    }

    /// The 6x7 geometric Jacobian of the point `p` (robot base frame, m) fixed on `link`: rows 0-2
    /// linear velocity (m/s per rad/s), rows 3-5 angular velocity, robot base frame.
    pub fn jacobian(&self, link: Link, p: &Vector3<T>) -> nalgebra::SMatrix<T, 6, ARM_DOF> {
        let mut j = nalgebra::SMatrix::<T, 6, ARM_DOF>::zeros();
        for i in 0..link.index() {
            let o = self.link[i + 1].translation.vector;
            let v = self.axis[i].cross(&(p - o));
            let w = self.axis[i];
            j.set_column(i, &nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z));
        }
        j
    }

    /// The 6x7 geometric Jacobian of a tool frame origin.
    pub fn tool_jacobian(&self, frame: ToolFrame) -> nalgebra::SMatrix<T, 6, ARM_DOF> {
        let p = self.tool(frame).translation.vector;
        self.jacobian(Link::L7, &p)
    }
}

// ---------------------------------------------------------------------------------------------
// f64 construction and SRS checks

/// The joint chain in f64, as the spec gives it.
struct Chain64 {
    mount: Pose<f64>,
    origin: [Pose<f64>; ARM_DOF],
    axis: [Vector3<f64>; ARM_DOF],
    flange: Pose<f64>,
}

/// The derived SRS structure in f64.
struct Srs64 {
    base_to_canonical: Pose<f64>,
    sign: [f64; ARM_DOF],
    d_bs: f64,
    d_se: f64,
    d_ew: f64,
    d_wf: f64,
    wrist_to_flange: Pose<f64>,
}

impl Chain64 {
    fn new(spec: &ArmSpec) -> Result<Self, ModelError> {
        if !(spec_is_finite(&spec.mount)
            && spec_is_finite(&spec.flange)
            && spec_is_finite(&spec.palm)
            && spec_is_finite(&spec.fingertips))
        {
            return Err(ModelError::NonFinite { joint: 0 });
        }
        let mut origin = [Pose::identity(); ARM_DOF];
        let mut axis = [Vector3::zeros(); ARM_DOF];
        for (i, j) in spec.joints.iter().enumerate() {
            let joint = (i + 1) as u8;
            let finite = spec_is_finite(&j.origin)
                && j.axis.iter().all(|x| x.is_finite())
                && j.lower.is_finite()
                && j.upper.is_finite()
                && j.velocity.is_finite();
            if !finite {
                return Err(ModelError::NonFinite { joint });
            }
            let pi = core::f64::consts::PI;
            if !(j.lower < j.upper && j.lower >= -pi && j.upper <= pi && j.velocity > 0.0) {
                return Err(ModelError::BadLimits { joint });
            }
            let a = Vector3::new(j.axis[0], j.axis[1], j.axis[2]);
            let n = a.norm();
            if !(n > 1e-12) {
                return Err(ModelError::ZeroAxis { joint });
            }
            axis[i] = a / n;
            origin[i] = pose::pose_from_spec(&j.origin);
        }
        Ok(Self {
            mount: pose::pose_from_spec(&spec.mount),
            origin,
            axis,
            flange: pose::pose_from_spec(&spec.flange),
        })
    }

    /// Joint axes (unit) and points on them at q = 0, in the robot base frame.
    fn zero_axes(&self) -> ([Vector3<f64>; ARM_DOF], [Vector3<f64>; ARM_DOF], Pose<f64>) {
        let mut dir = [Vector3::zeros(); ARM_DOF];
        let mut point = [Vector3::zeros(); ARM_DOF];
        let mut current = self.mount;
        for i in 0..ARM_DOF {
            current *= self.origin[i];
            dir[i] = current.rotation.matrix() * self.axis[i];
            point[i] = current.translation.vector;
        }
        (dir, point, current * self.flange)
    }

    fn srs_structure(&self) -> Result<Srs64, ModelError> {
        let (dir, point, flange0) = self.zero_axes();
        let parallel = |a: &Vector3<f64>, b: &Vector3<f64>| a.cross(b).norm() < DIRECTION_TOLERANCE;
        let perpendicular = |a: &Vector3<f64>, b: &Vector3<f64>| a.dot(b).abs() < DIRECTION_TOLERANCE;
        let line = dir[0];
        // Axes 3, 5, 7 (i = 2, 4, 6) first, then 2, 4, 6 (i = 1, 3, 5). Iterators, not an index
        // array: at opt-level "s" the index array was not unrolled and left a bounds check.
        for (i, d) in dir.iter().enumerate().skip(2).step_by(2) {
            if !parallel(d, &line) {
                return Err(ModelError::AxisNotSrs { joint: (i + 1) as u8 });
            }
        }
        for (i, d) in dir.iter().enumerate().skip(1).step_by(2) {
            if !perpendicular(d, &line) {
                return Err(ModelError::AxisNotSrs { joint: (i + 1) as u8 });
            }
        }
        // Shoulder: axis 2 meets axis 1 at S, and axis 3 passes through S.
        let (s1, s2) = closest_points(&point[0], &dir[0], &point[1], &dir[1]);
        if (s1 - s2).norm() > SRS_TOLERANCE_M {
            return Err(ModelError::ShoulderNotSpherical);
        }
        let s = s1;
        if point_line_distance(&s, &point[2], &dir[2]) > SRS_TOLERANCE_M {
            return Err(ModelError::ShoulderNotSpherical);
        }
        // Wrist: axis 6 meets axis 5 at W, axis 7 passes through W.
        let (w1, w2) = closest_points(&point[4], &dir[4], &point[5], &dir[5]);
        if (w1 - w2).norm() > SRS_TOLERANCE_M {
            return Err(ModelError::WristNotSpherical);
        }
        let w = w1;
        if point_line_distance(&w, &point[6], &dir[6]) > SRS_TOLERANCE_M {
            return Err(ModelError::WristNotSpherical);
        }
        // Straight arm at zero: W on the joint-1 axis; the elbow axis crosses the S-W line.
        if point_line_distance(&w, &point[0], &dir[0]) > SRS_TOLERANCE_M {
            return Err(ModelError::ElbowNotOnArmLine);
        }
        let sw = w - s;
        let l = sw.norm();
        if !(l > 1e-6) {
            return Err(ModelError::DegenerateLinks);
        }
        let z = sw / l;
        let (e1, e2) = closest_points(&s, &z, &point[3], &dir[3]);
        if (e1 - e2).norm() > SRS_TOLERANCE_M {
            return Err(ModelError::ElbowNotOnArmLine);
        }
        let d_se = (e1 - s).dot(&z);
        let d_ew = (w - e1).dot(&z);
        if !(d_se > 1e-6 && d_ew > 1e-6 && (d_se - d_ew).abs() > 1e-6) {
            return Err(ModelError::DegenerateLinks);
        }
        let y = dir[1];
        let x = y.cross(&z);
        let rc = Matrix3::from_columns(&[x, y, z]);
        let base_to_canonical = pose::pose(rc, s);
        let canonical_axis = [z, y, z, y, z, y, z];
        let mut sign = [1.0; ARM_DOF];
        for i in 0..ARM_DOF {
            sign[i] = if dir[i].dot(&canonical_axis[i]) >= 0.0 { 1.0 } else { -1.0 };
        }
        let wrist_frame0 = pose::pose(rc, w);
        let wrist_to_flange = wrist_frame0.inverse() * flange0;
        Ok(Srs64 {
            base_to_canonical,
            sign,
            d_bs: (s - self.mount.translation.vector).norm(),
            d_se,
            d_ew,
            d_wf: wrist_to_flange.translation.vector.norm(),
            wrist_to_flange,
        })
    }
}
