"""The closed loop: the StrokeReplanner alone, and a stroke on the station
whose paper stands higher than the planner's map."""

import dataclasses as dc

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial

from drawing_drake import frames
from drawing_drake.errors import InputError
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.motion import arm_layout, plan_to_joint_trajectory
from drawing_drake.planning.ocp import plan_scenario
from drawing_drake.run import draw_stroke
from drawing_drake.run.loop import make_replanner
from drawing_drake.scenario import LoadScenario
from drawing_drake.servo import command_feedforward
from drawing_drake.stroke import line_stroke
from drawing_drake.systems.closed_loop_config import (
    ClosedLoopConfig,
    validate_closed_loop,
)
from drawing_drake.systems.stroke_replanner import StrokeReplanner
from drawing_drake.systems.surface_estimate import (
    SurfaceEstimate,
    corrected_map,
    correction_height,
    correction_sd,
    kalman_step,
)
from tests.helpers import FAST, GAMMA50


@pytest.fixture(scope="module")
def stroke():
    scenario = LoadScenario(filename=GAMMA50, scenario_text=FAST)
    reference = line_stroke(length=0.012, width=0.9e-3)
    return scenario, reference, _plan(reference, scenario)


def _plan(reference, scenario):
    """The closest plan of ``reference`` for ``scenario``."""
    config = dc.replace(scenario.planner, on_unreachable="warn")
    return plan_scenario(
        reference, scenario, config=config, log_unreachable=False
    ).plan


def _pressing(dut, context, scenario, force):
    """Fix the inputs: the tip on the paper at the stroke's start, pressing
    with ``force`` (N) along P's normal."""
    layout = arm_layout(scenario)
    X_BT = layout.X_BP @ RigidTransform([0.05, 0.075, 0.0])
    dut.GetInputPort("tcp_pose_measured").FixValue(
        context, frames.to_ur_pose(X_BT)
    )
    normal_B = layout.X_BP.rotation().matrix()[:, 2]
    wrench = np.concatenate([force * normal_B, np.zeros(3)])
    dut.GetInputPort("tcp_force_measured").FixValue(context, wrench)
    dut.GetInputPort("tip_state_estimated").FixValue(
        context, [scenario.tool.d0, 0.0, 0.0]
    )


def _tip_z_in_P(scenario, q):
    layout = arm_layout(scenario)
    X_BT = RigidTransform(kinematics.forward_kinematics(q)) @ layout.X_tool0_T
    return (layout.X_BP.inverse() @ X_BT).translation()[2]


def test_the_replanner_replans_at_its_samples_and_commands_the_new_plan(
    stroke,
):
    scenario, reference, plan = stroke
    # No feedforward: the command at a sample is that sample's joints.
    scenario = dc.replace(
        scenario, motion=dc.replace(scenario.motion, command_feedforward=0.0)
    )
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    config = ClosedLoopConfig(replan_every=10, horizon=20, settle_time=0.04)
    dut = make_replanner(scenario, plan, reference, trajectory, config)
    assert [dut.get_input_port(i).get_name() for i in range(3)] == [
        "tcp_pose_measured",
        "tcp_force_measured",
        "tip_state_estimated",
    ]
    assert dut.GetOutputPort("position_commanded").size() == 6
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    # Pressing 1 N harder than the plan predicts: the paper reads higher.
    _pressing(dut, context, scenario, float(np.mean(plan.force)) + 1.0)
    before = dut.GetOutputPort("position_commanded").Eval(context)
    np.testing.assert_allclose(before, trajectory.q[0], atol=1e-12)
    end = trajectory.draw_time + (len(plan) - 1) * trajectory.dt
    simulator.AdvanceTo(end)

    # Re-plans at every 10th plan sample past the 5-sample settle time,
    # until the last sample but one.
    samples = [r.sample for r in dut.replans(context)]
    assert samples == list(range(10, len(plan) - 1, 10))
    assert all(
        r.count == min(20, len(plan) - r.sample - 1)
        for r in dut.replans(context)
    )
    # The correction is positive (the paper higher), so the stroke is
    # commanded higher than planned once the first re-plan ramps in.
    assert dut.correction(context)[0] > 0
    commanded = dut.commanded_plan(context)
    np.testing.assert_allclose(commanded.z[:11], plan.z[:11], atol=1e-15)
    assert np.all(commanded.z[20:] > plan.z[20:] + 1e-5)
    # It departs from the open-loop plan at most 5 mm/s, the lean held.
    departure = np.diff(commanded.z - plan.z)
    assert np.max(np.abs(departure)) <= config.z_rate * trajectory.dt + 1e-12
    assert np.max(np.abs(departure)) > 0.5 * config.z_rate * trajectory.dt
    np.testing.assert_array_equal(commanded.psi, plan.psi)
    # The output at a sample is that sample's IK: its tip at the held z.
    i = len(plan) - 1
    context.SetTime(trajectory.t[trajectory.draw_start + i])
    q = dut.GetOutputPort("position_commanded").Eval(context)
    assert _tip_z_in_P(scenario, q) == pytest.approx(commanded.z[i], abs=1e-9)


