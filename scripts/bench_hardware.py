#!/usr/bin/env python3
"""The servo command stream against the loopback emulator: achieved rate
and period jitter (p50, p99).

Two ways of streaming the same packages, in the same run:

- the project's ``RtdeWriter``: a thread of its own keeping a 2 ms
  deadline, whatever the host does meanwhile;
- the peer: one send per 2 ms periodic event of a Drake Simulator running
  at realtime rate 1, as a driver that sends from the diagram would.

Both run while ur_rtde's ``RTDEReceiveInterface`` reads the robot, whose
own receive rate is printed too. Goal: 500 Hz with the p99 period under
4 ms.

    .venv/bin/python scripts/bench_hardware.py [--seconds 5]
"""

import argparse
import os
import platform
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from drawing_drake.hardware import servo_protocol as servo
from drawing_drake.hardware.emulator import EmulatorProcess
from drawing_drake.hardware.rtde_client import RtdeWriter, send_script
from drawing_drake.scenario import HOME

RATE = 500.0


def periods(times) -> dict:
    steps = np.diff(np.asarray(times)) * 1e3
    return {
        "rate": (len(times) - 1) / (times[-1] - times[0]),
        "p50": float(np.percentile(steps, 50)),
        "p99": float(np.percentile(steps, 99)),
        "max": float(np.max(steps)),
    }


def threaded(seconds: float) -> dict:
    writer = RtdeWriter("127.0.0.1")
    send_script(
        "127.0.0.1",
        servo.servo_loop_script(
            period=1 / RATE, lookahead_time=0.1, gain=300, watchdog=0.5
        ),
    )
    writer.set(servo.SERVO, HOME)
    writer.start(RATE)
    time.sleep(seconds)
    writer.close()
    return periods(writer.send_times[:-1])


class _Sender(LeafSystem):
    def __init__(self, writer):
        super().__init__()
        self._writer = writer
        self.DeclarePeriodicPublishEvent(1 / RATE, 0.0, self._send)

    def _send(self, context):
        self._writer.send()


def from_drake(seconds: float) -> dict:
    writer = RtdeWriter("127.0.0.1")
    writer.set(servo.SERVO, HOME)
    builder = DiagramBuilder()
    builder.AddSystem(_Sender(writer))
    simulator = Simulator(builder.Build())
    simulator.set_target_realtime_rate(1.0)
    simulator.AdvanceTo(seconds)
    times = list(writer.send_times)
    writer.close()
    return periods(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    import rtde_receive

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    with EmulatorProcess(rate=RATE):
        receiver = rtde_receive.RTDEReceiveInterface("127.0.0.1")
        start = receiver.getTimestamp()
        results = {
            "RtdeWriter thread": threaded(args.seconds),
            "peer: Drake periodic event": from_drake(args.seconds),
        }
        robot_seconds = receiver.getTimestamp() - start
        receiver.disconnect()
    print(
        f"{'':28}{'rate (Hz)':>10}{'p50 (ms)':>10}{'p99 (ms)':>10}"
        f"{'max (ms)':>10}"
    )
    for name, r in results.items():
        print(
            f"{name:28}{r['rate']:10.1f}{r['p50']:10.3f}{r['p99']:10.3f}"
            f"{r['max']:10.3f}"
        )
    ours = results["RtdeWriter thread"]
    met = ours["rate"] > 0.98 * RATE and ours["p99"] < 4.0
    verdict = "met" if met else "NOT met"
    print(
        f"goal: {RATE:.0f} Hz with p99 under 4 ms: {verdict}"
        f"; the emulated controller ran {robot_seconds:.1f} s of robot time"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
