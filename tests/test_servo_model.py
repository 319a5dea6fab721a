"""The simulated servo's figures on the station, against closed forms: the
command latency, the tracking bandwidth's first-order rise, the tip
stiffness under a press; the servoJ preset; the default's ideal servo."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drawing_drake import ports, servo
from drawing_drake.planning import motion
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.scenario import LoadScenario, dump_scenario
from drawing_drake.station import (
    COMMAND_LATENCY,
    COMMAND_LOW_PASS,
    MakeDrawingStation,
    start_arm_at,
)
from tests.helpers import SCENARIOS

STEP = 0.002
PRESET = SCENARIOS / "arms" / "ur5e_servoj.yaml"
#: The ideal servo of arms/ideal.yaml, as scenario text.
IDEAL_ARM = (SCENARIOS / "arms" / "ideal.yaml").read_text()
#: The joint stepped, and by how much (rad): wrist 3 turns the pencil about
#: its own axis, far from the paper.
JOINT, STEP_SIZE = 5, 0.01


def _station(text=""):
    scenario = LoadScenario(scenario_text=text)
    return scenario, MakeDrawingStation(scenario)


def _hold(station, scenario, q_start, q_command, seconds):
    """Joint positions (rad) after the plant's update at each t_n = n STEP
    up to ``seconds``, the arm at rest at ``q_start`` and commanded
    ``q_command`` from t = 0. (The update at t_n reads the command of t_n;
    the simulator has made it once it reaches t_n+1.)"""
    context = station.CreateDefaultContext()
    start_arm_at(station, context, q_start)
    station.GetInputPort(ports.POSITION_COMMANDED).FixValue(context, q_command)
    simulator = Simulator(station, context)
    simulator.Initialize()
    out = []
    for n in range(int(round(seconds / STEP)) + 1):
        simulator.AdvanceTo((n + 1) * STEP)
        out.append(
            station.GetOutputPort(ports.POSITION_MEASURED).Eval(context).copy()
        )
    return np.array(out), context


def _step_response(text="", seconds=0.06):
    """The stepped joint's response as a fraction of the step, each joint's
    positions less the start, from t = 0 every plant step."""
    scenario, station = _station(text)
    q0 = np.asarray(scenario.robot.initial_position, dtype=float)
    q1 = q0.copy()
    q1[JOINT] += STEP_SIZE
    q, _ = _hold(station, scenario, q0, q1, seconds)
    return (q[:, JOINT] - q0[JOINT]) / STEP_SIZE, q - q0


def test_the_default_driver_is_servojs_and_ideal_yaml_the_ideal_servo():
    default = LoadScenario().driver
    preset = LoadScenario(filename=PRESET).driver
    figures = ("latency", "bandwidth", "tip_stiffness", "kp", "kd")
    for name in figures:
        assert getattr(default, name) == getattr(preset, name), name
    assert MakeDrawingStation(LoadScenario()).HasSubsystemNamed(
        COMMAND_LOW_PASS
    )
    scenario, station = _station(IDEAL_ARM)
    driver = scenario.driver
    assert (driver.latency, driver.bandwidth, driver.tip_stiffness) == (
        0.0,
        None,
        None,
    )
    assert not station.HasSubsystemNamed(COMMAND_LATENCY)
    assert not station.HasSubsystemNamed(COMMAND_LOW_PASS)
    kp, kd = servo.servo_gains(scenario)
    np.testing.assert_array_equal(kp, driver.kp)
    np.testing.assert_array_equal(kd, driver.kd)


@pytest.mark.parametrize("latency, steps", [(0.002, 1), (0.0109, 5)])
def test_latency_shifts_the_response_by_whole_steps(latency, steps):
    ideal, _ = _step_response(IDEAL_ARM)
    late, moved = _step_response(
        f"driver: !Ur5eSimDriver {{latency: {latency}, bandwidth: null, "
        "tip_stiffness: null}"
    )
    # Nothing moves before the command arrives: the arm holds its start
    # (the servo's buffer starts there, not at zero).
    assert np.all(moved[:steps] == 0.0)
    # Then the response is the ideal servo's, ``steps`` plant steps late.
    np.testing.assert_allclose(late[steps:], ideal[:-steps], atol=1e-12)


def test_the_worlds_tracking_lag_adds_to_the_drivers_figures():
    together, _ = _step_response(
        "driver: !Ur5eSimDriver {latency: 0.006, tip_stiffness: 4.0e4, "
        "bandwidth: null}\n"
        "world: {effects: {tracking_lag: {latency: 0.004, gain_scale: 0.5}}}"
    )
    alone, _ = _step_response(
        "driver: !Ur5eSimDriver {latency: 0.010, bandwidth: null}"
    )
    # 6 ms + 4 ms: the first movement at 10 ms, as a 10 ms driver's.
    for response in (together, alone):
        assert np.all(response[:5] == 0.0) and response[5] > 0.01
    # The effect's gain_scale halves the stiffness the driver's figure set.
    scenario = LoadScenario(
        scenario_text="driver: !Ur5eSimDriver {tip_stiffness: 4.0e4}\n"
        "world: {effects: {tracking_lag: {gain_scale: 0.5}}}"
    )
    kp, kd = servo.servo_gains(scenario)
    assert servo.tip_stiffness(kp, scenario) == pytest.approx(2.0e4)
    # kd by the square root of the scale, as the effect always did.
    np.testing.assert_allclose(
        kd / np.asarray(scenario.driver.kd),
        np.sqrt(kp / np.asarray(scenario.driver.kp)),
    )


def test_bandwidth_rises_as_a_first_order_lag_after_the_latency():
    bandwidth, latency = 5.0, 0.01
    tau = 1 / (2 * math.pi * bandwidth)
    response, moved = _step_response(
        f"driver: !Ur5eSimDriver {{latency: {latency}, bandwidth: "
        f"{bandwidth}}}",
        seconds=0.2,
    )
    t = np.arange(len(response)) * STEP
    assert np.all(response[t <= latency + 1e-9] == 0.0)
    # 63 % at latency + tau, to a plant step.
    t63 = t[np.argmax(response >= 1 - math.exp(-1))]
    assert t63 == pytest.approx(latency + tau, abs=STEP)
    # The plant's desired joint is the continuous filter's
    # 1 - exp(-(t - latency) / tau); the joint's PD follows it with a lag
    # of its own, which is all the difference: 5 % of the step at first,
    # under 1 % once the PD's time constant kd / kp = 10 ms has passed
    # 1.5 times.
    expected = 1 - np.exp(-np.clip(t - latency, 0.0, None) / tau)
    error = np.abs(response - expected)
    assert np.max(error) < 0.06
    assert np.max(error[t >= latency + 0.015]) < 0.01
    assert response.max() < 1.0 + 1e-6
    # The other joints barely stir (the arm's inertia couples them).
    others = np.delete(moved, JOINT, axis=1)
    assert np.max(np.abs(others)) < 1e-3 * STEP_SIZE


def _press(text, depth=1.0e-3, seconds=0.2):
    """The arm at rest with the tip ``depth`` (m) into the middle of the
    sheet, commanded to stay; returns, once it has settled (0.1 s), the
    tip's actual penetration (m), the force (N) and the scenario."""
    scenario, station = _station(text)
    layout = motion.arm_layout(scenario)
    width, height = scenario.paper.size
    pressed = np.array([width / 2, height / 2, -depth])
    (target,) = motion.tool0_targets(layout, [pressed], [0.0])
    q, error = kinematics.solve_ik(target, servo.drawing_pose(scenario))
    assert error < 1e-9
    _, context = _hold(station, scenario, q, q, seconds)
    tip = station.GetOutputPort(ports.WORLD_TIP_POSITION).Eval(context)
    force = station.GetOutputPort(ports.WORLD_CONTACT_FORCE).Eval(context)[0]
    return -tip[2], force, scenario


