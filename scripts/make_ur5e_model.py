#!/usr/bin/env python3
"""Write models/ur5e/ur5e.urdf from Universal Robots' published UR5e data.

Kinematics: UR's DH table for the UR5e (standard DH). Link frame i is DH
frame i-1 turned by joint i, so joint i+1 sits at Tz(d_i) Tx(a_i) Rx(alpha_i)
in link i, and ``tool0`` is DH frame 6: the pose of ``tool0`` in ``base`` is
the DH forward kinematics exactly. ``base`` is ``base_link`` turned by pi
about z, as in UR's own description.

Dynamics: UR's published link masses and centres of mass (given in DH frame
i). UR publishes no inertia tensors; each link gets the inertia of a solid
cylinder along it, an approximation stated here and in the URDF.

Run it again after changing this file; tests/test_models.py checks that the
committed URDF is what it writes.
"""

import math
import sys
from pathlib import Path

import numpy as np

# UR5e standard DH: d, a, alpha per joint (m, m, rad).
D = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
A = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
ALPHA = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]
# Published masses (kg) and centres of mass in DH frame i (m).
MASS = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
COM = [
    [0.0, -0.02561, 0.00193],
    [0.2125, 0.0, 0.11336],
    [0.15, 0.0, 0.0265],
    [0.0, -0.0018, 0.01634],
    [0.0, 0.0018, 0.01634],
    [0.0, 0.0, -0.001159],
]
BASE_MASS = 4.0  # Not published; the base is welded and never moves.
JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
LINKS = [
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
]
# Data sheet: +-360 deg on every joint, 180 deg/s on every joint (UR5e);
# rated torques 150 N m (size 3 joints) and 28 N m (size 1 wrists).
POSITION_LIMIT = 2 * math.pi
VELOCITY_LIMIT = math.pi
EFFORT = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
# Link radii for visual and collision cylinders (m).
RADIUS = [0.06, 0.054, 0.045, 0.04, 0.04, 0.032]
ARM_COLOR = "0.72 0.76 0.80 1"  # UR light grey-blue.
JOINT_COLOR = "0.18 0.20 0.22 1"  # Dark joint covers.
MATERIALS = {ARM_COLOR: "ur_arm", JOINT_COLOR: "ur_joint"}


def offset(i):
    """Tz(d_i) Tx(a_i) Rx(alpha_i) as a 4x4 matrix."""
    c, s = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    return np.array(
        [[1, 0, 0, A[i]], [0, c, -s, 0], [0, s, c, D[i]], [0, 0, 0, 1.0]]
    )


def fmt(values):
    """Shortest text that reads back as the same doubles."""
    return " ".join(repr(float(v)) for v in values)


