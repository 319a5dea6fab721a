"""UR5e kinematics from Universal Robots' DH table, in numpy.

``forward_kinematics(q)`` is X_B_tool0, the pose a UR controller reports
for a zero TCP offset; the authored model in models/ur5e matches it (see
tests/test_models.py). ``solve_ik`` finds joints for a tool0 pose by damped
least squares from a seed, which keeps a trajectory on one IK branch.
"""

import math

import numpy as np

from drawing_drake.errors import InputError

#: UR5e standard DH parameters: d, a, alpha (m, m, rad).
DH_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
DH_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: Joint position limits (rad) and speed limits (rad/s), UR5e data sheet.
POSITION_LIMIT = 2 * math.pi
VELOCITY_LIMIT = math.pi

#: Elbow up, wrist down: tool0's z points at the table.
HOME = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0])


_COS_ALPHA = [math.cos(alpha) for alpha in DH_ALPHA]
_SIN_ALPHA = [math.sin(alpha) for alpha in DH_ALPHA]


def _dh(theta, i):
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = _COS_ALPHA[i], _SIN_ALPHA[i]
    a, d = DH_A[i], DH_D[i]
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def frames(q) -> list[np.ndarray]:
    """X_B_Fi, i = 0..6, of the DH frames (4x4), F6 = tool0."""
    out = [np.eye(4)]
    for i in range(6):
        out.append(out[-1] @ _dh(q[i], i))
    return out


def forward_kinematics(q) -> np.ndarray:
    """X_B_tool0 (4x4) for joint positions ``q`` (rad)."""
    return frames(q)[-1]


def jacobian(q) -> np.ndarray:
    """Geometric Jacobian (6x6) of tool0 in B: rows [w; v] (rad/s; m/s)."""
    poses = frames(q)
    tip = poses[-1][:3, 3]
    axes = np.array([X[:3, 2] for X in poses[:6]])
    arms = tip - np.array([X[:3, 3] for X in poses[:6]])
    J = np.empty((6, 6))
    J[:3] = axes.T
    J[3:] = np.cross(axes, arms).T
    return J


def pose_error(X_target, X) -> np.ndarray:
    """[rotation vector; translation] (rad; m) taking X to X_target, in B."""
    R = X_target[:3, :3] @ X[:3, :3].T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        rotation = 0.5 * axis
    elif math.pi - angle < 1e-6:
        # Near pi the skew part vanishes; take the axis from R + I.
        column = np.argmax(np.diag(R))
        v = (R + np.eye(3))[:, column]
        rotation = angle * v / np.linalg.norm(v)
    else:
        rotation = angle * axis / (2 * math.sin(angle))
    return np.concatenate([rotation, X_target[:3, 3] - X[:3, 3]])


def solve_ik(
    X_B_tool0_target,
    q_seed,
    *,
    tolerance: float = 1e-10,
    max_iterations: int = 100,
):
    """Joint positions reaching ``X_B_tool0_target``, from ``q_seed``.

    Damped least squares; the damping grows near singularities. Returns
    ``(q, error)`` with ``error`` the remaining pose error norm (rad and m
    together); the caller decides whether it is reached.
    """
    q = np.array(q_seed, dtype=float)
    damping = 1e-6
    error = pose_error(X_B_tool0_target, forward_kinematics(q))
    norm = float(np.linalg.norm(error))
    for _ in range(max_iterations):
        if norm < tolerance:
            break
        J = jacobian(q)
        step = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), error)
        candidate = q + step
        new_error = pose_error(X_B_tool0_target, forward_kinematics(candidate))
        new_norm = float(np.linalg.norm(new_error))
        if new_norm < norm:
            q, error, norm = candidate, new_error, new_norm
            damping = max(damping / 10, 1e-9)
        else:
            damping *= 10
            if damping > 1e3:
                break
    return q, norm


# Vectorised over N poses, for paths (motion.py); the scalar functions
# above stay the faster for one pose (60 us against 330 us for the
# forward kinematics).