@pytest.mark.parametrize(
    "text",
    ["", "driver: !Ur5eSimDriver {tip_stiffness: 2.0e4}"],
    ids=["default gains", "tip stiffness 20 kN/m"],
)
def test_tip_stiffness_matches_a_press_on_the_paper(text):
    depth = 1.0e-3
    penetration, force, scenario = _press(text, depth)
    # The paper pushes by its law, F = -theta penetration.
    assert force == pytest.approx(-scenario.world.theta * penetration, 1e-3)
    # The arm gave way by the rest of the commanded depth: F / k_tip.
    measured = force / (depth - penetration)
    kp, _ = servo.servo_gains(scenario)
    figure = servo.tip_stiffness(kp, scenario)
    if scenario.driver.tip_stiffness is not None:
        assert figure == pytest.approx(scenario.driver.tip_stiffness)
    # Linear at the drawing pose; the press moves the arm 1 mm from it.
    assert measured == pytest.approx(figure, rel=0.02)
    # And the series law: the force a stiff paper and this arm give.
    k_paper = -scenario.world.theta
    series = depth / (1 / k_paper + 1 / figure)
    assert force == pytest.approx(series, rel=0.02)


def test_the_servoj_preset_loads_with_its_figures():
    scenario = LoadScenario(filename=PRESET)
    driver = scenario.driver
    assert driver.latency == 0.004
    # A first-order lag of servoJ's lookahead_time, 0.1 s.
    assert 1 / (2 * math.pi * driver.bandwidth) == pytest.approx(0.1, 1e-6)
    assert driver.tip_stiffness == 5.0e4
    # The joint gains stay the default's, scaled to the tip stiffness.
    assert driver.kp == LoadScenario().driver.kp
    kp, _ = servo.servo_gains(scenario)
    assert servo.tip_stiffness(kp, scenario) == pytest.approx(5.0e4)
    assert servo.driver_figures(scenario) == {
        "latency": 0.004,
        "bandwidth": driver.bandwidth,
        "tip_stiffness": 5.0e4,
    }
    # Over another scenario it changes the driver and nothing else.
    gamma50 = SCENARIOS / "paper_gamma50.yaml"
    over = LoadScenario(filename=gamma50, scenario_text=PRESET.read_text())
    assert over.driver == driver
    assert over.tool == LoadScenario(filename=gamma50).tool
    again = LoadScenario(scenario_text=dump_scenario(over))
    assert dump_scenario(again) == dump_scenario(over)
    # Every figure it sets says where it comes from, in the comment above.
    lines = PRESET.read_text().splitlines()
    for k, line in enumerate(lines):
        if line.startswith("  ") and not line.lstrip().startswith("#"):
            assert lines[k - 1].lstrip().startswith("#"), line


