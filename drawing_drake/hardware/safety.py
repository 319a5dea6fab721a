"""Safety on the real robot: a plan is checked before any motion, and the
force is watched during it.

``check_plan`` refuses a plan, before anything is sent, that leaves the
workspace (the sheet grown by a margin, from a little below its surface to
a little above), draws off the sheet, asks the tip or a joint to move
faster than the driver's limits (the approach, touch-down and lift-off
included), or would press harder than the limit. A plan is judged by where
it goes, not by what it says: the tip speed comes from its positions over
t and the force from its penetration by the scenario's force map; its own
force column is judged too, and its restated columns must agree with its
positions and the scenario's model (``planning.plan_check``).
``--dry-run`` is this check alone. ``ForceMonitor`` stops the motion the
first control period the measured force passes the limit: the paper's
rigid mount makes excess force a hard constraint.
"""

import dataclasses as dc

import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.hardware.servo_protocol import low_pass_gain
from drawing_drake.planning import plan_check
from drawing_drake.planning.motion import (
    arm_layout,
    plan_to_joint_trajectory,
)
from drawing_drake.planning.plan import Plan
from drawing_drake.scenario import Scenario, Ur5eRtdeDriver


class SafetyStop(RuntimeError):
    """The run was stopped for safety; ``reason`` says why."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dc.dataclass
class PlanCheck:
    """What ``check_plan`` measured of a plan that passed."""

    duration: float
    max_tip_speed: float
    max_joint_speed: float
    max_force: float
    lowest_z: float
    highest_z: float


def driver_of(scenario: Scenario) -> Ur5eRtdeDriver:
    driver = scenario.driver
    if not isinstance(driver, Ur5eRtdeDriver):
        raise InputError(
            "the hardware station needs driver: !Ur5eRtdeDriver in the "
            f"scenario; it has {type(driver).__name__}."
        )
    return driver


def controller_tcp(scenario: Scenario) -> list[float]:
    """The TCP to set on the controller, a UR pose in tool0: the driver's
    ``tcp_offset``, or the pencil's tip as the holder places it (which the
    station's IK and tip pose always use)."""
    from drawing_drake import frames

    driver = driver_of(scenario)
    if driver.tcp_offset is not None:
        return [float(v) for v in driver.tcp_offset]
    holder = scenario.holder
    X = frames.X_tool0_tcp(
        scenario.tool.gamma, holder.mount_length, holder.pencil_length
    )
    return [float(v) for v in frames.to_ur_pose(X)]


def paper_normal_B(scenario: Scenario) -> np.ndarray:
    """The paper's unit normal in the robot's base frame B, along which
    the force limit applies."""
    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    X_WP = scenario.paper.X_WP.GetDeterministicValue()
    return (X_WB.inverse() @ X_WP).rotation().matrix()[:, 2].copy()


def check_plan(
    plan: Plan, scenario: Scenario, *, check_predictions: bool = True
) -> PlanCheck:
    """Refuse an unsafe ``plan`` (InputError naming the first sample and
    the limit); returns what was measured.

    The tip speed is the positions' finite differences over t, the force
    the scenario's force map (planning_model, surface_map) at the tip's
    penetration (``plan_check.predicted_force``); the plan's force column
    must be >= 0 and within the limit as well. With ``check_predictions``
    (a plan from a file: ``hardware draw``), its restated columns must
    agree with its positions and the scenario's model
    (``plan_check.check_plan_consistent``). The experiments' own plans
    skip that: the calibrations' sweeps and touch-offs state no
    prediction (force 0), since they measure the model.
    """
    driver = driver_of(scenario)
    width, height = scenario.paper.size
    m = driver.workspace_margin
    bounds = {
        "x": (plan.x, -m, width + m),
        "y": (plan.y, -m, height + m),
        "z": (plan.z, -driver.workspace_depth, driver.workspace_height),
    }
    for axis, (values, low, high) in bounds.items():
        outside = np.flatnonzero((values < low) | (values > high))
        if outside.size:
            k = int(outside[0])
            raise InputError(
                f"plan sample {k} (t = {plan.t[k]:.3f} s) leaves the "
                f"workspace: {axis} = {values[k] * 1e3:.2f} mm, outside "
                f"[{low * 1e3:.1f}, {high * 1e3:.1f}] mm in P (the sheet "
                f"and driver.workspace_*); nothing was sent."
            )
    plan_check.check_plan_on_sheet(
        plan, scenario.paper.size, scenario.surface_map
    )
    speed = plan_check.tip_speeds(plan)
    fast = np.flatnonzero(speed > driver.max_tip_speed)
    if fast.size:
        k = int(fast[0])
        raise InputError(
            f"plan samples {k} to {k + 1} (t = {plan.t[k]:.3f} s) move the "
            f"tip at {speed[k] * 1e3:.1f} mm/s (their positions over t), "
            f"over driver.max_tip_speed = {driver.max_tip_speed * 1e3:.1f} "
            "mm/s; nothing was sent."
        )
    model = scenario.planning_model
    force = plan_check.predicted_force(plan, model, scenario.surface_map)
    strong = np.flatnonzero(force > driver.force_limit)
    if strong.size:
        k = int(strong[0])
        raise InputError(
            f"plan sample {k} (t = {plan.t[k]:.3f} s) presses to z = "
            f"{plan.z[k] * 1e3:.3f} mm, {force[k]:.2f} N by the scenario's "
            f"force map (planning_model theta = {model.theta:g} N/m, theta0 "
            f"= {model.theta0:g} N), over driver.force_limit = "
            f"{driver.force_limit:.2f} N; nothing was sent."
        )
    plan_check.check_stated_force(plan, driver.force_limit)
    if check_predictions:
        plan_check.check_plan_consistent(
            plan, scenario.tool, model, scenario.surface_map
        )
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    rates = np.abs(np.diff(trajectory.q, axis=0)) / trajectory.dt
    joint = float(rates.max())
    if joint > driver.max_joint_speed:
        k, i = np.unravel_index(int(np.argmax(rates)), rates.shape)
        raise InputError(
            f"the motion around the plan turns joint {i} at {joint:.2f} "
            f"rad/s at t = {trajectory.t[k]:.3f} s, over "
            f"driver.max_joint_speed = {driver.max_joint_speed:.2f} rad/s; "
            "slow the plan (or lengthen motion.touch_down_time and "
            "lift_off_time); nothing was sent."
        )
    return PlanCheck(
        duration=float(trajectory.t[-1]),
        max_tip_speed=float(speed.max()),
        max_joint_speed=joint,
        max_force=float(force.max()),
        lowest_z=float(plan.z.min()),
        highest_z=float(plan.z.max()),
    )


class ForceMonitor:
    """Stops the run when the measured normal force, low-passed with
    ``time_constant`` (s; 0: each sample) at one sample per ``period``
    (s), exceeds ``limit`` (N); the servo loop's own check is the same."""

    def __init__(self, limit: float, period: float, time_constant=0.0):
        self.limit = limit
        self.time_constant = time_constant
        self._gain = low_pass_gain(time_constant, period)
        self.force = 0.0

    def check(self, force: float, t: float) -> None:
        """Filter one sample; raise SafetyStop past the limit."""
        self.force += self._gain * (force - self.force)
        if self.force > self.limit:
            filtered = (
                f" (low-passed over {self.time_constant:g} s; this sample "
                f"{force:.2f} N)"
                if self.time_constant > 0
                else ""
            )
            raise SafetyStop(
                f"force limit: {self.force:.2f} N at t = {t:.3f} s"
                f"{filtered}, over driver.force_limit = {self.limit:.2f} N"
            )