@pytest.mark.parametrize("confidence", [0.0, 1e3])
def test_the_tip_is_lifted_only_as_far_as_the_estimate_is_sure_of(
    stroke, confidence
):
    # Pressing 1 N harder than planned reads as paper 0.6 mm higher: the
    # loop lifts the tip. Sure of nothing (kappa huge), it never lifts it
    # above the open-loop plan; with kappa = 0 it follows the estimate.
    scenario, reference, plan = stroke
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    config = ClosedLoopConfig(
        replan_every=5, settle_time=0.04, contact_confidence=confidence
    )
    dut = make_replanner(scenario, plan, reference, trajectory, config)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    _pressing(dut, context, scenario, float(np.mean(plan.force)) + 1.0)
    simulator.AdvanceTo(trajectory.draw_time + (len(plan) - 1) * trajectory.dt)
    commanded = dut.commanded_plan(context)
    assert dut.correction(context)[0] > 2e-4
    if confidence:
        assert np.all(commanded.z <= plan.z + 1e-12)
    else:
        assert np.all(commanded.z[20:] > plan.z[20:] + 1e-5)


def test_a_stroke_can_start_from_an_earlier_strokes_estimate(stroke):
    scenario, reference, plan = stroke
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    prior = SurfaceEstimate(
        mean=(1e-4, 2e-3, -1e-3),
        covariance=tuple(map(tuple, np.diag([4e-10, 1e-6, 1e-6]))),
    )
    dut = make_replanner(
        scenario, plan, reference, trajectory, ClosedLoopConfig(prior=prior)
    )
    context = dut.CreateDefaultContext()
    np.testing.assert_array_equal(
        dut.GetOutputPort("surface_correction").Eval(context), prior.mean
    )
    assert dut.estimate(context) == prior


@pytest.mark.slow
def test_closed_loop_learning_carries_the_plane_and_leaves_the_force_map(
    monkeypatch,
):
    # Each stroke after the first starts from the plane the one before
    # estimated (Run.surface_estimate); theta and theta0 are not refitted.
    import drawing_drake.learning.iterate as iterate

    calls = []
    draw = iterate.draw_stroke

    def drawing(*args, closed_loop=None, **kwargs):
        run = draw(*args, closed_loop=closed_loop, **kwargs)
        calls.append((closed_loop, run.surface_estimate))
        return run

    monkeypatch.setattr(iterate, "draw_stroke", drawing)
    scenario = LoadScenario(filename=GAMMA50, scenario_text=FAST)
    records = iterate.learn_iteratively(
        scenario,
        line_stroke(length=0.012, width=0.9e-3),
        2,
        closed_loop=ClosedLoopConfig(),
    )
    (first, estimate), (second, _) = calls
    assert first.prior is None
    assert second.prior == estimate
    assert estimate.mean[0] != 0.0
    assert [r.theta for r in records] == [scenario.planning_model.theta] * 2
    assert records[0].K_d != scenario.planning_model.K_d


