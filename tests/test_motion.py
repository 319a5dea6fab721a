"""From a plan to the UR5e's joints: the wrist's start angle leaves room
for the stroke's whole heading range."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drawing_drake.errors import InputError
from drawing_drake.planning import motion
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.motion import (
    arm_layout,
    joints_along,
    lean_offset,
    plan_headings,
    plan_to_joint_trajectory,
    run_headings,
    turns_to_fit,
)
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.scenario import LoadScenario, Scenario
from tests.helpers import GAMMA0, HARDWARE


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


def _sample_by_sample(targets, q_seed):
    q, seed = [], q_seed
    for target in targets:
        seed, error = kinematics.solve_ik(target, seed)
        assert error < motion.IK_TOLERANCE
        q.append(seed)
    return np.array(q)


def test_a_paths_ik_is_the_sample_by_sample_ik(monkeypatch):
    layout = arm_layout(Scenario())
    plan = _circle_plan(turns=0.25, count=100)
    targets = motion.tool0_targets(
        layout, plan.positions(), run_headings(plan, layout)
    )
    expected = _sample_by_sample(targets, layout.initial_position)
    q = motion._solve_path(targets, layout.initial_position, [""] * 100)
    assert np.max(np.abs(q - expected)) < 1e-9
    # A batch answer on another branch (the shoulder a half turn away, the
    # pose still reached) is thrown away for the sample-by-sample one.
    batch = kinematics.solve_ik_many

    def other_branch(targets, seeds):
        q, errors = batch(targets, seeds)
        q[5:, 0] += math.pi
        return q, errors

    monkeypatch.setattr(kinematics, "solve_ik_many", other_branch)
    q = motion._solve_path(targets, layout.initial_position, [""] * 100)
    assert np.max(np.abs(q - expected)) < 1e-9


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


def _line_plan(angle, gamma_psi=0.3, count=200):
    """A 30 mm line through (100, 75) mm in P heading ``angle`` (rad)."""
    t = np.arange(count) * 0.008
    s = np.linspace(-0.015, 0.015, count)
    x, y = 0.10 + s * math.cos(angle), 0.075 + s * math.sin(angle)
    zero = np.zeros(count)
    return plan_from_states(t, x, y, zero - 5e-4, zero + gamma_psi, *[zero] * 3)


def _approach_travel(trajectory):
    hover = trajectory.q[trajectory.touch_down_start]
    return np.abs(hover - trajectory.q[0])


def test_the_tilted_pencil_leans_the_way_nearer_the_start():
    # Two hatch lines drawn opposite ways: the ellipse is the same turned
    # by a half turn, so both runs lean alike and the wrist need not turn
    # half a turn for the second. The line drawn is the same.
    layout = arm_layout(Scenario())
    there, back = _line_plan(0.0), _line_plan(math.pi)
    assert lean_offset(there, layout) == 0.0
    assert lean_offset(back, layout) == pytest.approx(math.pi)
    first = plan_to_joint_trajectory(there, layout)
    second = plan_to_joint_trajectory(back, layout)
    assert second.lean_offset == pytest.approx(math.pi)
    hover_first = first.q[first.touch_down_start]
    hover_second = second.q[second.touch_down_start]
    assert np.max(np.abs(hover_second - hover_first)) < 0.1
    unturned = plan_headings(back, layout.gamma)
    turned = run_headings(back, layout)
    assert np.allclose(np.sin(turned - unturned), 0.0, atol=1e-12)
    # Without the symmetry the second run's approach turns the arm over.
    no_turn = _solve_unturned_hover(back, layout)
    assert (
        np.max(_approach_travel(second))
        < np.max(np.abs(no_turn - layout.initial_position)) - 1.0
    )


def _solve_unturned_hover(plan, layout):
    from drawing_drake.planning import motion

    hover = plan.positions()[0] + [0.0, 0.0, layout.motion.hover_height]
    (target,) = motion.tool0_targets(
        layout, [hover], [plan_headings(plan, layout.gamma)[0]]
    )
    q, error = kinematics.solve_ik(target, layout.initial_position)
    assert error < 1e-8
    return q


def test_the_upright_pencil_keeps_the_wrist_where_it_starts():
    # A round tip has no lean: a line whose nominal heading is a half turn
    # from tool0's yaw at the start is drawn with the start's yaw.
    scenario = LoadScenario(filename=GAMMA0)
    layout = arm_layout(scenario)
    plan = _line_plan(math.pi, gamma_psi=0.0)
    assert abs(lean_offset(plan, layout)) == pytest.approx(math.pi)
    trajectory = plan_to_joint_trajectory(plan, layout)
    X_PB = layout.X_BP.inverse().GetAsMatrix4()
    R_start = (X_PB @ kinematics.forward_kinematics(trajectory.q[0]))[:3, :3]
    hover = trajectory.q[trajectory.touch_down_start]
    R_hover = (X_PB @ kinematics.forward_kinematics(hover))[:3, :3]
    assert np.allclose(R_hover, R_start, atol=1e-6)
    no_turn = _solve_unturned_hover(plan, layout)
    assert (
        np.max(_approach_travel(trajectory))
        < np.max(np.abs(no_turn - layout.initial_position)) - 1.0
    )


def test_measured_psi_reads_the_plans_psi_when_the_run_leans_the_other_way():
    from drawing_drake import frames
    from drawing_drake.run.measured import measured_rows

    scenario = Scenario()
    layout = arm_layout(scenario)
    plan = _line_plan(math.pi)
    trajectory = plan_to_joint_trajectory(plan, layout)
    assert trajectory.lean_offset == pytest.approx(math.pi)
    X_tool0_T = layout.X_tool0_T
    draw = trajectory.q[trajectory.draw_start :][: len(plan)]
    pose = np.array(
        [
            frames.to_ur_pose(
                RigidTransform(kinematics.forward_kinematics(q)) @ X_tool0_T
            )
            for q in draw
        ]
    )
    rows = measured_rows(
        scenario, plan, pose, np.zeros((len(plan), 6)), trajectory.lean_offset
    )
    assert rows["psi"] == pytest.approx(plan.psi, abs=1e-6)
    assert rows["x"] == pytest.approx(plan.x, abs=1e-6)


def test_a_chained_run_returns_home_not_to_its_start():
    # A drawing's path starts where the last ended, over the sheet; home is
    # where the drawing started: the return ends there.
    base = arm_layout(LoadScenario(filename=HARDWARE))
    over = joints_along(base, [[0.05, 0.05, 0.01]], [0.3], ["over"])[0]
    layout = dataclasses.replace(
        base, initial_position=over, home_position=base.initial_position
    )
    assert layout.return_to_start
    trajectory = plan_to_joint_trajectory(_circle_plan(), layout)
    assert trajectory.q[0] == pytest.approx(over)
    assert trajectory.q[-1] == pytest.approx(base.initial_position)
    # Its approach is the short move from there, not from home.
    home_start = plan_to_joint_trajectory(_circle_plan(), base)
    assert trajectory.touch_down_start <= home_start.touch_down_start
    assert np.max(_approach_travel(trajectory)) < np.max(
        _approach_travel(home_start)
    )
