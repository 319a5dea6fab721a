"""``measured.csv``'s columns from the logged TCP pose and wrench."""

import math

import numpy as np

from drawing_drake import frames
from drawing_drake.planning.motion import (
    plan_headings,
)
from drawing_drake.planning.plan import Plan
from drawing_drake.scenario import Scenario


def measured_rows(
    scenario: Scenario, plan: Plan, pose, wrench, lean_offset: float
) -> dict:
    """``measured.csv`` columns from TCP poses and wrenches in B.

    x, y, z: the TCP in P; psi: the plan's psi corrected by how far the
    measured lean turned from the commanded one (the run's: the plan's
    turned by its ``JointTrajectory.lean_offset``, rad);
    force: the wrench's component along P's normal (N, positive when
    pressing).
    """
    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    X_WP = scenario.paper.X_WP.GetDeterministicValue()
    X_PB = X_WP.inverse() @ X_WB
    normal_B = (X_WB.inverse() @ X_WP).rotation().matrix()[:, 2]
    commanded = plan_headings(plan, scenario.tool.gamma) + lean_offset
    xyz = np.zeros((len(plan), 3))
    psi = np.zeros(len(plan))
    for i in range(len(plan)):
        X_PT = X_PB @ frames.from_ur_pose(pose[i])
        xyz[i] = X_PT.translation()
        heading = frames.lean_heading(X_PT.rotation(), commanded[i])
        turn = math.remainder(heading - commanded[i], 2 * math.pi)
        psi[i] = plan.psi[i] + turn
    return {
        "t": plan.t,
        "x": xyz[:, 0],
        "y": xyz[:, 1],
        "z": xyz[:, 2],
        "psi": psi,
        "force": wrench[:, :3] @ normal_B,
    }