def test_without_replans_the_replanner_commands_the_open_loop_joints(stroke):
    # The same commands as the open-loop run's TrajectorySource, a first-
    # order hold of the trajectory: here at every sample and midway.
    scenario, reference, plan = stroke
    layout = arm_layout(scenario)
    trajectory = plan_to_joint_trajectory(plan, layout)
    config = ClosedLoopConfig(replan_every=len(plan), horizon=len(plan) + 1)
    dut = StrokeReplanner(
        reference,
        plan,
        trajectory,
        layout,
        scenario.tool,
        scenario.planning_model,
        scenario.surface_map,
        scenario.planner,
        layout.X_BP,
        feedforward=command_feedforward(scenario),
        config=config,
    )
    context = dut.CreateDefaultContext()
    joints = PiecewisePolynomial.FirstOrderHold(trajectory.t, trajectory.q.T)
    rates = joints.derivative(1)
    feedforward = command_feedforward(scenario)
    for t in np.concatenate([trajectory.t[:-1], trajectory.t[:-1] + 0.004]):
        context.SetTime(float(t))
        expected = (
            joints.value(t).ravel() + feedforward * rates.value(t).ravel()
        )
        np.testing.assert_allclose(
            dut.GetOutputPort("position_commanded").Eval(context),
            expected,
            atol=1e-9,
        )


def test_the_kalman_estimate_recovers_a_plane_from_noisy_heights():
    rng = np.random.default_rng(1)
    truth = np.array([0.2e-3, 0.003, -0.002])
    mean, covariance = np.zeros(3), np.diag([0.5e-3**2, 0.01**2, 0.01**2])
    for _ in range(4000):
        x, y = rng.uniform(-0.03, 0.03, 2)
        height = correction_height(truth, (0.0, 0.0), x, y)
        measured = height + 1e-3 * rng.standard_normal()
        mean, covariance = kalman_step(
            mean, covariance, [1.0, x, y], measured, 1e-3, 0.0
        )
    # Least squares on the same data would be within its SD; so is this.
    assert np.all(np.abs(mean - truth) < 3 * np.sqrt(np.diag(covariance)))
    assert np.sqrt(covariance[0, 0]) < 2e-5


def test_the_corrected_map_adds_the_plane():
    from drawing_drake.planning.surface_map import SurfaceMap

    surface = SurfaceMap(coefficients=[[1e-4], [0.0, 2e-3]], origin=[0.1, 0.1])
    plane = (3e-4, 0.004, -0.001)
    moved = corrected_map(surface, plane, (0.05, 0.07))
    x, y = np.array([0.02, 0.11, 0.18]), np.array([0.03, 0.09, 0.12])
    expected = surface.height(x, y) + (
        3e-4 + 0.004 * (x - 0.05) - 0.001 * (y - 0.07)
    )
    np.testing.assert_allclose(moved.height(x, y), expected, atol=1e-15)


def test_the_corrections_sd_is_that_of_planes_drawn_from_its_covariance():
    rng = np.random.default_rng(3)
    covariance = np.array(
        [[4e-8, 1e-7, -2e-8], [1e-7, 1e-5, 0.0], [-2e-8, 0.0, 4e-6]]
    )
    origin = (0.05, 0.1)
    x, y = np.array([0.05, 0.08, 0.1]), np.array([0.1, 0.1, 0.06])
    planes = rng.multivariate_normal(np.zeros(3), covariance, 200_000)
    heights = np.stack(
        [correction_height(p, origin, x, y) for p in planes[:2000]]
    )
    sampled = np.std(
        planes[:, :1]
        + planes[:, 1:2] * (x - origin[0])
        + planes[:, 2:] * (y - origin[1]),
        axis=0,
    )
    np.testing.assert_allclose(
        heights[0], correction_height(planes[0], origin, x, y)
    )
    np.testing.assert_allclose(
        correction_sd(covariance, origin, x, y), sampled, rtol=0.01
    )


def test_a_bad_closed_loop_setting_is_named():
    with pytest.raises(InputError, match=r"closed_loop.horizon = 3: must be"):
        validate_closed_loop(ClosedLoopConfig(replan_every=5, horizon=3))
    with pytest.raises(InputError, match=r"closed_loop.force_noise = -1"):
        validate_closed_loop(ClosedLoopConfig(force_noise=-1.0))
    with pytest.raises(InputError, match=r"closed_loop.budget = 0"):
        validate_closed_loop(ClosedLoopConfig(budget=0.0))
    validate_closed_loop(ClosedLoopConfig(budget=None))
    bad = SurfaceEstimate(mean=(0.0, 0.0), covariance=((1.0,),))
    with pytest.raises(InputError, match=r"closed_loop.prior = .*3 x 3"):
        validate_closed_loop(ClosedLoopConfig(prior=bad))


