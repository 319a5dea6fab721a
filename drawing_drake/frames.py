"""Frame arithmetic shared by the station, the planner and the logs.

Monogram notation: ``X_BT`` is the TCP frame T in the robot base B; P is
the paper frame (origin at its lower-left corner, z out of the paper).

The pencil holder turns the pencil by gamma about tool0's y axis: the TCP
frame T has its z axis along the pencil, pointing out of the tip. The robot
draws with tool0's z pointing straight into the paper and turned by an angle
h about the paper normal; the pencil's lean, and so the contact ellipse's
major axis, then points along ``h`` in P.

UR pose vectors are ``[x, y, z, rx, ry, rz]``: a position (m) and a rotation
vector (rad), as a UR controller reports and takes TCP poses.
"""

import math

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix


def X_tool0_tcp(gamma: float, mount_length: float, pencil_length: float):
    """The TCP (sharpened pencil tip) in tool0, for a holder tilting gamma."""
    axis = np.array([math.sin(gamma), 0.0, math.cos(gamma)])
    p = np.array([0.0, 0.0, mount_length]) + pencil_length * axis
    return RigidTransform(RotationMatrix.MakeYRotation(gamma), p)


def R_P_tool0(heading: float) -> RotationMatrix:
    """tool0 pointing into the paper, turned by ``heading`` about P's z."""
    return RotationMatrix.MakeZRotation(heading) @ RotationMatrix.MakeXRotation(
        math.pi
    )


def X_P_tool0_for_tip(p_PT, heading: float, X_tool0_T: RigidTransform):
    """tool0's pose in P putting the tip at ``p_PT``, leaning to ``heading``."""
    R = R_P_tool0(heading)
    p = np.asarray(p_PT, dtype=float) - R.multiply(X_tool0_T.translation())
    return RigidTransform(R, p)


def lean_heading(R_PT: RotationMatrix, fallback: float = 0.0) -> float:
    """Heading (rad, in P) of the pencil's lean: its axis projected on P.

    A pencil whose lean is under 1e-9 rad (gamma = 0) has none; then the
    heading of the TCP's x axis stands in, which is where a tilt would go.
    """
    axis = R_PT.matrix()[:, 2]
    if math.hypot(axis[0], axis[1]) > 1e-9:
        return math.atan2(axis[1], axis[0])
    x_axis = R_PT.matrix()[:, 0]
    if math.hypot(x_axis[0], x_axis[1]) > 1e-9:
        return math.atan2(x_axis[1], x_axis[0])
    return fallback


def to_ur_pose(X: RigidTransform) -> np.ndarray:
    """[x, y, z, rx, ry, rz] of ``X``: position and rotation vector."""
    angle_axis = X.rotation().ToAngleAxis()
    rotation = angle_axis.angle() * angle_axis.axis()
    return np.concatenate([X.translation(), rotation])


def from_ur_pose(pose) -> RigidTransform:
    """The RigidTransform of a UR pose vector."""
    pose = np.asarray(pose, dtype=float)
    angle = float(np.linalg.norm(pose[3:]))
    if angle < 1e-15:
        return RigidTransform(pose[:3])
    rotation = RotationMatrix(AngleAxis(angle, pose[3:] / angle))
    return RigidTransform(rotation, pose[:3])


def rpy_degrees(X: RigidTransform) -> np.ndarray:
    """Roll, pitch, yaw of ``X`` (deg), for messages."""
    return np.degrees(RollPitchYaw(X.rotation()).vector())
