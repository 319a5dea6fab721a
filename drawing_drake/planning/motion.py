"""From a Cartesian plan to a UR5e joint trajectory: approach, draw, lift.

Each plan sample's tip pose (x, y, z in the paper frame P, the pencil's lean
turned by the plan's psi about the paper normal) becomes a tool0 pose, and
joints come from IK on the branch of the sample before, so the arm stays on
one IK branch. The run first moves in joint space to hover above the first
sample (in ``motion.approach_time``, or as much longer as the joint speed
limits need), descends straight onto it, draws, and lifts straight off. Every
sample is checked against the UR5e's joint position and speed limits; the
first that fails is named. The lean may be turned by the tip's symmetry (a
half turn of the tilted pencil, any turn of a round one) where that saves
joint travel (``lean_offset``).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.math import RigidTransform

from drawing_drake import frames
from drawing_drake.errors import InputError
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.plan import Plan

#: IK must reach a pose to this (rad and m together).
IK_TOLERANCE = 1e-8
#: A path's IK solves every IK_STRIDE-th sample in turn, the rest at once
#: (``_solve_path``); a joint step over BRANCH_STEP (rad) between samples
#: would be another IK branch.
IK_STRIDE = 8
BRANCH_STEP = 0.5
#: Fraction of the joint speed limit a trajectory may use.
SPEED_MARGIN = 0.9
#: Plan samples the lean's symmetry is judged on (``lean_offset``).
SYMMETRY_SAMPLES = 8
#: The joint travel (rad) the symmetry must save to be used.
SYMMETRY_SAVING = 1e-3


@dc.dataclass(frozen=True)
class JointTrajectory:
    """Joint positions sampled every ``dt`` from t = 0.

    Attributes:
      t: times (s).
      q: (N, 6) joint positions (rad).
      draw_start: index of the plan's first sample.
      draw_count: how many plan samples follow it.
      touch_down_start: index of the touch-down's first sample, at the
        hover above the plan's first sample; the arm is above the paper
        until it (0 when unknown).
      return_start: index of the return to the start's first sample, the
        first after the lift-off; ``len(q)`` when the run does not return.
      lean_offset: the turn (rad) added to the plan's lean headings
        (``lean_offset``): what the run commands is ``run_headings``.
    """

    t: np.ndarray
    q: np.ndarray
    draw_start: int
    draw_count: int
    touch_down_start: int = 0
    return_start: int | None = None
    lean_offset: float = 0.0

    def __post_init__(self):
        if self.return_start is None:
            object.__setattr__(self, "return_start", len(self.q))

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def touch_down_time(self) -> float:
        """Time (s) at which the touch-down starts from the hover."""
        return float(self.t[self.touch_down_start])

    @property
    def draw_time(self) -> float:
        """Time (s) at which the plan's first sample is commanded."""
        return float(self.t[self.draw_start])


@dc.dataclass(frozen=True)
class ArmLayout:
    """What a joint trajectory needs to know of the station.

    Attributes:
      X_BP: the paper frame P in the robot's base B.
      X_tool0_T: the TCP (the pencil's tip) in tool0.
      gamma: the pencil's tilt from the paper normal (rad).
      initial_position: the arm's joints when the run starts (rad).
      motion: the approach around the plan: ``approach_time``,
        ``touch_down_time``, ``lift_off_time`` (s) and ``hover_height``
        (m), as a scenario's ``motion`` holds them.
      return_to_start: end the run back at ``home_position`` (a real arm,
        which the next run finds where this one left it; a simulated
        station starts every run afresh).
      home_position: where a run returns to; None: ``initial_position``.
        A drawing's paths start where the last one ended, home where the
        drawing started.
      joint_speed: the joint speed (rad/s) the approach and the return may
        reach (the driver's ``max_joint_speed``): each takes as long as
        that needs, at least ``motion.approach_time`` and
        ``motion.lift_off_time``.
      lean_symmetry: let a run turn the lean by the tip's symmetry where
        that saves joint travel (``lean_offset``); off for a tool that is
        not symmetric about the paper normal.
    """

    X_BP: RigidTransform
    X_tool0_T: RigidTransform
    gamma: float
    initial_position: np.ndarray
    motion: object
    return_to_start: bool = False
    joint_speed: float = kinematics.VELOCITY_LIMIT
    lean_symmetry: bool = True
    home_position: np.ndarray | None = None

    @property
    def home(self) -> np.ndarray:
        """``home_position``, or the start without one (rad)."""
        if self.home_position is None:
            return self.initial_position
        return self.home_position