@pytest.mark.slow
def test_closing_the_loop_takes_up_a_paper_standing_higher_than_the_map():
    # The world's paper stands 0.25-0.45 mm above the planner's flat map
    # along the line (a steep tilt about x = 0.025): open loop the force
    # overshoots the plan by 0.94 N RMS; closed loop, allowed to depart
    # from the plan at 2 mm/s (the default's 0.5 mm/s takes most of this
    # 0.8 s line to get there), the force error is a quarter of it.
    higher = (
        "world: {effects: {surface_height: {slope: [0.01, 0.0], "
        "origin: [0.025, 0.075]}}}"
    )
    scenario = LoadScenario(filename=GAMMA50, scenario_text=FAST)
    scenario = LoadScenario(scenario_text=higher, defaults=scenario)
    reference = line_stroke(length=0.02, width=0.9e-3)
    plan = _plan(reference, scenario)
    errors = {}
    closed_loop = ClosedLoopConfig(z_rate=2e-3)
    for mode, closed in (("open", None), ("closed", closed_loop)):
        run = draw_stroke(scenario, plan, reference, closed_loop=closed)
        settled = slice(40, None)
        error = run.true_force[settled] - plan.force[settled]
        errors[mode] = float(np.sqrt(np.mean(error**2)))
    assert errors["open"] > 0.3
    assert errors["closed"] < 0.25 * errors["open"]


def test_the_closed_loop_experiment_refuses_another_protocol(tmp_path, capsys):
    from drawing_drake.cli import main

    out = tmp_path / "out"
    argv = ["experiment", "paper", "--closed-loop", "--protocol", "paper"]
    assert main([*argv, "--out", str(out)]) == 2
    assert "--closed-loop with --protocol paper" in capsys.readouterr().err
    assert not out.exists()


def test_the_closed_loop_results_say_whether_the_goal_is_met(tmp_path):
    from drawing_drake.experiments.closed_loop import (
        HEADER,
        write_closed_loop_results,
    )
    from drawing_drake.learning.iterate import IterationRecord

    def records(values, replans=()):
        return [
            IterationRecord(
                iteration=k + 1,
                V=v,
                mae=v / 500,
                theta=-2e3,
                theta0=0.0,
                K_d=1e-3,
                theta_interval=1.0,
                K_d_interval=1e-5,
                replan_times=tuple(replans),
                force_error=0.1,
            )  # fmt: skip
            for k, v in enumerate(values)
        ]

    results = {
        ("open", "50"): records([5e-3, 4e-3, 3e-3]),
        ("closed", "50"): records([2.9e-3, 2.8e-3, 2.7e-3], [0.002, 0.004]),
        ("open", "0"): records([0.09, 0.08, 0.07]),
        ("closed", "0"): records([0.0701, 0.07, 0.07]),
    }
    write_closed_loop_results(
        tmp_path, results, "planning_model: {K_d: 1.0e-3}"
    )
    lines = (tmp_path / "closed_loop.csv").read_text().splitlines()
    assert lines[0] == HEADER
    assert len(lines) == 13
    closed = [line for line in lines if line.startswith("closed,50,1,")]
    assert closed[0].endswith(",2,0.003,0.004")
    summary = (tmp_path / "summary.md").read_text()
    assert "Over the configurations: `planning_model: {K_d: 1.0e-3}`." in (
        summary
    )
    assert "gamma = 50 deg: closed-loop iteration 1 V = 2.90 mm" in summary
    assert "iteration 3 V = 3.00 mm: the goal (at least as good) is met" in (
        summary
    )
    assert "V = 70.10 mm against open-loop iteration 3 V = 70.00 mm: the " in (
        summary
    )
    assert "goal (at least as good) is not met" in summary
    assert (tmp_path / "closed_loop.png").read_bytes()[:4] == b"\x89PNG"
