"""The hardware-interface station: the simulated station's ports, safety
before and during motion, and strokes over loopback against the emulator
with ur_rtde's own receiver. Loopback only; no robot."""

import os
import re
import signal
import socket
import subprocess
import sys
import threading

import cv2
import numpy as np
import pytest

from drawing_drake import ports, station
from drawing_drake.canvas import CoverageCanvas
from drawing_drake.cli import main
from drawing_drake.errors import InputError
from drawing_drake.files import MANIFEST
from drawing_drake.hardware.emulator import EmulatorProcess
from drawing_drake.hardware.safety import check_plan
from drawing_drake.measurement.markers import MarkerLayout, detect_homography
from drawing_drake.measurement.photograph import photograph
from drawing_drake.planning.nominal import nominal_plan
from drawing_drake.planning.plan import write_plan
from drawing_drake.run import calibrate_camera, draw_stroke
from drawing_drake.runlog import (
    REQUIRED_FILES,
    read_run,
    write_camera_yaml,
    write_run,
)
from drawing_drake.scenario import LoadScenario
from drawing_drake.stroke import line_stroke
from tests.helpers import HARDWARE, HARDWARE_MOTION, IDEAL_SENSOR, dry_run

pytest.importorskip("rtde_receive")

# Loopback against the emulator on its fixed ports, seconds a test.
pytestmark = [pytest.mark.emulator, pytest.mark.slow]

# The force limit (N) of tests that draw whole strokes against the emulated
# station, which is no real-time controller: when the loaded test machine
# stalls the host or the emulator for tens of ms, the arm is jerked to a
# target far ahead, and the pencil pressed 6 N at the paper stroke's corner
# (once in three CI runs). The limit's own tests keep theirs.
LOADED_FORCE_LIMIT = 20.0


def run_on_hardware(scenario, plan, reference, H, **options):
    """A plan drawn on the robot as ``hardware draw`` draws it."""
    return draw_stroke(
        scenario,
        plan,
        reference,
        H_paper_from_image=H,
        check_predictions=True,
        keep_stopped=True,
        **options,
    )


@pytest.fixture(scope="module")
def blank_sheet(tmp_path_factory):
    """A photograph of the blank sheet as the camera 'device', and its
    calibration."""
    scenario = LoadScenario()
    image = photograph(
        CoverageCanvas([0.0, 0.0, 0.2, 0.15], 2e-5), scenario.camera, seed=0
    )
    path = tmp_path_factory.mktemp("camera") / "sheet.png"
    cv2.imwrite(str(path), image[:, :, ::-1] if image.ndim == 3 else image)
    return path, detect_homography(image, MarkerLayout())


@pytest.fixture(scope="module")
def lens_file(tmp_path_factory):
    """camera.yaml of the emulated station's camera, its lens calibrated
    from simulated board photos as ``camera calibrate --board`` does."""
    H, lens = calibrate_camera(LoadScenario())
    return write_camera_yaml(
        tmp_path_factory.mktemp("lens") / "camera.yaml", H, lens
    )


def _scenario(camera="0", extra=""):
    return LoadScenario(
        filename=HARDWARE,
        scenario_text=HARDWARE_MOTION
        + "\ndriver: !Ur5eRtdeDriver {robot_ip: 127.0.0.1, camera_settle: 0, "
        + f"camera_device: '{camera}'}}\n"
        + extra,
    )


def _plan(scenario, length=0.03, force=1.5):
    reference = line_stroke(length=length, start=(0.08, 0.07), width=0.9e-3)
    plan = nominal_plan(
        reference, scenario.tool, scenario.planning_model, force=force
    )
    return plan, reference


def _dashboard(command: str) -> str:
    with socket.create_connection(("127.0.0.1", 29999), 2.0) as connection:
        stream = connection.makefile("rw")
        stream.readline()
        stream.write(command + "\n")
        stream.flush()
        return stream.readline().strip()


def _ports(system):
    inputs = {
        system.get_input_port(i).get_name(): system.get_input_port(i).size()
        for i in range(system.num_input_ports())
    }
    outputs = {}
    for i in range(system.num_output_ports()):
        port = system.get_output_port(i)
        if not port.get_name().startswith("world."):
            outputs[port.get_name()] = (port.get_data_type(), port.size())
    return inputs, outputs


def test_simulated_and_hardware_stations_export_the_same_ports():
    simulated = station.MakeDrawingStation(LoadScenario())
    hardware = station.MakeDrawingStation(_scenario())
    assert _ports(hardware) == _ports(simulated)
    names = set(_ports(hardware)[0]) | set(_ports(hardware)[1])
    assert names == set(ports.STATION_PORTS)