def arm_layout(scenario) -> ArmLayout:
    """A scenario's ``ArmLayout``: its robot, paper, holder, tool and
    motion; a ``!Ur5eRtdeDriver`` scenario's run returns home unless
    ``motion.return_to_start`` says otherwise."""
    from drawing_drake.scenario import Ur5eRtdeDriver

    hardware = isinstance(scenario.driver, Ur5eRtdeDriver)
    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    X_WP = scenario.paper.X_WP.GetDeterministicValue()
    holder = scenario.holder
    return ArmLayout(
        X_BP=X_WB.inverse() @ X_WP,
        X_tool0_T=frames.X_tool0_tcp(
            scenario.tool.gamma, holder.mount_length, holder.pencil_length
        ),
        gamma=scenario.tool.gamma,
        initial_position=np.asarray(
            scenario.robot.initial_position, dtype=float
        ),
        motion=scenario.motion,
        return_to_start=(
            hardware
            if scenario.motion.return_to_start is None
            else bool(scenario.motion.return_to_start)
        ),
        home_position=(
            None
            if scenario.robot.home_position is None
            else np.asarray(scenario.robot.home_position, dtype=float)
        ),
        joint_speed=(
            scenario.driver.max_joint_speed
            if hardware
            else kinematics.VELOCITY_LIMIT
        ),
    )


def tool0_targets(layout: ArmLayout, points, headings) -> list[np.ndarray]:
    """X_B_tool0 (4x4) putting the tip at each P point, leaning to heading."""
    return [
        (
            layout.X_BP @ frames.X_P_tool0_for_tip(p, h, layout.X_tool0_T)
        ).GetAsMatrix4()
        for p, h in zip(points, headings, strict=True)
    ]


def plan_headings(plan: Plan, gamma: float) -> np.ndarray:
    """The pencil's lean heading per sample; constant at gamma = 0.

    A round tip (gamma = 0) has no orientation, so its psi is ignored and
    the wrist holds still rather than turn for nothing.
    """
    headings = plan.headings()
    if gamma == 0:
        return np.full(len(plan), headings[0])
    return headings


def lean_offset(plan: Plan, layout: ArmLayout) -> float:
    """The turn (rad) a run adds to the plan's lean headings, using the
    tip's symmetry where it saves joint travel.

    The tilted pencil's contact ellipse is the same turned by a half turn,
    and a round tip (gamma = 0) the same turned by any angle: a run may
    lean the other way (or, upright, keep the wrist where it starts) and
    draw the same line. Of 0, and a half turn (tilted) or the turn that
    keeps tool0's yaw at ``initial_position``'s (upright), the one whose
    largest joint move from ``initial_position`` to the hover (and back
    from the lift-off, when the run returns) is shortest, judged on the
    hover and ``SYMMETRY_SAMPLES`` plan samples; 0 unless another saves
    more than ``SYMMETRY_SAVING``; 0 without ``layout.lean_symmetry``.
    """
    if not layout.lean_symmetry:
        return 0.0
    headings = plan_headings(plan, layout.gamma)
    if layout.gamma == 0:
        other = _turn_keeping_yaw(layout, headings[0])
    else:
        other = math.pi
    travel = [_start_travel(plan, layout, headings + c) for c in (0.0, other)]
    return other if travel[1] < travel[0] - SYMMETRY_SAVING else 0.0


def run_headings(plan: Plan, layout: ArmLayout) -> np.ndarray:
    """The lean heading per plan sample (rad, in P) a run commands: the
    plan's turned by ``lean_offset``."""
    return plan_headings(plan, layout.gamma) + lean_offset(plan, layout)


