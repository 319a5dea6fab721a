"""From a plan to the UR5e's joints: the wrist's start angle leaves room
for the stroke's whole heading range."""

import dataclasses
import math

import numpy as np
import pytest

from drawing_drake.errors import InputError
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.motion import (
    arm_layout,
    joints_along,
    plan_to_joint_trajectory,
    turns_to_fit,
)
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.scenario import LoadScenario, Scenario
from tests.helpers import HARDWARE


def test_turns_to_fit_moves_a_joint_a_whole_turn_only_when_it_must():
    q = np.zeros((3, 6))
    q[:, 5] = [-6.5, -3.0, -1.0]  # past -2 pi: one turn up fits
    q[:, 4] = [1.0, 2.0, 3.0]  # fits as it is
    q[:, 3] = [-7.0, 0.0, 7.0]  # 14 rad: no turn fits
    shift = turns_to_fit(q)
    assert shift[5] == pytest.approx(2 * math.pi)
    assert shift[4] == 0.0 and shift[3] == 0.0
    assert np.all(np.abs(q[:, 5] + shift[5]) <= kinematics.POSITION_LIMIT)


def _circle_plan(turns=1.0, count=943):
    """A circle of radius 30 mm, the tilted pencil leaning along it."""
    t = np.arange(count) * 0.008
    angle = 2 * math.pi * turns * t / t[-1]
    x = 0.10 + 0.03 * np.cos(angle)
    y = 0.075 + 0.03 * np.sin(angle)
    zero = np.zeros(count)
    return plan_from_states(t, x, y, zero - 5e-4, zero + 0.3, *[zero] * 3)


def test_a_full_circle_at_gamma_50_fits_the_wrist():
    # The wrist turns once around with the heading: started where the
    # initial position puts it, it ran past -2 pi at sample 743.
    scenario = Scenario()
    trajectory = plan_to_joint_trajectory(_circle_plan(), arm_layout(scenario))
    wrist = trajectory.q[:, 5]
    assert np.ptp(wrist[trajectory.draw_start :]) > 6.0
    assert np.all(np.abs(trajectory.q) <= kinematics.POSITION_LIMIT)


def test_a_heading_range_no_turn_fits_is_refused_naming_the_sample():
    # Two and a half turns: 5 pi of wrist, more than its 4 pi of travel.
    plan = _circle_plan(turns=2.5, count=2000)
    with pytest.raises(InputError, match=r"plan sample \d+.*wrist_3_joint"):
        plan_to_joint_trajectory(plan, arm_layout(Scenario()))


def test_a_robots_run_returns_to_its_start_clear_of_the_paper():
    # A real arm stays where a run leaves it: the next run starts from
    # robot.initial_position, so this one ends there. A simulated station
    # starts every run afresh.
    simulated = plan_to_joint_trajectory(_circle_plan(), arm_layout(Scenario()))
    assert simulated.return_start == len(simulated.q)
    scenario = LoadScenario(filename=HARDWARE)
    layout = arm_layout(scenario)
    assert layout.return_to_start
    plan = _circle_plan()
    trajectory = plan_to_joint_trajectory(plan, layout)
    assert trajectory.return_start < len(trajectory.q)
    assert trajectory.q[0] == pytest.approx(layout.initial_position)
    assert trajectory.q[-1] == pytest.approx(layout.initial_position)
    X_PB = layout.X_BP.inverse().GetAsMatrix4()
    X_tool0_T = layout.X_tool0_T.GetAsMatrix4()
    heights = [
        (X_PB @ kinematics.forward_kinematics(q) @ X_tool0_T)[2, 3]
        for q in trajectory.q[trajectory.return_start :]
    ]
    hover = scenario.motion.hover_height
    # From the lift-off's end, the hover over the plan's last sample, up.
    assert min(heights) == pytest.approx(plan.z[-1] + hover, abs=1e-6)
    assert heights[-1] > 5 * hover


def test_an_approach_that_would_graze_the_paper_is_refused():
    # The arm starting 2 mm over the sheet: the approach's first samples
    # pass the tip under half the hover height.
    layout = arm_layout(Scenario())
    low = joints_along(layout, [[0.10, 0.075, 0.002]], [0.3], ["low"])[0]
    layout = dataclasses.replace(layout, initial_position=low)
    with pytest.raises(InputError, match=r"the approach passes the tip 2.0 mm"):
        plan_to_joint_trajectory(_circle_plan(), layout)