def test_a_plan_outside_the_workspace_is_refused_before_anything_is_sent():
    scenario = _scenario()
    plan, _ = _plan(scenario)
    moved = type(plan)(
        plan.t,
        plan.x + 0.3,
        *(
            getattr(plan, n)
            for n in (
                "y",
                "z",
                "psi",
                "vx",
                "vy",
                "vz",
                "omega_psi",
                "force",
                "d",
                "width",
            )
        ),
    )
    # No emulator runs: a connection attempt would fail differently.
    with pytest.raises(InputError, match="leaves the workspace: x = "):
        run_on_hardware(scenario, moved, None, None)
    fast = _scenario(extra="")
    fast.driver.max_tip_speed = 0.01
    with pytest.raises(InputError, match="over driver.max_tip_speed"):
        check_plan(plan, fast)


def test_dry_run_checks_and_sends_nothing(tmp_path, capsys):
    scenario = _scenario()
    plan, _ = _plan(scenario)
    write_plan(plan, tmp_path / "plan.csv")
    code = dry_run(
        tmp_path / "plan.csv", tmp_path / "r", "--robot-ip", "127.0.0.1"
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "plan checked" in out and "nothing was sent" in out
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("interface", ["servo_loop", "ur_rtde"])
def test_a_stroke_over_loopback_writes_a_run_log(
    blank_sheet, tmp_path, interface
):
    camera, H = blank_sheet
    scenario = _scenario(camera)
    scenario.driver.command_interface = interface
    plan, reference = _plan(scenario)
    with EmulatorProcess(HARDWARE_MOTION):
        run = run_on_hardware(scenario, plan, reference, H)
    assert run.stopped == ""
    write_run(run.log, tmp_path / "run")
    log = read_run(tmp_path / "run")
    assert log.info.source == "hardware"
    assert len(log.measured["t"]) == len(plan)
    # The emulated arm follows the plan closely, and presses.
    assert np.max(np.abs(log.measured["x"] - plan.x)) < 2e-3
    assert np.median(log.measured["force"]) > 0.5


def test_a_force_past_the_limit_stops_the_run_and_keeps_the_log(
    blank_sheet,
):
    camera, H = blank_sheet
    scenario = _scenario(camera, "")
    scenario.driver.force_limit = 2.5
    # Each sample checked, on a quiet sensor: the stop's timing is tested
    # (the low-pass in test_hardware_systems).
    scenario.driver.force_limit_time_constant = 0.0
    plan, reference = _plan(scenario, length=0.05, force=2.0)
    # A 0.5 mm bump on the emulated paper, two thirds along the stroke.
    table = "{surface_height: {bumps: [{center: [0.115, 0.07], radius: 0.004,"
    table += " height: 0.0005}]}}"
    world = f"\nworld: {{effects: {table}, force_sensor: {IDEAL_SENSOR}}}"
    with EmulatorProcess(HARDWARE_MOTION + world):
        run = run_on_hardware(scenario, plan, reference, H)
        report = _dashboard("drawing-drake stop report 2.5")
    assert run.stopped.startswith("force limit")
    # On the controller's clock: the program stopped within two control
    # periods (2 ms each) of the force passing the limit.
    stop, since = (
        float(v)
        for v in re.search(r"t=([0-9.]+).*t=([0-9.]+)", report).groups()
    )
    assert 0 <= stop - since <= 2 * 0.002 + 1e-9, report
    # The servo loop stopped itself, not waiting for the host.
    assert "servo loop's force limit" in report
    assert run.log is not None and "force limit" in run.log.info.notes
    assert len(run.log.measured["t"]) < len(plan)


def test_an_arm_away_from_the_runs_start_is_refused_before_anything_is_sent(
    blank_sheet,
):
    # The emulated arm rests at the scenario's initial position; the run is
    # planned from one 0.1 rad away on the shoulder.
    camera, H = blank_sheet
    scenario = _scenario(camera)
    start = list(scenario.robot.initial_position)
    start[0] += 0.1
    scenario.robot.initial_position = start
    plan, reference = _plan(scenario)
    with EmulatorProcess(HARDWARE_MOTION):
        with pytest.raises(
            InputError,
            match=r"shoulder_pan_joint -0.1000 rad from the run's start.*"
            r"nothing was sent",
        ):
            run_on_hardware(scenario, plan, reference, H)
        # The program was never sent: the controller runs none.
        assert _dashboard("running") == "Program running: false"


def test_a_killed_controller_stops_the_run_cleanly(blank_sheet):
    camera, H = blank_sheet
    scenario = _scenario(camera)
    plan, reference = _plan(scenario, length=0.06)
    with EmulatorProcess(HARDWARE_MOTION) as emulator:
        threading.Timer(1.5, emulator.kill).start()
        run = run_on_hardware(scenario, plan, reference, H)
    assert "connection" in run.stopped or "program stopped" in run.stopped


_INTERRUPT = (
    "import os, signal, time; time.sleep(1.5); os.kill({pid}, signal.SIGINT)"
)


def test_ctrl_c_during_a_stroke_stops_the_robot(blank_sheet):
    import rtde_receive

    camera, H = blank_sheet
    scenario = _scenario(camera)
    plan, reference = _plan(scenario, length=0.06)
    with EmulatorProcess(HARDWARE_MOTION):
        # SIGINT from another process, as a terminal's Ctrl-C: a timer
        # thread here may not run while ur_rtde holds the interpreter lock,
        # and on a loaded machine it fired only after the stroke.
        interrupter = subprocess.Popen(
            [sys.executable, "-c", _INTERRUPT.format(pid=os.getpid())]
        )
        try:
            run = run_on_hardware(scenario, plan, reference, H)
        finally:
            interrupter.wait()
        assert run.stopped == "interrupted (Ctrl-C)"
        receiver = rtde_receive.RTDEReceiveInterface("127.0.0.1")
        try:
            assert receiver.getRuntimeState() == 1  # STOPPED
        finally:
            receiver.disconnect()


def test_ctrl_c_while_the_arm_stops_still_stops_the_run(
    blank_sheet, monkeypatch
):
    from drawing_drake.hardware.driver import RtdeSession

    camera, H = blank_sheet
    scenario = _scenario(camera)
    plan, reference = _plan(scenario, length=0.01)
    stop = RtdeSession.stop

    def stop_with_ctrl_c(session):
        signal.raise_signal(signal.SIGINT)
        stop(session)

    monkeypatch.setattr(RtdeSession, "stop", stop_with_ctrl_c)
    with EmulatorProcess(HARDWARE_MOTION):
        run = run_on_hardware(scenario, plan, reference, H)
    assert run.stopped == "interrupted (Ctrl-C)"
    # Every sample was reached; the log keeps them.
    assert len(run.log.measured["t"]) == len(plan)


def test_force_calibration_runs_on_the_hardware_scenario(blank_sheet, tmp_path):
    from drawing_drake.learning.calibration import calibrate_force

    camera, _ = blank_sheet
    scenario = _scenario(camera)
    with EmulatorProcess(HARDWARE_MOTION + "\nworld: {theta: -2400.0}"):
        # One place's sweep presses over the whole force range the fit
        # needs; a second would only repeat it (and take 10 s more).
        fit = calibrate_force(
            scenario, tmp_path / "force", places=[(0.10, 0.075)]
        )
    # The emulated paper's stiffness, learned through RTDE.
    assert fit["theta"] == pytest.approx(-2400.0, rel=0.05)
    runs = sorted((tmp_path / "force" / "runs").iterdir())
    assert read_run(runs[0]).info.source == "hardware"
    with pytest.raises(InputError, match="one robot"):
        calibrate_force(scenario, tmp_path / "again", jobs=2)


def test_a_protective_stop_stops_the_run(blank_sheet):
    camera, H = blank_sheet
    scenario = _scenario(camera)
    plan, reference = _plan(scenario, length=0.05, force=2.0)
    # This controller protective-stops at 1 N, below what the plan presses.
    with EmulatorProcess(HARDWARE_MOTION, protective_stop_force=1.0):
        run = run_on_hardware(scenario, plan, reference, H)
    assert run.stopped == "the controller is in a protective stop"


def test_the_paper_experiment_runs_one_gamma_on_the_hardware_scenario(
    tmp_path, capsys, lens_file
):
    camera = tmp_path / "camera.png"
    # The emulator writes its photograph 1-2 s after the program stops on
    # a loaded machine; a lab waits for its camera the same way.
    driver = (
        "driver: !Ur5eRtdeDriver {robot_ip: 127.0.0.1, camera_settle: 3.0, "
        f"force_limit: {LOADED_FORCE_LIMIT}, camera_device: '{camera}', "
        f"camera_lens: '{lens_file}'}}"
    )
    # The emulated station's arm lags servoJ's 0.1 s, cancelled as a lab
    # that measured it would (docs/hardware.md). On a loaded machine a
    # stalled host or emulator jerks the arm at the corner: the force limit
    # is the emulator tests' own, not the 6 N a lab's pencil wants.
    motion = HARDWARE_MOTION[:-1] + ", command_feedforward: 0.1}"
    command = ["experiment", "paper", "--scenario", HARDWARE]
    command += ["--scenario-text", motion + "\n" + driver]
    with pytest.raises(InputError, match="one pencil holder at a time"):
        from drawing_drake.experiments.paper import run_paper_experiment

        run_paper_experiment(
            tmp_path / "both",
            scenario_file=HARDWARE,
            scenario_text=HARDWARE_MOTION + "\n" + driver,
        )
    with EmulatorProcess(HARDWARE_MOTION, arm="station", camera_file=camera):
        code = main(
            [*command, "--gamma", "50", "--iterations", "1"]
            + ["--out", str(tmp_path / "paper")]
        )
    assert code == 0, capsys.readouterr().err
    lines = (tmp_path / "paper" / "errors.csv").read_text().splitlines()
    assert len(lines) == 2 and lines[1].startswith("improved,50,1,")
    summary = (tmp_path / "paper" / "summary.md").read_text()
    assert "gamma = 50 deg only" in summary and "--gamma 0" in summary
    # The paper's stroke end to end over loopback: planned, drawn through
    # the hardware diagram against the emulator with the simulated station
    # behind it, photographed and measured, logged as a simulated run is.
    directory = tmp_path / "paper" / "runs" / "gamma50" / "iteration_01"
    run = read_run(directory)
    assert run.info.source == "hardware"
    widths = np.asarray(run.widths["width"])
    # 99 % measured on an idle machine; 93 % in one loaded suite run, whose
    # emulated arm touched down 25 samples late (the emulator keeps real
    # time, the diagram did not).
    assert np.count_nonzero(np.isfinite(widths)) > 0.9 * len(widths)
    # Iteration 1's estimates, as in simulation: widths within 0.1 mm.
    error = np.nanmean(np.abs(widths - run.reference.width))
    assert error < 0.1e-3
    assert {p.name for p in directory.iterdir()} >= {MANIFEST, *REQUIRED_FILES}


def test_the_run_zeroes_the_wrist_sensor_above_the_paper(blank_sheet):
    # The emulated sensor reads 3 N too much along B's z; the host's
    # zero_ftsensor() at the hover removes it from the stroke's force.
    camera, H = blank_sheet
    biased = (
        HARDWARE_MOTION + "\nworld: {force_sensor: {bias: [0, 0, 3, 0, 0, 0]}}"
    )
    scenario = _scenario(camera)
    scenario.motion.zero_force_sensor = True
    plan, reference = _plan(scenario, length=0.02)
    with EmulatorProcess(biased):
        run = run_on_hardware(scenario, plan, reference, H)
    assert run.stopped == ""
    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    X_WP = scenario.paper.X_WP.GetDeterministicValue()
    normal_B = (X_WB.inverse() @ X_WP).rotation().matrix()[:, 2]
    # Unzeroed, the stroke would read the bias along the paper's normal.
    assert abs(3.0 * normal_B[2]) > 2.0
    # Zeroed, it reads the planned 1.5 N as the unbiased runs do.
    assert float(np.median(run.log.measured["force"])) == pytest.approx(
        1.5, abs=0.5
    )


def test_a_closed_loop_stroke_over_loopback_replans_and_logs_what_it_sent(
    blank_sheet,
):
    # The same run diagram as in simulation: the StrokeReplanner commands
    # the hardware station's joints from its measured pose and wrench.
    from drawing_drake.systems.stroke_replanner import ClosedLoopConfig

    camera, H = blank_sheet
    scenario = _scenario(camera)
    plan, reference = _plan(scenario, length=0.02)
    config = ClosedLoopConfig(replan_every=10, horizon=20)
    with EmulatorProcess(HARDWARE_MOTION):
        run = run_on_hardware(scenario, plan, reference, H, closed_loop=config)
    assert run.stopped == ""
    settle = config.settle_time / plan.dt
    expected = [i for i in range(10, len(plan) - 1, 10) if i > settle]
    assert [r.sample for r in run.replans] == expected
    # The log's plan is what was sent: the re-planned z, not the nominal.
    assert np.max(np.abs(run.log.plan.z - plan.z)) > 1e-6
    assert np.max(np.abs(run.log.measured["x"] - plan.x)) < 2e-3
    assert np.median(run.log.measured["force"]) > 0.5