def _turn_keeping_yaw(layout: ArmLayout, heading: float) -> float:
    """The turn from ``heading`` to tool0's yaw in P at the start."""
    R_P_tool0 = (
        layout.X_BP.inverse().GetAsMatrix4()
        @ kinematics.forward_kinematics(layout.initial_position)
    )[:3, :3]
    yaw = math.atan2(R_P_tool0[1, 0], R_P_tool0[0, 0])
    return math.remainder(yaw - heading, 2 * math.pi)


def _start_travel(plan: Plan, layout: ArmLayout, headings) -> float:
    """The largest joint move (rad) from the start to the hover, plus the
    one back from the plan's end when the run returns, on a coarse IK of
    the run leaning to ``headings``; inf where it is beyond the arm."""
    keep = np.unique(np.linspace(0, len(plan) - 1, SYMMETRY_SAMPLES, dtype=int))
    points = plan.positions()
    hover = points[0] + np.array([0.0, 0.0, layout.motion.hover_height])
    targets = tool0_targets(
        layout,
        np.vstack([[hover], points[keep]]),
        np.concatenate([[headings[0]], headings[keep]]),
    )
    start = layout.initial_position
    try:
        q = _solve_path(targets, start, [""] * len(targets))
    except InputError:
        return math.inf
    q = q + turns_to_fit(q)
    if np.any(np.abs(q) > kinematics.POSITION_LIMIT):
        return math.inf
    travel = float(np.max(np.abs(q[0] - start)))
    if layout.return_to_start:
        travel += float(np.max(np.abs(q[-1] - layout.home)))
    return travel


def _solve_path(targets, q_seed, labels):
    """IK along ``targets`` from ``q_seed``; ``labels[k]`` names sample k.

    Every ``IK_STRIDE``-th sample is solved in turn from the last, the
    samples between at once from the one before them; where one misses its
    pose or moves a joint over ``BRANCH_STEP`` from its neighbour, the rest
    of the path is solved sample by sample, each from the one before, which
    is what the whole path would be otherwise (ten times slower).
    """
    targets = np.asarray(targets, dtype=float).reshape(-1, 4, 4)
    n = len(targets)
    q, error = np.empty((n, 6)), np.empty(n)
    seed = np.asarray(q_seed, dtype=float)
    for k in range(0, n, IK_STRIDE):
        q[k], error[k] = kinematics.solve_ik(targets[k], seed)
        seed = q[k]
    between = np.flatnonzero(np.arange(n) % IK_STRIDE)
    if between.size:
        anchors = between - between % IK_STRIDE
        q[between], error[between] = kinematics.solve_ik_many(
            targets[between], q[anchors]
        )
    step = np.max(np.abs(np.diff(q, axis=0)), axis=1, initial=0.0)
    failed = (error > IK_TOLERANCE) | (np.r_[0.0, step] > BRANCH_STEP)
    first = int(np.argmax(failed)) if failed.any() else n
    for k in range(first, n):
        seed = q[k - 1] if k else np.asarray(q_seed, dtype=float)
        q[k], error[k] = kinematics.solve_ik(targets[k], seed)
        if error[k] > IK_TOLERANCE:
            break
    unreached = np.flatnonzero(error > IK_TOLERANCE)
    if unreached.size:
        k = unreached[0]
        raise InputError(
            f"{labels[k]} is unreachable for the UR5e (IK error "
            f"{error[k]:.3g}); move the stroke or the paper (paper.X_WP)."
        )
    return q


def turns_to_fit(q) -> np.ndarray:
    """Per joint, the whole turns (2 pi k, smallest |k| first) that bring
    the joint's range over ``q`` (N, 6) inside the UR5e's limits; 0 where
    none does or none is needed. A joint turned a whole turn reaches the
    same pose, so a wrist that would run past its limit along a stroke
    starts a turn away instead."""
    limit = kinematics.POSITION_LIMIT
    shift = np.zeros(q.shape[1])
    for j in range(q.shape[1]):
        low, high = float(np.min(q[:, j])), float(np.max(q[:, j]))
        for k in (0, -1, 1, -2, 2):
            turn = 2 * math.pi * k
            if low + turn >= -limit and high + turn <= limit:
                shift[j] = turn
                break
    return shift


