#!/usr/bin/env python3
"""Generates sim-harness/assets/marc_robot.urdf, the MARC robot (wheeled base + two iiwa 14 arms).

The URDF is the source of truth; this script only keeps its numbers consistent (inertia tensors
from masses and dimensions, limits in radians with full precision). Edit the tables here and run

    python3 sim-harness/assets/gen_robot_urdf.py > sim-harness/assets/marc_robot.urdf

then `cargo test -p marc-sim`, which checks the arms against `marc_ik::LEFT_ARM` / `RIGHT_ARM`.

Conventions: metres, radians, kilograms. Angles are written with Python's repr, the shortest text
that reads back as the same f64 (17 significant digits at most), so `deg * pi / 180` computed here
equals `marc_ik`'s `deg(..)` bit for bit.
"""

import math
import sys

PI = math.pi


def deg(d):
    # Same expression and order as marc_ik::spec::deg: d * PI / 180.0.
    return d * PI / 180.0


def ang(x):
    """An angle (or angular speed) as the shortest text that reads back as the same f64."""
    if x == 0.0:
        return "0"
    return repr(float(x))


def num(x):
    """A length, mass or inertia rounded to 12 significant digits (hides binary noise such as
    0.25 - 0.16 = 0.09000000000000002); integers without a trailing '.0'."""
    x = float(f"{float(x):.12g}")
    if x == 0.0:
        return "0"
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def vec(v):
    return " ".join(num(x) for x in v)


# ----------------------------------------------------------------------------------------------
# Inertia tensors (about the centre of mass, in the link frame axes)


def box_inertia(m, sx, sy, sz):
    return (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0, m * (sx * sx + sy * sy) / 12.0)


def cylinder_inertia(m, r, h, axis="z"):
    """Solid cylinder of radius r and height h with its axis along `axis`."""
    a = m * r * r / 2.0
    b = m * (3.0 * r * r + h * h) / 12.0
    return {"x": (a, b, b), "y": (b, a, b), "z": (b, b, a)}[axis]


def compound_z(parts):
    """Mass, centre of mass and diagonal inertia of boxes stacked on one vertical line.

    parts: (mass, (x, y, z) centre, (ixx, iyy, izz) about own centre); all centres share x and y,
    so the parallel-axis terms are diagonal.
    """
    m = sum(p[0] for p in parts)
    cx, cy = parts[0][1][0], parts[0][1][1]
    assert all(p[1][0] == cx and p[1][1] == cy for p in parts)
    cz = sum(p[0] * p[1][2] for p in parts) / m
    ixx = sum(p[2][0] + p[0] * (p[1][2] - cz) ** 2 for p in parts)
    iyy = sum(p[2][1] + p[0] * (p[1][2] - cz) ** 2 for p in parts)
    izz = sum(p[2][2] for p in parts)
    return m, (cx, cy, cz), (ixx, iyy, izz)


# ----------------------------------------------------------------------------------------------
# Emitters

out = []


def emit(s=""):
    out.append(s)


def origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    if all(x == 0.0 for x in rpy):
        return f'<origin xyz="{vec(xyz)}" rpy="0 0 0"/>'
    return f'<origin xyz="{vec(xyz)}" rpy="{" ".join(ang(a) for a in rpy)}"/>'


def geometry(shape):
    kind = shape[0]
    if kind == "box":
        return f'<box size="{vec(shape[1])}"/>'
    if kind == "cylinder":
        return f'<cylinder radius="{num(shape[1])}" length="{num(shape[2])}"/>'
    if kind == "capsule":
        return f'<capsule radius="{num(shape[1])}" length="{num(shape[2])}"/>'
    if kind == "sphere":
        return f'<sphere radius="{num(shape[1])}"/>'
    raise ValueError(kind)


