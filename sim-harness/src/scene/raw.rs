//! The scene file as TOML gives it, and the checks that turn it into a [`SceneSpec`].

use std::path::Path;

use marc_controller::task::TaskId;
use marc_ik::ARM_DOF;
use serde::Deserialize;

use super::{
    FixedBody, IdenticalPair, ObjectSpec, RobotStart, SceneError, SceneSpec, TargetAnchor, TargetSpec, parse_role,
    pose_xyz_yaw,
};
use crate::robot::Geometry;

/// Slots of the observation layout (objects and targets).
const SLOTS: usize = 2;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    task: String,
    robot: RawRobot,
    #[serde(default)]
    fixed: Vec<RawFixed>,
    #[serde(default)]
    objects: Vec<RawObject>,
    #[serde(default)]
    targets: Vec<RawTarget>,
    identical_pair: Option<RawIdenticalPair>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIdenticalPair {
    objects: [String; 2],
    min_separation: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    base: [f64; 3],
    left_q: [f64; ARM_DOF],
    right_q: [f64; ARM_DOF],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFixed {
    name: String,
    role: String,
    center: [f64; 3],
    size: [f64; 3],
    #[serde(default)]
    yaw: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPart {
    shape: String,
    size: Option<[f64; 3]>,
    radius: Option<f64>,
    length: Option<f64>,
    #[serde(default)]
    at: [f64; 3],
    #[serde(default)]
    yaw: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: String,
    slot: usize,
    mass: f64,
    parts: Vec<RawPart>,
    area_center: [f64; 3],
    #[serde(default)]
    area_size: [f64; 2],
    #[serde(default)]
    yaw_range: [f64; 2],
    #[serde(default)]
    half_turn_symmetric: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    name: String,
    slot: usize,
    position: [f64; 3],
    #[serde(default)]
    yaw: f64,
    on_object: Option<String>,
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl RawPart {
    fn geometry(&self, err: &dyn Fn(&str, String) -> SceneError) -> Result<Geometry, SceneError> {
        let need = |field: &str, v: Option<f64>| -> Result<f64, SceneError> {
            match v {
                Some(x) if positive(x) => Ok(x),
                Some(x) => Err(err(field, format!("must be a positive number of metres (got {x})"))),
                None => Err(err(field, format!("a {} needs `{field}`", self.shape))),
            }
        };
        let geometry = match self.shape.as_str() {
            "box" => match self.size {
                Some(size) if size.iter().all(|&s| positive(s)) => Geometry::Box { size },
                Some(size) => return Err(err("size", format!("sides must be positive (got {size:?})"))),
                None => return Err(err("size", "a box needs `size` (full side lengths, m)".into())),
            },
            "cylinder" => Geometry::Cylinder {
                radius: need("radius", self.radius)?,
                length: need("length", self.length)?,
            },
            "capsule" => Geometry::Capsule {
                radius: need("radius", self.radius)?,
                length: need("length", self.length)?,
            },
            "sphere" => Geometry::Sphere { radius: need("radius", self.radius)? },
            other => {
                return Err(err(
                    "shape",
                    format!("unknown shape {other:?} (box, cylinder, capsule or sphere)"),
                ));
            }
        };
        if !finite(&self.at) || !self.yaw.is_finite() {
            return Err(err("at", "position and yaw must be finite".into()));
        }
        Ok(geometry)
    }
}

impl RawScene {
    pub(super) fn check(self, file: &Path) -> Result<SceneSpec, SceneError> {
        let task = TaskId::from_name(&self.task).ok_or_else(|| {
            let names: Vec<&str> = TaskId::ALL.iter().map(|t| t.name()).collect();
            SceneError::new(
                file,
                "task",
                format!("unknown task {:?} (one of {})", self.task, names.join(", ")),
            )
        })?;
        let r = &self.robot;
        if !finite(&r.base) || !finite(&r.left_q) || !finite(&r.right_q) {
            return Err(SceneError::new(file, "robot", "base and joint angles must be finite"));
        }
        let robot = RobotStart { base: r.base, arm_q: [r.left_q, r.right_q] };

        let mut fixed = Vec::with_capacity(self.fixed.len());
        for (k, f) in self.fixed.iter().enumerate() {
            let at = format!("fixed[{k}] {:?}", f.name);
            let role = parse_role(&f.role).ok_or_else(|| {
                SceneError::new(
                    file,
                    format!("{at}: role"),
                    format!("unknown role {:?} (floor, table, ugv, platform or beam)", f.role),
                )
            })?;
            if !f.size.iter().all(|&s| positive(s)) {
                return Err(SceneError::new(
                    file,
                    format!("{at}: size"),
                    format!("sides must be positive (got {:?})", f.size),
                ));
            }
            if !finite(&f.center) || !f.yaw.is_finite() {
                return Err(SceneError::new(file, format!("{at}: center"), "centre and yaw must be finite"));
            }
            fixed.push(FixedBody {
                name: f.name.clone(),
                role,
                pose: pose_xyz_yaw(f.center, f.yaw),
                size: f.size,
            });
        }

        let mut objects = Vec::with_capacity(self.objects.len());
        for (k, o) in self.objects.iter().enumerate() {
            let at = format!("objects[{k}] {:?}", o.name);
            let err_at =
                |field: &str, problem: String| SceneError::new(file, format!("{at}: {field}"), problem);
            if o.slot >= SLOTS {
                return Err(err_at("slot", format!("must be 0 or 1 (got {})", o.slot)));
            }
            if objects.iter().any(|x: &ObjectSpec| x.slot == o.slot) {
                return Err(err_at("slot", format!("slot {} is already used by another object", o.slot)));
            }
            if !positive(o.mass) {
                return Err(err_at("mass", format!("must be a positive number of kg (got {})", o.mass)));
            }
            if o.parts.is_empty() {
                return Err(err_at("parts", "an object needs at least one part".into()));
            }
            let mut parts = Vec::with_capacity(o.parts.len());
            for (j, p) in o.parts.iter().enumerate() {
                let part_err = |field: &str, problem: String| {
                    SceneError::new(file, format!("{at}: parts[{j}].{field}"), problem)
                };
                parts.push((p.geometry(&part_err)?, pose_xyz_yaw(p.at, p.yaw)));
            }
            if !finite(&o.area_center) {
                return Err(err_at("area_center", "must be finite".into()));
            }
            if !o.area_size.iter().all(|&s| s.is_finite() && s >= 0.0) {
                return Err(err_at("area_size", format!("extents must be ≥ 0 (got {:?})", o.area_size)));
            }
            if !finite(&o.yaw_range) || o.yaw_range[0] > o.yaw_range[1] {
                return Err(err_at(
                    "yaw_range",
                    format!("must be finite, low ≤ high (got {:?})", o.yaw_range),
                ));
            }
            objects.push(ObjectSpec {
                name: o.name.clone(),
                slot: o.slot,
                mass_kg: o.mass,
                parts,
                area_center: o.area_center,
                area_size: o.area_size,
                yaw_range: o.yaw_range,
                half_turn_symmetric: o.half_turn_symmetric,
            });
            if o.half_turn_symmetric
                && let Some(j) = unmatched_half_turn_part(&objects[k].parts)
            {
                return Err(err_at(
                    "half_turn_symmetric",
                    format!("parts[{j}] has no part of the same shape where half a turn about z takes it"),
                ));
            }
        }

        let mut targets = Vec::with_capacity(self.targets.len());
        for (k, t) in self.targets.iter().enumerate() {
            let at = format!("targets[{k}] {:?}", t.name);
            let err_at =
                |field: &str, problem: String| SceneError::new(file, format!("{at}: {field}"), problem);
            if t.slot >= SLOTS {
                return Err(err_at("slot", format!("must be 0 or 1 (got {})", t.slot)));
            }
            if targets.iter().any(|x: &TargetSpec| x.slot == t.slot) {
                return Err(err_at("slot", format!("slot {} is already used by another target", t.slot)));
            }
            if !finite(&t.position) || !t.yaw.is_finite() {
                return Err(err_at("position", "position and yaw must be finite".into()));
            }
            let anchor = match &t.on_object {
                None => TargetAnchor::World,
                Some(name) => match objects.iter().position(|o| &o.name == name) {
                    Some(i) => TargetAnchor::Object(i),
                    None => return Err(err_at("on_object", format!("no object is called {name:?}"))),
                },
            };
            targets.push(TargetSpec {
                name: t.name.clone(),
                slot: t.slot,
                anchor,
                position: t.position,
                yaw: t.yaw,
            });
        }
        for (i, o) in objects.iter().enumerate().filter(|(_, o)| o.half_turn_symmetric) {
            let on: Vec<&TargetSpec> =
                targets.iter().filter(|t| t.anchor == TargetAnchor::Object(i)).collect();
            let images = match on.as_slice() {
                [] => true,
                [a, b] => {
                    let [ax, ay, az] = a.position;
                    let [bx, by, bz] = b.position;
                    (ax + bx).abs() < SYMMETRY_TOLERANCE_M
                        && (ay + by).abs() < SYMMETRY_TOLERANCE_M
                        && (az - bz).abs() < SYMMETRY_TOLERANCE_M
                }
                _ => false,
            };
            if !images {
                return Err(SceneError::new(
                    file,
                    format!("objects[{i}] {:?}: half_turn_symmetric", o.name),
                    "the targets on a half-turn symmetric object must be none, or two that half a turn \
                     about z swaps",
                ));
            }
        }
        let identical_pair = match &self.identical_pair {
            None => None,
            Some(pair) => {
                let err = |field: &str, problem: String| {
                    SceneError::new(file, format!("identical_pair: {field}"), problem)
                };
                let index = |name: &String| {
                    objects
                        .iter()
                        .position(|o| &o.name == name)
                        .ok_or_else(|| err("objects", format!("no object is called {name:?}")))
                };
                let (a, b) = (index(&pair.objects[0])?, index(&pair.objects[1])?);
                if a == b {
                    return Err(err("objects", "names the same object twice".into()));
                }
                let (oa, ob) = (&objects[a], &objects[b]);
                if oa.parts != ob.parts || oa.mass_kg != ob.mass_kg {
                    return Err(err("objects", format!("{:?} and {:?} differ in parts or mass", oa.name, ob.name)));
                }
                if oa.area_center != ob.area_center || oa.area_size != ob.area_size || oa.yaw_range != ob.yaw_range {
                    return Err(err(
                        "objects",
                        format!("{:?} and {:?} must share one area (area_center, area_size, yaw_range)", oa.name, ob.name),
                    ));
                }
                // Two draws this close must be rare, or the redraws would bias the area.
                let [sx, sy] = oa.area_size;
                if !pair.min_separation.is_finite() || pair.min_separation < 0.0 || pair.min_separation > 0.25 * sx.min(sy) {
                    return Err(err(
                        "min_separation",
                        format!(
                            "must be between 0 and a quarter of the area's smaller side ({} m; got {})",
                            0.25 * sx.min(sy),
                            pair.min_separation
                        ),
                    ));
                }
                Some(IdenticalPair { objects: [a, b], min_separation_m: pair.min_separation })
            }
        };
        Ok(SceneSpec { task, fixed, objects, targets, robot, identical_pair })
    }
}

/// How far a half-turned part or target may be from its image, m.
const SYMMETRY_TOLERANCE_M: f64 = 1e-9;

/// The first part that half a turn about the object's z axis does not take onto a part of the
/// same shape and orientation (a box's image may be turned half a turn itself).
fn unmatched_half_turn_part(parts: &[(Geometry, marc_ik::Pose<f64>)]) -> Option<usize> {
    let half_turn = pose_xyz_yaw([0.0; 3], std::f64::consts::PI);
    parts.iter().position(|(geometry, pose)| {
        let image = half_turn * pose;
        !parts.iter().any(|(g, p)| {
            g == geometry
                && (p.translation.vector - image.translation.vector).norm() < SYMMETRY_TOLERANCE_M
                && {
                    // Boxes, cylinders and capsules along z are symmetric under their own half
                    // turn about z, so compare the axes up to sign.
                    let (r, s) = (p.rotation.matrix(), image.rotation.matrix());
                    (0..3).all(|c| {
                        let (u, v) = (r.column(c), s.column(c));
                        (u - v).norm() < 1e-9 || (u + v).norm() < 1e-9
                    })
                }
        })
    })
}
