"""The loopback UR controller, met by ur_rtde's own clients and by the
project's servo protocol; loopback only, no robot."""

import math
import socket
import struct
import time

import numpy as np
import pytest

from drawing_drake.hardware import rtde_protocol as rtde
from drawing_drake.hardware import servo_protocol as servo
from drawing_drake.hardware.emulator import (
    EmulatedArm,
    EmulatorProcess,
    dashboard,
    urscript,
)
from drawing_drake.hardware.emulator.registers import Registers
from drawing_drake.hardware.emulator.rtde_server import output_values
from drawing_drake.hardware.rtde_client import RtdeWriter, send_script
from drawing_drake.scenario import HOME, LoadScenario

rtde_receive = pytest.importorskip("rtde_receive")
dashboard_client = pytest.importorskip("dashboard_client")

# Loopback against the emulator on its fixed ports, seconds a test.
pytestmark = [pytest.mark.emulator, pytest.mark.slow]


@pytest.fixture(scope="module")
def controller():
    with EmulatorProcess() as emulator:
        yield emulator


def _receiver():
    return rtde_receive.RTDEReceiveInterface("127.0.0.1")


def test_variable_types_and_packages():
    assert rtde.variable_type("actual_q") == "VECTOR6D"
    assert rtde.variable_type("input_double_register_5") == "DOUBLE"
    assert rtde.variable_type("output_int_register_63") == "INT32"
    assert rtde.variable_type("output_int_register_64") is None
    assert rtde.variable_type("tabel_tilt") is None
    types = ["DOUBLE", "VECTOR6D", "INT32"]
    values = [1.5, [1, 2, 3, 4, 5, 6], -3]
    layout = rtde.recipe_struct(types)
    flat = layout.unpack(layout.pack(*rtde.flatten(values, types)))
    assert rtde.unflatten(flat, types) == [1.5, [1, 2, 3, 4, 5, 6], -3]
    assert rtde.package(rtde.CONTROL_PACKAGE_START) == b"\x00\x03S"


def test_ur_rtde_reads_the_emulated_arm(controller):
    receiver = _receiver()
    try:
        assert receiver.isConnected()
        np.testing.assert_allclose(receiver.getActualQ(), HOME, atol=1e-12)
        assert receiver.getRobotMode() == 7  # RUNNING
        assert receiver.getSafetyMode() == 1  # NORMAL
        start = receiver.getTimestamp()
        time.sleep(0.5)
        # The controller's clock ticks with its loop: never ahead of the
        # wall clock, and behind it only when the host stalls the emulator
        # (0.38 s of 0.5 under four busy processes on two cores).
        assert 0.25 <= receiver.getTimestamp() - start <= 0.6
        pose = receiver.getActualTCPPose()
        assert len(pose) == 6 and all(math.isfinite(v) for v in pose)
    finally:
        receiver.disconnect()


def test_ur_rtde_dashboard_client(controller):
    dashboard = dashboard_client.DashboardClient("127.0.0.1")
    dashboard.connect()
    try:
        assert dashboard.isInRemoteControl()
        assert "RUNNING" in dashboard.robotmode()
        assert dashboard.polyscopeVersion().startswith("5.")
    finally:
        dashboard.disconnect()


def test_unknown_variables_are_refused(controller):
    with socket.create_connection(("127.0.0.1", 30004), 2.0) as connection:
        request = struct.pack(">d", 500.0) + b"actual_q,tabel_tilt"
        connection.sendall(
            rtde.package(rtde.CONTROL_PACKAGE_SETUP_OUTPUTS, request)
        )
        kind, reply = rtde.read_package(connection)
    assert kind == rtde.CONTROL_PACKAGE_SETUP_OUTPUTS
    assert reply[0] == 0
    assert reply[1:].decode() == "VECTOR6D,NOT_FOUND"


def _servo_script(watchdog=0.1):
    return servo.servo_loop_script(
        period=0.002,
        lookahead_time=0.1,
        gain=300,
        watchdog=watchdog,
        force_limit=50.0,
        normal_B=(0.0, 0.0, 1.0),
    )


def _wait(condition, seconds, what):
    end = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < end, what
        time.sleep(0.01)


