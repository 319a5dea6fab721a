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
from drawing_drake.hardware.emulator import EmulatorProcess
from drawing_drake.hardware.rtde_client import RtdeWriter, send_script
from drawing_drake.scenario import HOME

rtde_receive = pytest.importorskip("rtde_receive")
dashboard_client = pytest.importorskip("dashboard_client")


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
        assert receiver.getTimestamp() - start == pytest.approx(0.5, abs=0.1)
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
    )
    assert servo.script_settings(text) == {
        "watchdog": 0.25,
        "force_limit": 4.5,
        "normal": [0.0, -0.6, 0.8],
    }
    assert servo.script_settings("def other():\nend") == {
        "watchdog": None,
        "force_limit": None,
        "normal": None,
    }