def joints_along(layout: ArmLayout, points, headings, labels) -> np.ndarray:
    """Joint positions (N, 6, rad) putting the tip at ``points`` (N, 3 in
    P, m) leaning to ``headings`` (rad), by IK from the layout's initial
    position, each joint then shifted by ``turns_to_fit``, as a run
    starts its wrist. Not checked against the limits: where ``|q|`` still
    exceeds ``POSITION_LIMIT`` the path is beyond the arm.

    Raises:
      InputError: naming the first unreachable point (``labels[k]``).
    """
    targets = tool0_targets(layout, points, headings)
    q = _solve_path(targets, layout.initial_position, labels)
    return q + turns_to_fit(q)


def _labels(what, points, times):
    return [
        f"{what} (t = {t:.3f} s, tip at ({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}, "
        f"{p[2] * 1e3:.1f}) mm in P)"
        for p, t in zip(points, times, strict=True)
    ]


def quintic_blend(s):
    """The rest-to-rest quintic from 0 to 1 over s in [0, 1]."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _smooth_joint_move(q0, q1, count: int) -> np.ndarray:
    """``count`` samples from q0 to q1 on a quintic (rest to rest) profile."""
    blend = quintic_blend(np.linspace(0.0, 1.0, count))
    return q0[None, :] + blend[:, None] * (q1 - q0)[None, :]


def plan_to_joint_trajectory(plan: Plan, layout: ArmLayout) -> JointTrajectory:
    """The whole run's joint trajectory for ``plan`` (``layout``: see
    ``arm_layout``).

    Raises:
      InputError: naming the first sample that is unreachable, outside the
        joint limits, or needs the joints faster than the UR5e allows.
    """
    dt = plan.dt
    motion = layout.motion
    offset = lean_offset(plan, layout)
    headings = plan_headings(plan, layout.gamma) + offset
    points = plan.positions()
    hover = np.array([0.0, 0.0, motion.hover_height])
    approach = max(2, int(math.ceil(motion.approach_time / dt)))
    down = max(2, int(math.ceil(motion.touch_down_time / dt)))
    up = max(2, int(math.ceil(motion.lift_off_time / dt)))

    q_start = layout.initial_position
    (X_hover,) = tool0_targets(layout, [points[0] + hover], [headings[0]])
    hover_label = _labels(
        f"hovering {motion.hover_height * 1e3:.0f} mm above plan sample 0",
        [points[0] + hover],
        [plan.t[0]],
    )
    q_hover = _solve_path([X_hover], q_start, hover_label)[0]

    s = np.linspace(0.0, 1.0, down + 1)[:-1]
    descent = [points[0] + hover * (1 - v) for v in s]
    X_down = tool0_targets(layout, descent, [headings[0]] * down)
    times = np.arange(down) * dt
    down_labels = _labels("touch-down", descent, times - times[-1] - dt)
    q_down = _solve_path(X_down, q_hover, down_labels)

    X_draw = tool0_targets(layout, points, headings)
    labels = [
        label.replace("plan", f"plan sample {k}", 1)
        for k, label in enumerate(_labels("plan", points, plan.t))
    ]
    q_draw = _solve_path(X_draw, q_down[-1], labels)

    s = np.linspace(0.0, 1.0, up + 1)[1:]
    ascent = [points[-1] + hover * v for v in s]
    X_up = tool0_targets(layout, ascent, [headings[-1]] * up)
    times = plan.t[-1] + np.arange(1, up + 1) * dt
    up_labels = _labels("lift-off", ascent, times)
    q_up = _solve_path(X_up, q_draw[-1], up_labels)

    # The wrist's start angle: whole turns so that the stroke's range of
    # every joint fits its limits.
    shift = turns_to_fit(np.vstack([[q_hover], q_down, q_draw, q_up]))
    q_hover = q_hover + shift
    q_down, q_draw, q_up = q_down + shift, q_draw + shift, q_up + shift
    for q_part, part_labels in (
        ([q_hover], hover_label),
        (q_down, down_labels),
        (q_draw, labels),
        (q_up, up_labels),
    ):
        for q_k, label in zip(q_part, part_labels, strict=True):
            kinematics.check_joint_limits(q_k, label)

    q_approach = _joint_move(
        q_start, q_hover, approach, dt, speed=layout.joint_speed
    )[:-1]
    _check_clear_of_paper(q_approach, layout, "the approach")
    parts = [q_approach, q_down, q_draw, q_up]
    if layout.return_to_start:
        q_back = _joint_move(
            q_up[-1], layout.home, up, dt, speed=layout.joint_speed
        )[1:]
        _check_clear_of_paper(q_back, layout, "the return to the start")
        parts.append(q_back)
    q = np.vstack(parts)
    trajectory = JointTrajectory(
        t=np.arange(len(q)) * dt,
        q=q,
        draw_start=len(q_approach) + down,
        draw_count=len(plan),
        touch_down_start=len(q_approach),
        return_start=len(q_approach) + down + len(plan) + up,
        lean_offset=offset,
    )
    _check_speed(trajectory, plan)
    return trajectory


def _joint_move(
    q0, q1, steps: int, dt: float, speed=kinematics.VELOCITY_LIMIT
) -> np.ndarray:
    """A quintic joint move from q0 to q1 over at least ``steps`` periods,
    with both ends: stretched until its peak speed (1.875 times its mean)
    stays within 95 % of ``speed`` (rad/s) and of the UR5e's margin."""
    limit = 0.95 * min(SPEED_MARGIN * kinematics.VELOCITY_LIMIT, speed)
    needed = 1.875 * float(np.max(np.abs(q1 - q0))) / limit
    steps = max(steps, int(math.ceil(needed / dt)))
    return _smooth_joint_move(q0, q1, steps + 1)