def test_the_servo_protocol_moves_the_arm_and_the_watchdog_stops_it(
    controller,
):
    receiver = _receiver()
    try:
        target = np.array(HOME) + [0.05, -0.03, 0.02, 0.0, 0.01, 0.0]
        writer = RtdeWriter("127.0.0.1")
        send_script("127.0.0.1", _servo_script())
        writer.set(servo.SERVO, target)
        writer.start(500.0)
        _wait(
            lambda: np.allclose(receiver.getActualQ(), target, atol=1e-6),
            3.0,
            "the arm reaches the target",
        )
        assert receiver.getRuntimeState() == 2  # PLAYING
        # A dead host: the heartbeat stops, and so does the program.
        writer._stop.set()
        writer._thread.join()
        _wait(
            lambda: receiver.getRuntimeState() == 1,
            1.0,
            "the watchdog stops the program",
        )
        held = receiver.getActualQ()
        writer.set(servo.SERVO, np.array(HOME))
        writer.send()
        time.sleep(0.1)
        np.testing.assert_allclose(receiver.getActualQ(), held, atol=1e-9)
        writer.close()
    finally:
        receiver.disconnect()


def test_ur_rtde_control_interface_drives_the_emulated_arm(controller):
    rtde_control = pytest.importorskip("rtde_control")
    control = rtde_control.RTDEControlInterface("127.0.0.1")
    receiver = _receiver()
    try:
        assert control.isConnected() and control.isProgramRunning()
        target = list(np.array(HOME) + [0.04, -0.02, 0.03, 0.0, 0.01, 0.0])
        for _ in range(400):
            start = control.initPeriod()
            control.servoJ(target, 0.0, 0.0, 0.002, 0.1, 300)
            control.waitPeriod(start)
        np.testing.assert_allclose(receiver.getActualQ(), target, atol=1e-6)
        control.servoStop()
        # moveJ returns when the arm is there.
        control.moveJ(list(HOME), 1.0, 1.0)
        np.testing.assert_allclose(receiver.getActualQ(), HOME, atol=1e-4)
        # The controller's RTDE watchdog: a silent host stops the script.
        control.setWatchdog(20.0)
        _wait(
            lambda: receiver.getRuntimeState() == 1,
            1.0,
            "the watchdog ends the script",
        )
    finally:
        control.disconnect()
        receiver.disconnect()


def test_ur_rtde_stop_script_ends_the_program(controller):
    rtde_control = pytest.importorskip("rtde_control")
    control = rtde_control.RTDEControlInterface("127.0.0.1")
    receiver = _receiver()
    try:
        assert receiver.getRuntimeState() == 2
        control.stopScript()
        _wait(lambda: receiver.getRuntimeState() == 1, 1.0, "the script ends")
    finally:
        control.disconnect()
        receiver.disconnect()


def test_the_servo_loop_script_carries_its_settings():
    text = servo.servo_loop_script(
        period=0.002,
        lookahead_time=0.1,
        gain=300,
        watchdog=0.25,
        force_limit=4.5,
        normal_B=(0.0, -0.6, 0.8),
        force_time_constant=0.02,
    )
    assert servo.script_settings(text) == {
        "watchdog": 0.25,
        "force_limit": 4.5,
        "force_gain": pytest.approx(1 - math.exp(-0.1), rel=1e-12),
        "normal": [0.0, -0.6, 0.8],
    }
    assert servo.script_settings("def other():\nend") == {
        "watchdog": None,
        "force_limit": None,
        "force_gain": 1.0,
        "normal": None,
    }


# --- The emulator's parts alone: no sockets, no threads ---

OFFSET = np.array([0.01, -0.02, 0.0, 0.005, 0.0, 0.0])


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


@pytest.fixture
def arm(scenario):
    # At HOME the tip is off the paper: no force.
    return EmulatedArm(scenario, servo_lag=0.01)