@pytest.mark.parametrize(
    "text, field",
    [
        ("driver: !Ur5eSimDriver {latency: -0.001}", "driver.latency"),
        ("driver: !Ur5eSimDriver {bandwidth: 0.0}", "driver.bandwidth"),
        (
            "driver: !Ur5eSimDriver {tip_stiffness: -1.0}",
            "driver.tip_stiffness",
        ),
    ],
)
def test_out_of_range_figures_are_named(text, field):
    from drawing_drake.errors import InputError

    with pytest.raises(InputError, match=field.replace(".", r"\.")):
        LoadScenario(scenario_text=text)


def test_the_command_feedforward_of_each_driver():
    preset = LoadScenario(filename=PRESET)
    # servoJ's low-pass: 1 / (2 pi 1.59 Hz) = 0.1 s, its lookahead_time.
    assert servo.command_lag(preset.driver) == pytest.approx(0.1, rel=1e-6)
    assert servo.command_feedforward(preset) == servo.command_lag(preset.driver)
    ideal = LoadScenario(filename=SCENARIOS / "arms" / "ideal.yaml")
    assert servo.command_lag(ideal.driver) == 0.0
    hardware = LoadScenario(filename=SCENARIOS / "ur5e_hardware.yaml")
    assert servo.command_lag(hardware.driver) is None
    assert servo.command_feedforward(hardware) == 0.0
    stated = LoadScenario(
        filename=PRESET, scenario_text="motion: {command_feedforward: 0.05}"
    )
    assert servo.command_feedforward(stated) == 0.05


@pytest.mark.slow
def test_the_feedforward_cancels_servojs_lag():
    """servoJ's 0.1 s ramp lag draws a line 2.5 mm behind its plan at 25
    mm/s; commanding q + 0.1 s dq/dt leaves only the 4 ms latency and the
    joints' own servo (about 0.15 mm)."""
    from drawing_drake.planning.nominal import nominal_plan
    from drawing_drake.run import draw_stroke
    from drawing_drake.stroke import line_stroke

    reference = line_stroke(length=0.03, start=(0.08, 0.07), width=1.0e-3)
    errors = {}
    for feedforward in ("null", "0.0"):
        scenario = LoadScenario(
            filename=PRESET,
            scenario_text=f"motion: {{command_feedforward: {feedforward}}}",
        )
        plan = nominal_plan(reference, scenario.tool, scenario.planning_model)
        run = draw_stroke(scenario, plan, reference)
        measured = run.log.measured
        along = np.hypot(measured["x"] - plan.x, measured["y"] - plan.y)
        errors[feedforward] = float(np.median(along))
        # The run log records the feedforward the run used.
        assert run.log.info.motion.command_feedforward == pytest.approx(
            0.0 if feedforward == "0.0" else 0.1, rel=1e-6
        )
    assert errors["0.0"] == pytest.approx(2.5e-3, rel=0.1)
    assert errors["null"] < 0.25e-3


def test_a_run_starts_its_arm_at_rest_where_it_is_placed():
    # The run's start: the world's noise drawn, then the arm placed. The
    # other way round SetRandomContext set the servo's latency and
    # low-pass back to zero joints and flung the arm about for 0.5 s.
    import types

    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drawing_drake.run.loop import _start_simulation

    scenario, station = _station(PRESET.read_text())
    q = np.asarray(scenario.robot.initial_position, float) + 0.2
    builder = DiagramBuilder()
    builder.AddSystem(station)
    source = builder.AddSystem(ConstantVectorSource(q))
    builder.Connect(
        source.get_output_port(), station.GetInputPort(ports.POSITION_COMMANDED)
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    run = types.SimpleNamespace(station=station, diagram=diagram)
    _start_simulation(run, context, types.SimpleNamespace(q=[q]), seed=3)
    simulator.AdvanceTo(0.1)
    measured = station.GetOutputPort(ports.POSITION_MEASURED).Eval(
        station.GetMyContextFromRoot(context)
    )
    np.testing.assert_allclose(measured, q, atol=1e-3)