def cylinder_between(p, q, radius):
    """Origin (xyz, rpy) and length of a cylinder from p to q."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    axis = q - p
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return None
    u = axis / length
    # Turn z onto u: pitch about y, then yaw about z.
    pitch = math.acos(max(-1.0, min(1.0, u[2])))
    yaw = math.atan2(u[1], u[0])
    return fmt((p + q) / 2), fmt([0.0, pitch, yaw]), length


def geometry(kind, origin, rpy, shape, color=None):
    material = ""
    if color:
        material = (
            f'\n      <material name="{MATERIALS[color]}">'
            f'<color rgba="{color}"/></material>'
        )
    return (
        f'    <{kind}>\n      <origin xyz="{origin}" rpy="{rpy}"/>\n'
        f"      <geometry>{shape}</geometry>{material}\n    </{kind}>"
    )


def link_xml(i):
    # Centre of mass in link frame i = offset(i) applied to the DH value.
    com = (offset(i) @ np.append(COM[i], 1.0))[:3]
    child = offset(i)[:3, 3]
    tube = cylinder_between([0, 0, 0], child, RADIUS[i])
    length = tube[2] if tube else 2 * RADIUS[i]
    m, r = MASS[i], RADIUS[i]
    axial = 0.5 * m * r * r
    transverse = m * (3 * r * r + length * length) / 12
    parts = [
        f'  <link name="{LINKS[i]}">',
        "    <inertial>",
        f'      <origin xyz="{fmt(com)}" rpy="0 0 0"/>',
        f'      <mass value="{m}"/>',
        f'      <inertia ixx="{transverse:.6g}" ixy="0" ixz="0" '
        f'iyy="{transverse:.6g}" iyz="0" izz="{axial:.6g}"/>',
        "    </inertial>",
    ]
    housing = f'<cylinder radius="{r}" length="{2.2 * r:.4g}"/>'
    for kind in ("visual", "collision"):
        color = JOINT_COLOR if kind == "visual" else None
        parts.append(geometry(kind, "0 0 0", "0 0 0", housing, color))
        if tube:
            shape = f'<cylinder radius="{0.8 * r:.4g}" length="{tube[2]:.6g}"/>'
            color = ARM_COLOR if kind == "visual" else None
            parts.append(geometry(kind, tube[0], tube[1], shape, color))
    parts.append("  </link>")
    return "\n".join(parts)


def joint_xml(i):
    parent = "base_link" if i == 0 else LINKS[i - 1]
    if i == 0:
        xyz, rpy = "0 0 0", f"0 0 {math.pi:.17g}"
    else:
        xyz = fmt([A[i - 1], 0.0, D[i - 1]])
        rpy = fmt([ALPHA[i - 1], 0.0, 0.0])
    return "\n".join(
        [
            f'  <joint name="{JOINTS[i]}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{LINKS[i]}"/>',
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{-POSITION_LIMIT:.17g}" '
            f'upper="{POSITION_LIMIT:.17g}" velocity="{VELOCITY_LIMIT:.17g}" '
            f'effort="{EFFORT[i]}"/>',
            "  </joint>",
            f'  <transmission name="{JOINTS[i]}_transmission">',
            "    <type>transmission_interface/SimpleTransmission</type>",
            f'    <joint name="{JOINTS[i]}"/>',
            f'    <actuator name="{JOINTS[i]}_motor"/>',
            "  </transmission>",
        ]
    )


def urdf() -> str:
    base_shape = '<cylinder radius="0.075" length="0.09"/>'
    parts = [
        '<?xml version="1.0"?>',
        "<!-- Generated by scripts/make_ur5e_model.py from Universal Robots'",
        "     published UR5e DH table, masses and centres of mass. Inertia",
        "     tensors are solid-cylinder approximations (not published).",
        "     Do not edit by hand. -->",
        '<robot name="ur5e">',
        '  <link name="base_link">',
        "    <inertial>",
        '      <origin xyz="0 0 0.03" rpy="0 0 0"/>',
        f'      <mass value="{BASE_MASS}"/>',
        '      <inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" '
        'izz="0.01125"/>',
        "    </inertial>",
        geometry("visual", "0 0 0.045", "0 0 0", base_shape, JOINT_COLOR),
        geometry("collision", "0 0 0.045", "0 0 0", base_shape),
        "  </link>",
        '  <link name="base"/>',
        '  <joint name="base_link-base_fixed_joint" type="fixed">',
        '    <parent link="base_link"/>',
        '    <child link="base"/>',
        f'    <origin xyz="0 0 0" rpy="0 0 {math.pi:.17g}"/>',
        "  </joint>",
    ]
    for i in range(6):
        parts.append(link_xml(i))
        parts.append(joint_xml(i))
    parts += [
        '  <link name="tool0"/>',
        '  <joint name="wrist_3-tool0_fixed_joint" type="fixed">',
        '    <parent link="wrist_3_link"/>',
        '    <child link="tool0"/>',
        f'    <origin xyz="{fmt([A[5], 0.0, D[5]])}" '
        f'rpy="{fmt([ALPHA[5], 0.0, 0.0])}"/>',
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(parts) + "\n"


def main() -> int:
    out = Path(__file__).resolve().parent.parent / "models/ur5e/ur5e.urdf"
    out.write_text(urdf())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