def test_the_arm_servos_with_its_lag_only_while_a_program_runs(arm):
    arm.set_target(np.add(HOME, OFFSET))
    arm.step(0.002)
    np.testing.assert_array_equal(arm.state().q, HOME)
    arm.start_program()
    np.testing.assert_array_equal(arm.state().target, HOME)
    arm.set_target(np.add(HOME, OFFSET))
    for _ in range(5):
        arm.step(0.002)
    # A first-order lag under the velocity limit: the error shrinks by
    # 1 - dt / lag = 0.8 a step.
    state = arm.state()
    expected = np.add(HOME, OFFSET * (1 - 0.8**5))
    np.testing.assert_allclose(state.q, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(state.qd, OFFSET * 0.8**4 / 0.01, atol=1e-9)
    assert state.time == pytest.approx(0.012)
    arm.stop("a test stop")
    arm.set_target(HOME)
    arm.step(0.002)
    np.testing.assert_array_equal(arm.state().q, state.q)
    assert not arm.running
    arm.stop("a second stop")
    assert arm.stop_report(1.0) == (
        "stop at t=0.0120 s (a test stop); force under 1.0 N"
    )


def test_a_force_past_the_limit_protective_stops_the_arm(scenario):
    # The limit is below the 0 N at HOME.
    arm = EmulatedArm(scenario, protective_stop_force=-1.0)
    arm.start_program()
    arm.step(0.002)
    assert not arm.running
    values = output_values(arm.state(poses=True))
    assert values["safety_mode"] == 3  # PROTECTIVE_STOP
    assert values["safety_status_bits"] == 0b100
    assert values["runtime_state"] == 1  # STOPPED
    assert values["robot_status_bits"] == 0b1  # Powered, no program.
    assert "(protective stop: force limit)" in arm.stop_report(1.0)
    arm.unlock_protective_stop()
    assert arm.state().safety_mode == 1


def test_the_rtde_outputs_of_a_running_arm(arm):
    arm.start_program()
    values = output_values(arm.state(poses=True))
    assert values["actual_q"] == list(HOME)
    assert values["robot_mode"] == 7  # RUNNING
    assert values["runtime_state"] == 2  # PLAYING
    assert values["robot_status_bits"] == 0b11
    assert values["safety_status_bits"] == 0b1
    assert values["actual_TCP_pose"] == values["target_TCP_pose"]
    # Off the paper, before any tare: the sensor's bias alone.
    bias = arm.scenario.world.force_sensor.bias
    assert any(bias) and values["actual_TCP_force"] == list(bias)


def _servo_text(watchdog=0.1, force_limit=50.0):
    return servo.servo_loop_script(
        period=0.002,
        lookahead_time=0.1,
        gain=300,
        watchdog=watchdog,
        force_limit=force_limit,
        normal_B=(0.0, 0.0, 1.0),
    )


def _servo_inputs(command, beat, target=HOME):
    return {
        servo.COMMAND: command,
        servo.HEARTBEAT: beat,
        **dict(zip(servo.TARGET, target, strict=True)),
    }


def test_the_servo_loop_follows_the_host_until_its_watchdog(arm):
    registers = Registers()
    registers.set_input(servo.COMMAND, servo.SERVO)
    program = urscript.program_for(_servo_text(), arm, registers)
    assert isinstance(program, urscript.ServoLoop)
    program.start()
    assert arm.running
    assert registers.inputs()[servo.COMMAND] == servo.HOLD
    target = np.add(HOME, OFFSET)
    program.step(0.03, _servo_inputs(servo.HOLD, 1, target))
    np.testing.assert_array_equal(arm.state().target, HOME)
    program.step(0.03, _servo_inputs(servo.SERVO, 2, target))
    np.testing.assert_array_equal(arm.state().target, target)
    # The heartbeat stays at 2: 0.09 s of silence is within the 0.1 s
    # watchdog, 0.12 s is not.
    for _ in range(3):
        program.step(0.03, _servo_inputs(servo.SERVO, 2, target))
    assert arm.running
    program.step(0.03, _servo_inputs(servo.SERVO, 2, target))
    assert not arm.running
    assert "(watchdog: the host went silent)" in arm.stop_report(1.0)


def test_the_servo_loop_stops_for_the_host_and_for_its_force_limit(arm):
    registers = Registers()
    program = urscript.program_for(_servo_text(), arm, registers)
    program.start()
    program.step(0.002, _servo_inputs(servo.STOP, 1))
    assert not arm.running
    assert "(stopped by the host)" in arm.stop_report(1.0)
    # 0 N along the normal passes a limit of -1 N, not one of 50 N.
    program.start()
    program.step(0.002, _servo_inputs(servo.HOLD, 2))
    assert arm.running
    program = urscript.program_for(
        _servo_text(force_limit=-1.0), arm, registers
    )
    program.start()
    program.step(0.002, _servo_inputs(servo.HOLD, 3))
    assert not arm.running
    assert "(stopped by the servo loop's force limit)" in arm.stop_report(1)


def test_ur_rtde_control_script_commands_over_the_registers(arm):
    registers = Registers()
    now = [100.0]
    script = "# RTDE Control Script\ndef rtde_control():\nend"
    assert isinstance(
        urscript.program_for(script, arm, registers),
        urscript.UrRtdeControlScript,
    )
    assert urscript.program_for("def other():\nend", arm, registers) is None
    program = urscript.UrRtdeControlScript(arm, registers, lambda: now[0])
    registers.write_outputs({"output_int_register_5": 9})
    program.start()
    assert registers.values() == {"output_int_register_0": 1}

    def step(command, q=HOME):
        doubles = {f"input_double_register_{i}": v for i, v in enumerate(q)}
        program.step(0.002, {"input_int_register_0": command, **doubles})
        return registers.values()["output_int_register_0"]

    target = np.add(HOME, OFFSET)
    assert step(11, target) == 1  # servoJ: ready for the next.
    np.testing.assert_array_equal(arm.state().target, target)
    arm.step(0.01)  # dt = servo_lag: there in one step.
    np.testing.assert_allclose(arm.state().q, target, rtol=0, atol=1e-15)
    assert step(0) == 1
    assert step(1, HOME) == 1  # moveJ: not done while the arm is away.
    np.testing.assert_array_equal(arm.state().target, HOME)
    assert step(1, HOME) == 1
    arm.step(0.01)
    assert step(1, HOME) == 2
    assert step(0) == 1
    arm.set_target(target)
    assert step(16) == 2  # servoStop: the arm holds.
    np.testing.assert_array_equal(arm.state().target, arm.state().q)
    assert step(0) == 1
    # setWatchdog(20 Hz): 0.05 s of silence ends the script.
    assert step(35, [20.0, 0, 0, 0, 0, 0]) == 2
    registers.write_inputs({"input_int_register_0": 0}, now=100.0)
    now[0] = 100.04
    assert step(0) == 1 and arm.running
    now[0] = 100.06
    step(0)
    assert not arm.running
    assert "(RTDE watchdog: the host went silent)" in arm.stop_report(1)
    program = urscript.UrRtdeControlScript(arm, registers)
    program.start()
    step(255)
    assert not arm.running
    assert "(stopScript from ur_rtde)" in arm.stop_report(1)


def test_the_dashboard_reports_and_stops_the_arm(arm):
    assert dashboard.reply("programState", arm) == "STOPPED drawing_drake_servo"
    arm.start_program()
    assert dashboard.reply("programState", arm) == "PLAYING drawing_drake_servo"
    assert dashboard.reply("running", arm) == "Program running: true"
    assert dashboard.reply("safetymode", arm) == "Safetymode: NORMAL"
    assert dashboard.reply("stop", arm) == "Stopped"
    assert not arm.running
    assert dashboard.reply("drawing-drake stop report 2", arm) == (
        "stop at t=0.0000 s (stopped from the dashboard); force under 2.0 N"
    )
    assert dashboard.reply("tabel tilt", arm) == (
        "could not understand: 'tabel tilt'"
    )


def test_the_servo_loop_zeroes_the_sensor_when_the_tare_count_changes():
    # A sensor reading 3 N along the normal (and 0.2 N m) with nothing
    # touching: the bias a tare removes.
    bias = [0.0, 0.0, 3.0, 0.2, 0.0, 0.0]
    scenario = LoadScenario(
        scenario_text=f"{{world: {{force_sensor: {{bias: {bias}}}}}}}"
    )
    arm = EmulatedArm(scenario)
    registers = Registers()
    program = urscript.program_for(_servo_text(), arm, registers)
    program.start()
    program.step(0.002, {**_servo_inputs(servo.HOLD, 1), servo.ZERO_FT: 0})
    np.testing.assert_allclose(arm.state().wrench, bias)
    program.step(0.002, {**_servo_inputs(servo.HOLD, 2), servo.ZERO_FT: 1})
    np.testing.assert_allclose(arm.state().wrench, 0.0, atol=1e-12)
    # The tare stays: the same count zeroes nothing more.
    program.step(0.002, {**_servo_inputs(servo.HOLD, 3), servo.ZERO_FT: 1})
    np.testing.assert_allclose(arm.state().wrench, 0.0, atol=1e-12)
    # The script the controller runs calls zero_ftsensor() on a change.
    text = _servo_text()
    assert "zero_ftsensor()" in text
    assert "zero = read_input_integer_register(2)" in text


def test_ur_rtde_zero_ft_sensor_zeroes_the_emulated_sensor():
    scenario = LoadScenario(
        scenario_text="{world: {force_sensor: {bias: [1, 2, 3, 0, 0, 0]}}}"
    )
    arm = EmulatedArm(scenario)
    registers = Registers()
    script = "# RTDE Control Script\ndef rtde_control():\nend"
    program = urscript.program_for(script, arm, registers)
    program.start()
    np.testing.assert_allclose(arm.state().wrench, [1, 2, 3, 0, 0, 0])
    program.step(0.002, {program.COMMAND: program.ZERO_FT_SENSOR})
    np.testing.assert_allclose(arm.state().wrench, 0.0, atol=1e-12)
    assert registers.values()[program.STATUS] == program.DONE