def _dh_many(theta, i) -> np.ndarray:
    """``_dh`` at angles ``theta`` (N,): (N, 4, 4)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = _COS_ALPHA[i], _SIN_ALPHA[i]
    X = np.zeros(np.shape(theta) + (4, 4))
    X[..., 0, :] = np.stack([ct, -st * ca, st * sa, DH_A[i] * ct], -1)
    X[..., 1, :] = np.stack([st, ct * ca, -ct * sa, DH_A[i] * st], -1)
    X[..., 2, 1:] = sa, ca, DH_D[i]
    X[..., 3, 3] = 1.0
    return X


def _frames_many(q) -> list[np.ndarray]:
    """``frames`` for joint positions ``q`` (N, 6): (N, 4, 4) each."""
    q = np.asarray(q, dtype=float)
    out = [np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))]
    for i in range(6):
        out.append(out[-1] @ _dh_many(q[..., i], i))
    return out


def forward_kinematics_many(q) -> np.ndarray:
    """X_B_tool0 (N, 4, 4) for joint positions ``q`` (N, 6) (rad): the
    vectorised ``forward_kinematics``."""
    return _frames_many(q)[-1]


def _jacobian_many(q) -> np.ndarray:
    """``jacobian`` for ``q`` (N, 6): (N, 6, 6)."""
    poses = _frames_many(q)
    tip = poses[-1][..., :3, 3]
    axes = np.stack([X[..., :3, 2] for X in poses[:6]], -1)
    origins = np.stack([X[..., :3, 3] for X in poses[:6]], -1)
    arms = tip[..., None] - origins
    return np.concatenate([axes, np.cross(axes, arms, axis=-2)], -2)


def _pose_error_many(X_target, X) -> np.ndarray:
    """``pose_error`` for (N, 4, 4) poses: (N, 6)."""
    R = X_target[..., :3, :3] @ np.swapaxes(X[..., :3, :3], -1, -2)
    cosine = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cosine)
    axis = np.stack(
        [
            R[..., 2, 1] - R[..., 1, 2],
            R[..., 0, 2] - R[..., 2, 0],
            R[..., 1, 0] - R[..., 0, 1],
        ],
        -1,
    )
    sine = np.sin(angle)
    small = angle < 1e-9
    scale = np.where(small, 0.5, angle / (2 * np.where(small, 1.0, sine)))
    rotation = scale[..., None] * axis
    near_pi = np.pi - angle < 1e-6
    if np.any(near_pi):
        # Near pi the skew part vanishes; take the axis from R + I.
        for index in zip(*np.nonzero(near_pi), strict=True):
            column = np.argmax(np.diagonal(R[index]))
            v = (R[index] + np.eye(3))[:, column]
            rotation[index] = angle[index] * v / np.linalg.norm(v)
    translation = X_target[..., :3, 3] - X[..., :3, 3]
    return np.concatenate([rotation, translation], -1)


def solve_ik_many(
    X_B_tool0_target,
    q_seed,
    *,
    tolerance: float = 1e-10,
    max_iterations: int = 100,
):
    """``solve_ik`` for N poses at once: (N, 4, 4) targets from (N, 6)
    seeds, each solved on its own, the steps vectorised. Returns (q (N, 6),
    error (N,)). One pose costs several times ``solve_ik``'s; 500 cost a
    twentieth of theirs."""
    targets = np.asarray(X_B_tool0_target, dtype=float).reshape(-1, 4, 4)
    q = np.array(q_seed, dtype=float).reshape(-1, 6)
    damping = np.full(len(q), 1e-6)
    error = _pose_error_many(targets, forward_kinematics_many(q))
    norm = np.linalg.norm(error, axis=-1)
    active = norm >= tolerance
    for _ in range(max_iterations):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        J = _jacobian_many(q[rows])
        JJ = J @ np.swapaxes(J, -1, -2) + damping[rows, None, None] * np.eye(6)
        step = np.swapaxes(J, -1, -2) @ np.linalg.solve(
            JJ, error[rows, :, None]
        )
        candidate = q[rows] + step[..., 0]
        new_error = _pose_error_many(
            targets[rows], forward_kinematics_many(candidate)
        )
        new_norm = np.linalg.norm(new_error, axis=-1)
        better = new_norm < norm[rows]
        accepted, refused = rows[better], rows[~better]
        q[accepted] = candidate[better]
        error[accepted], norm[accepted] = new_error[better], new_norm[better]
        damping[accepted] = np.maximum(damping[accepted] / 10, 1e-9)
        damping[refused] *= 10
        active[rows] = (norm[rows] >= tolerance) & (damping[rows] <= 1e3)
    return q, norm


def check_joint_limits(q, where: str) -> None:
    """Raise InputError naming ``where`` if ``q`` is outside the limits."""
    bad = np.flatnonzero(np.abs(q) > POSITION_LIMIT)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{where}: {JOINT_NAMES[i]} = {q[i]:.4f} rad is outside the UR5e "
            f"limit +-{POSITION_LIMIT:.4f} rad."
        )
