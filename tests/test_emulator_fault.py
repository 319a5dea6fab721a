"""The emulator's own failure is a controller fault the host sees (the
program stopped), not a frozen arm reported as running; no robot."""

import time

import pytest

from drawing_drake.hardware.emulator import EmulatedArm, UrControllerEmulator
from drawing_drake.scenario import LoadScenario

# The controller's fixed loopback ports, as the emulator tests use them.
pytestmark = pytest.mark.emulator


class _FailingArm(EmulatedArm):
    """An arm whose simulation fails after ``steps`` control steps, as the
    station arm's contact solver can."""

    def __init__(self, scenario, steps):
        super().__init__(scenario)
        self.steps = steps

    def step(self, dt):
        self.steps -= 1
        if self.steps < 0:
            raise RuntimeError("the contact solver did not converge")
        super().step(dt)


def test_a_failing_emulated_arm_stops_its_program_and_says_why(capsys):
    arm = _FailingArm(LoadScenario(), steps=100)
    with UrControllerEmulator(arm) as controller:
        arm.start_program()
        deadline = time.monotonic() + 5.0
        while controller.fault is None:
            assert time.monotonic() < deadline, "the control loop ran on"
            time.sleep(0.01)
        time.sleep(0.05)
        state = arm.state()
    assert controller.fault == (
        "RuntimeError: the contact solver did not converge"
    )
    assert state.running is False
    assert "emulator fault" in arm.stop_report(1e9)
    assert "the control loop failed" in capsys.readouterr().err