def link(name, mass=None, com=(0.0, 0.0, 0.0), inertia=None, shapes=(), material=None, comment=None):
    """shapes: list of (geometry tuple, xyz, rpy); used for both collision and visual."""
    if comment:
        emit(f"  <!-- {comment} -->")
    if mass is None and not shapes:
        emit(f'  <link name="{name}"/>')
        return
    emit(f'  <link name="{name}">')
    if mass is not None:
        ixx, iyy, izz = inertia
        emit("    <inertial>")
        emit(f"      {origin(com)}")
        emit(f'      <mass value="{num(mass)}"/>')
        emit(f'      <inertia ixx="{num(ixx)}" ixy="0" ixz="0" iyy="{num(iyy)}" iyz="0" izz="{num(izz)}"/>')
        emit("    </inertial>")
    for shape, xyz, rpy in shapes:
        emit("    <visual>")
        emit(f"      {origin(xyz, rpy)}")
        emit(f"      <geometry>{geometry(shape)}</geometry>")
        if material:
            emit(f'      <material name="{material}"/>')
        emit("    </visual>")
    for shape, xyz, rpy in shapes:
        emit("    <collision>")
        emit(f"      {origin(xyz, rpy)}")
        emit(f"      <geometry>{geometry(shape)}</geometry>")
        emit("    </collision>")
    emit("  </link>")


def joint(name, kind, parent, child, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), axis=None, limit=None, comment=None):
    """limit: (lower, upper, effort, velocity); lower/upper None for continuous joints."""
    if comment:
        emit(f"  <!-- {comment} -->")
    emit(f'  <joint name="{name}" type="{kind}">')
    emit(f"    {origin(xyz, rpy)}")
    emit(f'    <parent link="{parent}"/>')
    emit(f'    <child link="{child}"/>')
    if axis is not None:
        emit(f'    <axis xyz="{vec(axis)}"/>')
    if limit is not None:
        lower, upper, effort, velocity = limit
        # Angular limits in full precision; prismatic limits (m, m/s) rounded like lengths.
        lim = ang if kind in ("revolute", "continuous") else num
        if lower is None:
            emit(f'    <limit effort="{num(effort)}" velocity="{lim(velocity)}"/>')
        else:
            emit(
                f'    <limit lower="{lim(lower)}" upper="{lim(upper)}" effort="{num(effort)}" velocity="{lim(velocity)}"/>'
            )
    emit("  </joint>")


# ----------------------------------------------------------------------------------------------
# The robot

# Base (UGV): frame on the floor under the base centre; body box with its bottom 0.15 m up.
BASE_SIZE = (0.90, 0.60, 0.25)
BASE_BOTTOM = 0.15
BASE_TOP = BASE_BOTTOM + BASE_SIZE[2]  # 0.40
BASE_MASS = 150.0

# Wheels: steer axis through the wheel centre, wheel touching the floor.
WHEEL_RADIUS = 0.15
WHEEL_WIDTH = 0.08
WHEEL_MASS = 5.0
STEER_MASS = 1.0  # the steering fork / motor housing, no collision shape
WHEEL_X, WHEEL_Y = 0.32, 0.30
CORNERS = [("front_left", 1, 1), ("front_right", 1, -1), ("rear_left", -1, 1), ("rear_right", -1, -1)]
STEER_LIMIT = deg(90.0)
STEER_EFFORT, STEER_VELOCITY = 50.0, 3.0  # N·m, rad/s
DRIVE_EFFORT, DRIVE_VELOCITY = 40.0, 20.0  # N·m, rad/s (3 m/s at r = 0.15 m)

# The base's collision is a compound that leaves a well around each wheel, so no wheel touches the
# body at any steer angle: a steered wheel stays within a circle of radius
# sqrt(0.15² + 0.04²) ≈ 0.155 m about its steer axis, up to z = 0.30.
WELL = math.hypot(WHEEL_RADIUS, WHEEL_WIDTH / 2.0) + 0.01  # 0.165 m
DECK_BOTTOM = 2.0 * WHEEL_RADIUS + 0.01  # 0.31 m, 1 cm above the wheel tops
LOWER_H = DECK_BOTTOM - BASE_BOTTOM
LOWER_LONG = (BASE_SIZE[0], 2.0 * round(WHEEL_Y - WELL, 3), LOWER_H)  # 0.90 x 0.27
LOWER_LAT = (2.0 * round(WHEEL_X - WELL, 3), BASE_SIZE[1], LOWER_H)  # 0.31 x 0.60
DECK = (BASE_SIZE[0], BASE_SIZE[1], BASE_TOP - DECK_BOTTOM)