def _check_clear_of_paper(q, layout: ArmLayout, what: str) -> None:
    """Raise unless the tip stays at least half the hover height over the
    paper's plane along the joint move ``q`` (N, 6)."""
    X_PB = layout.X_BP.inverse().GetAsMatrix4()
    X_tool0_T = layout.X_tool0_T.GetAsMatrix4()
    clearance = 0.5 * layout.motion.hover_height
    z = (X_PB @ kinematics.forward_kinematics_many(q) @ X_tool0_T)[:, 2, 3]
    for k in np.flatnonzero(z < clearance)[:1]:
        raise InputError(
            f"{what} passes the tip {z[k] * 1e3:.1f} mm over the paper "
            f"(sample {k} of {len(q)}), under half of "
            f"motion.hover_height ({clearance * 1e3:.1f} mm); move "
            "robot.initial_position higher over the sheet."
        )


def _check_speed(trajectory: JointTrajectory, plan: Plan) -> None:
    speed = np.abs(np.diff(trajectory.q, axis=0)) / trajectory.dt
    limit = SPEED_MARGIN * kinematics.VELOCITY_LIMIT
    rows, joints = np.nonzero(speed > limit)
    if rows.size == 0:
        return
    k, j = int(rows[0]), int(joints[0])
    where = f"at t = {trajectory.t[k + 1]:.3f} s of the run"
    start = trajectory.draw_start
    if start <= k + 1 < start + trajectory.draw_count:
        i = k + 1 - start
        where = f"at plan sample {i} (t = {plan.t[i]:.3f} s)"
    raise InputError(
        f"the motion needs {kinematics.JOINT_NAMES[j]} at "
        f"{speed[k, j]:.3f} rad/s {where}, over the UR5e's "
        f"{limit:.3f} rad/s ({SPEED_MARGIN:.0%} of its limit); slow the "
        "stroke or turn psi more gently."
    )