# Torso: column on the base with the arm mounting plate on top (plate top = arm base height).
TORSO_XYZ = (0.25, 0.0, BASE_TOP)  # torso frame on the base's top face
COLUMN = (0.20, 0.30, 0.25)
PLATE = (0.30, 0.70, 0.05)
COLUMN_MASS, PLATE_MASS = 24.0, 6.0  # 30 kg in all
ARM_MOUNT_HEIGHT = 0.70
ARM_MOUNT_IN_TORSO_Z = ARM_MOUNT_HEIGHT - BASE_TOP  # 0.30; 0.40 + 0.30 == 0.70 exactly in f64
assert TORSO_XYZ[2] + ARM_MOUNT_IN_TORSO_Z == 0.70
ARM_LATERAL = 0.22

# KUKA LBR iiwa 14 R820 (marc_ik::spec). Joint k's origin in link k-1, along z.
JOINT_Z = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081]
AXES = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
LIMITS_DEG = [170, 120, 170, 120, 170, 120, 175]
SPEEDS_DEG = [85, 85, 100, 75, 130, 135, 135]
EFFORTS = [320, 320, 176, 176, 110, 40, 40]  # N·m
FLANGE_Z = 0.045
# Link k's extent along its z axis: from its joint (z = 0) to the next joint (link 7: the flange).
LINK_SPAN = [JOINT_Z[0]] + JOINT_Z[1:] + [FLANGE_Z]  # links 0..7
LINK_MASS = [4.0, 4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3]  # link 0 (the base flange) has 4 kg too
LINK_RADIUS = [0.09, 0.09, 0.09, 0.08, 0.08, 0.07, 0.07, 0.05]
# Collision capsule segment [z0, z1] on each link's z axis. Joint to next joint, except:
# - link 0 starts one radius up, so it does not dig into the mounting plate;
# - link 5 stops 0.0955 m short of the wrist centre and link 6 is a short "wrist ball" at the
#   wrist centre, so link 5 stays clear of link 7 for |q6| <= 90° (5 mm at 90°) and link 6 stays
#   clear of the gripper at every q; the spans overlap end to end, so the arm is covered without
#   gaps.
CAPSULE_SEGMENT = [
    (LINK_RADIUS[0], JOINT_Z[0]),
    (0.0, JOINT_Z[1]),
    (0.0, JOINT_Z[2]),
    (0.0, JOINT_Z[3]),
    (0.0, JOINT_Z[4]),
    (0.0, 0.12),
    (0.0, 0.04),
    (0.0, FLANGE_Z),
]

# Gripper (parallel, two fingers), in the flange frame: body z 0..0.06 (its face is the palm
# centre), fingers from the face to z 0.17, finger pads the distal 3 cm (centre z 0.155).
PALM_Z = 0.060
FINGERTIPS_Z = 0.155
GRIPPER_BODY = (0.07, 0.13, PALM_Z)
GRIPPER_MASS = 0.9
FINGER = (0.02, 0.012, 0.11)  # x, y (thickness), z (length)
FINGER_MASS = 0.1
FINGER_GAP = 0.001  # each finger's inner face is 1 mm off the centre line when closed
FINGER_STROKE = 0.04
FINGER_EFFORT, FINGER_VELOCITY = 20.0, 0.1  # N, m/s
FINGER_PAD = 0.03  # distal part of each finger that touches the object
assert abs(PALM_Z + FINGER[2] - FINGER_PAD / 2.0 - FINGERTIPS_Z) < 1e-12


def main():
    emit('<?xml version="1.0"?>')
    emit("<!--")
    emit("  MARC robot: a four-wheel-steered UGV with a torso column and two KUKA LBR iiwa 14 R820 arms,")
    emit("  each with a parallel two-finger gripper. Units: m, rad, kg, N, N·m, s.")
    emit("")
    emit("  Generated by sim-harness/assets/gen_robot_urdf.py (inertias from masses and dimensions);")
    emit("  edit that script and regenerate rather than editing numbers here.")
    emit("")
    emit("  The arm geometry must equal marc_ik::LEFT_ARM / RIGHT_ARM (ik/src/spec.rs); the marc-sim")
    emit("  loader checks the SRS structure and a test compares both arms with those constants.")
    emit("  Collision shapes are primitives only. Capsules follow urdf-rs / rapier3d-urdf: the axis is")
    emit("  the collision frame's z, `length` is the straight part between the two hemisphere centres.")
    emit("  Links without inertial, visual or collision (flange, palm and fingertip centres) are named")
    emit("  frames.")
    emit("-->")
    emit('<robot name="marc">')
    emit('  <material name="base_grey"><color rgba="0.35 0.37 0.40 1"/></material>')
    emit('  <material name="wheel_black"><color rgba="0.08 0.08 0.08 1"/></material>')
    emit('  <material name="torso_grey"><color rgba="0.55 0.57 0.60 1"/></material>')
    emit('  <material name="kuka_orange"><color rgba="1.0 0.42 0.0 1"/></material>')
    emit('  <material name="kuka_white"><color rgba="0.92 0.92 0.92 1"/></material>')
    emit('  <material name="gripper_dark"><color rgba="0.2 0.2 0.22 1"/></material>')
    emit()

    # Base
    lower_z = BASE_BOTTOM + LOWER_H / 2.0
    deck_z = DECK_BOTTOM + DECK[2] / 2.0
    link(
        "base_link",
        BASE_MASS,
        (0.0, 0.0, BASE_BOTTOM + BASE_SIZE[2] / 2.0),
        box_inertia(BASE_MASS, *BASE_SIZE),
        [
            (("box", DECK), (0.0, 0.0, deck_z), (0, 0, 0)),
            (("box", LOWER_LONG), (0.0, 0.0, lower_z), (0, 0, 0)),
            (("box", LOWER_LAT), (0.0, 0.0, lower_z), (0, 0, 0)),
        ],
        "base_grey",
        comment="UGV base: frame on the floor under the base centre, x forward, z up. Body 0.9 x 0.6 x 0.25 m "
        "from z 0.15 to 0.40 (inertia of the full box); the collision boxes leave a well around each wheel.",
    )
    emit()

    # Wheels
    for name, sx, sy in CORNERS:
        steer = f"{name}_steer"
        wheel = f"{name}_wheel"
        link(
            steer,
            STEER_MASS,
            (0.0, 0.0, 0.0),
            box_inertia(STEER_MASS, 0.06, 0.06, 0.06),
            comment=f"{name} wheel module: steering fork (no collision shape)",
        )
        link(
            wheel,
            WHEEL_MASS,
            (0.0, 0.0, 0.0),
            cylinder_inertia(WHEEL_MASS, WHEEL_RADIUS, WHEEL_WIDTH, "y"),
            [(("cylinder", WHEEL_RADIUS, WHEEL_WIDTH), (0.0, 0.0, 0.0), (PI / 2.0, 0.0, 0.0))],
            "wheel_black",
        )
        joint(
            f"{steer}_joint",
            "revolute",
            "base_link",
            steer,
            (sx * WHEEL_X, sy * WHEEL_Y, WHEEL_RADIUS),
            axis=(0, 0, 1),
            limit=(-STEER_LIMIT, STEER_LIMIT, STEER_EFFORT, STEER_VELOCITY),
        )
        joint(
            f"{name}_drive_joint",
            "continuous",
            steer,
            wheel,
            axis=(0, 1, 0),
            limit=(None, None, DRIVE_EFFORT, DRIVE_VELOCITY),
        )
        emit()

    # Torso
    col = (COLUMN_MASS, (0.0, 0.0, COLUMN[2] / 2.0), box_inertia(COLUMN_MASS, *COLUMN))
    plate_z = ARM_MOUNT_IN_TORSO_Z - PLATE[2] / 2.0
    pl = (PLATE_MASS, (0.0, 0.0, plate_z), box_inertia(PLATE_MASS, *PLATE))
    m, com, inertia = compound_z([col, pl])
    link(
        "torso",
        m,
        com,
        inertia,
        [
            (("box", COLUMN), col[1], (0, 0, 0)),
            (("box", PLATE), pl[1], (0, 0, 0)),
        ],
        "torso_grey",
        comment="Torso column (0.20 x 0.30 x 0.25 m) with the arm mounting plate (0.30 x 0.70 x 0.05 m) on top; "
        "frame on the base's top face, the plate's top face at z 0.30 in this frame (0.70 in base_link).",
    )
    joint("torso_joint", "fixed", "base_link", "torso", TORSO_XYZ)
    emit()

    # Arms
    for side, sy in [("left", 1), ("right", -1)]:
        emit(f"  <!-- ===== {side} arm: KUKA LBR iiwa 14 R820, base at (0.25, {num(sy * ARM_LATERAL)}, 0.70) ===== -->")
        for k in range(8):
            z0, z1 = CAPSULE_SEGMENT[k]
            r = LINK_RADIUS[k]
            span = LINK_SPAN[k]
            link(
                f"{side}_link_{k}",
                LINK_MASS[k],
                (0.0, 0.0, span / 2.0),
                cylinder_inertia(LINK_MASS[k], r, span, "z"),
                [(("capsule", r, z1 - z0), (0.0, 0.0, (z0 + z1) / 2.0), (0, 0, 0))],
                "kuka_orange" if k in (0, 2, 4, 6) else "kuka_white",
            )
        joint(
            f"{side}_arm_mount_joint",
            "fixed",
            "torso",
            f"{side}_link_0",
            (0.0, sy * ARM_LATERAL, ARM_MOUNT_IN_TORSO_Z),
        )
        for k in range(7):
            lim = deg(LIMITS_DEG[k])
            joint(
                f"{side}_joint_{k + 1}",
                "revolute",
                f"{side}_link_{k}",
                f"{side}_link_{k + 1}",
                (0.0, 0.0, JOINT_Z[k]),
                axis=AXES[k],
                limit=(-lim, lim, EFFORTS[k], deg(SPEEDS_DEG[k])),
            )
        # Flange, gripper, named frames.
        link(f"{side}_flange", comment=f"{side} flange: named frame, 0.045 m beyond joint 7")
        joint(f"{side}_flange_joint", "fixed", f"{side}_link_7", f"{side}_flange", (0.0, 0.0, FLANGE_Z))
        link(
            f"{side}_gripper",
            GRIPPER_MASS,
            (0.0, 0.0, GRIPPER_BODY[2] / 2.0),
            box_inertia(GRIPPER_MASS, *GRIPPER_BODY),
            [(("box", GRIPPER_BODY), (0.0, 0.0, GRIPPER_BODY[2] / 2.0), (0, 0, 0))],
            "gripper_dark",
            comment=f"{side} gripper body: flange face to z 0.06 (the palm)",
        )
        joint(f"{side}_gripper_joint", "fixed", f"{side}_flange", f"{side}_gripper")
        for finger, fy in [("left", 1), ("right", -1)]:
            cy = fy * FINGER[1] / 2.0
            link(
                f"{side}_finger_{finger}",
                FINGER_MASS,
                (0.0, cy, FINGER[2] / 2.0),
                box_inertia(FINGER_MASS, *FINGER),
                [(("box", FINGER), (0.0, cy, FINGER[2] / 2.0), (0, 0, 0))],
                "kuka_white",
            )
            joint(
                f"{side}_finger_{finger}_joint",
                "prismatic",
                f"{side}_gripper",
                f"{side}_finger_{finger}",
                (0.0, fy * FINGER_GAP, PALM_Z),
                axis=(0, fy, 0),
                limit=(0.0, FINGER_STROKE, FINGER_EFFORT, FINGER_VELOCITY),
            )
        link(f"{side}_palm_center", comment=f"{side} palm centre: named frame on the gripper face")
        joint(f"{side}_palm_center_joint", "fixed", f"{side}_flange", f"{side}_palm_center", (0.0, 0.0, PALM_Z))
        link(f"{side}_fingertip_center", comment=f"{side} fingertip centre (grasp point): middle of the finger pads")
        joint(
            f"{side}_fingertip_center_joint",
            "fixed",
            f"{side}_flange",
            f"{side}_fingertip_center",
            (0.0, 0.0, FINGERTIPS_Z),
        )
        emit()

    emit("</robot>")
    sys.stdout.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
