"""The UR5e over RTDE as a Drake system, and the camera over the table.

``RtdeSession`` holds one controller's connections: ur_rtde's
``RTDEReceiveInterface`` reads the robot at the control rate, and the
commands stream from a thread of their own, by ``driver.command_interface``:
the project's ``RtdeWriter`` with its servo loop (sent with the payload),
or ur_rtde's ``RTDEControlInterface`` servoJ with the controller's RTDE
watchdog. ``stop`` is idempotent and runs on every exit path.

``Ur5eRtdeInterface`` samples the session every control period into its
discrete state, hands it the commanded joints, and stops the run (raising
``SafetyStop``) on a force past the limit, a protective stop, a program
that stopped, or a lost connection.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from drawing_drake import frames
from drawing_drake.errors import InputError
from drawing_drake.hardware import rtde_protocol as rtde
from drawing_drake.hardware import servo_protocol as servo
from drawing_drake.hardware.safety import ForceMonitor, SafetyStop
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.systems.witness import witness_free

#: How far (rad, any joint) the arm may be from a run's first command when
#: it connects: the servo loop would send the difference as one step.
START_TOLERANCE = 0.01


class RtdeSession:
    """The connections to the controller at ``driver.robot_ip``."""

    def __init__(self, driver, tcp=None, normal_B=(0.0, 0.0, 1.0)):
        self.driver = driver
        # The TCP to set on the controller (UR pose in tool0), or None.
        self.tcp = None if tcp is None else [float(v) for v in tcp]
        # The paper's normal in B, for the servo loop's force limit.
        self.normal_B = [float(v) for v in normal_B]
        self.receiver = None
        self.writer = None
        self.started = False

    def connect(self, start=None) -> None:
        """Connect, send the servo loop with the payload, hold still.

        Args:
          start: the run's first joint command (rad); the arm must be
            within ``START_TOLERANCE`` of it, or nothing is sent.
        """
        import rtde_receive

        from drawing_drake.hardware.rtde_client import (
            RtdeWriter,
            UrRtdeServoWriter,
            send_script,
        )

        ip = self.driver.robot_ip
        try:
            self.receiver = rtde_receive.RTDEReceiveInterface(
                ip, self.driver.control_rate
            )
        except RuntimeError as error:
            raise InputError(
                f"RTDE at {ip}: {error}; is the robot on, reachable and in "
                "remote control?"
            ) from None
        q = self.receiver.getActualQ()
        if start is not None:
            _check_at_start(q, start)
        if self.driver.command_interface == "ur_rtde":
            self.writer = UrRtdeServoWriter(self.driver, self.tcp)
            self.writer.set(servo.HOLD, q)
            self.writer.start(self.driver.control_rate)
        else:
            self.writer = RtdeWriter(ip)
            self.writer.set(servo.HOLD, q)
            self.writer.start(self.driver.control_rate)
            send_script(ip, self.script())
        self.started = True

    def script(self) -> str:
        driver = self.driver
        cog = ", ".join(f"{v!r}" for v in driver.payload_cog)
        loop = servo.servo_loop_script(
            period=1.0 / driver.control_rate,
            lookahead_time=driver.lookahead_time,
            gain=driver.gain,
            watchdog=driver.watchdog,
            force_limit=driver.force_limit,
            normal_B=self.normal_B,
            force_time_constant=driver.force_limit_time_constant,
        )
        setup = f"  set_payload({driver.payload!r}, [{cog}])\n"
        if self.tcp is not None:
            pose = ", ".join(f"{v!r}" for v in self.tcp)
            setup += f"  set_tcp(p[{pose}])\n"
        return loop.replace(
            "  beat = read_input_integer_register(1)",
            setup + "  beat = read_input_integer_register(1)",
            1,
        )

    def command(self, q) -> None:
        self.writer.set(servo.SERVO, q)

    def zero_force_sensor(self) -> None:
        """zero_ftsensor() on the controller, with the next command."""
        self.writer.zero_force_sensor()

    def stop(self) -> None:
        """Stop the arm and close; safe to call more than once."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.receiver is not None:
            try:
                self.receiver.disconnect()
            except RuntimeError:
                pass
            self.receiver = None

    def __enter__(self):
        self.connect()
        return self

    def __exit__(self, *exc):
        self.stop()


def _check_at_start(q, start) -> None:
    offset = np.asarray(q, float) - np.asarray(start, float)
    j = int(np.argmax(np.abs(offset)))
    if abs(offset[j]) > START_TOLERANCE:
        where = ", ".join(f"{v:.4f}" for v in q)
        wanted = ", ".join(f"{v:.4f}" for v in start)
        raise InputError(
            f"the arm is at q = [{where}] rad, {kinematics.JOINT_NAMES[j]} "
            f"{offset[j]:+.4f} rad from the run's start [{wanted}] (at most "
            f"{START_TOLERANCE} rad); the servo loop would send that in one "
            "step, so nothing was sent. Move the arm to "
            "robot.initial_position (the pendant's Move screen), or set "
            "robot.initial_position to where it is."
        )


@witness_free
class Ur5eRtdeInterface(LeafSystem):
    """The UR5e's ports, served by an ``RtdeSession``.

    .. pydrake_system::

        name: Ur5eRtdeInterface
        input_ports:
        - position_commanded
        output_ports:
        - position_measured
        - velocity_estimated
        - tcp_pose
        - tcp_force

    - position_commanded: joint targets (rad), streamed with servoJ.
    - position_measured, velocity_estimated: the controller's actual_q
      (rad) and actual_qd (rad/s).
    - tcp_pose: the pencil tip in B as a UR pose vector, from actual_q by
      the DH kinematics and the holder (as the simulated station's).
    - tcp_force: actual_TCP_force, the environment's wrench on the tool at
      the TCP in B (N, N m).

    Args:
      session: the controller's RtdeSession (connected before simulating).
      X_tool0_T: the TCP in tool0.
      normal_B: the paper's normal in B, for the force limit.
      force_limit: normal force (N) that stops the run.
    """

    def __init__(self, session, X_tool0_T, normal_B, force_limit):
        super().__init__()
        self.session = session
        self._X_tool0_T = X_tool0_T
        self._normal_B = np.asarray(normal_B, float)
        period = 1.0 / session.driver.control_rate
        self.monitor = ForceMonitor(
            force_limit, period, session.driver.force_limit_time_constant
        )
        self._command = self.DeclareVectorInputPort("position_commanded", 6)
        # State: q, qd, wrench.
        self._state = self.DeclareDiscreteState(18)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        for name, rows in (
            ("position_measured", slice(0, 6)),
            ("velocity_estimated", slice(6, 12)),
            ("tcp_force", slice(12, 18)),
        ):
            self.DeclareVectorOutputPort(
                name,
                6,
                self._copier(rows),
                prerequisites_of_calc={self.xd_ticket()},
            )
        self.DeclareVectorOutputPort(
            "tcp_pose",
            BasicVector(6),
            self._calc_pose,
            prerequisites_of_calc={self.xd_ticket()},
        )

    def _copier(self, rows):
        def calc(context, output):
            output.SetFromVector(
                context.get_discrete_state_vector().value()[rows]
            )

        return calc

    def _calc_pose(self, context, output) -> None:
        q = context.get_discrete_state_vector().value()[:6]
        X_BT = (
            RigidTransform(kinematics.forward_kinematics(q)) @ self._X_tool0_T
        )
        output.SetFromVector(frames.to_ur_pose(X_BT))

    def _sample(self, context, discrete_state) -> None:
        session = self.session
        receiver = session.receiver
        if receiver is None:
            raise SafetyStop("the RTDE session is not connected")
        if not receiver.isConnected() or session.writer.error is not None:
            session.stop()
            raise SafetyStop("lost the connection to the controller")
        if receiver.getSafetyMode() == rtde.SAFETY_MODE_PROTECTIVE_STOP:
            session.stop()
            raise SafetyStop("the controller is in a protective stop")
        q = np.asarray(receiver.getActualQ())
        wrench = np.asarray(receiver.getActualTCPForce())
        state = np.concatenate([q, receiver.getActualQd(), wrench])
        discrete_state.set_value(state)
        # The force first: past the limit the servo loop stops itself, and
        # the force, not the stopped program, is why.
        try:
            self.monitor.check(
                float(wrench[:3] @ self._normal_B), context.get_time()
            )
        except SafetyStop:
            session.stop()
            raise
        if context.get_time() > 0.1 and (
            receiver.getRuntimeState() != rtde.RUNTIME_STATE_PLAYING
        ):
            session.stop()
            raise SafetyStop(
                "the controller's program stopped (watchdog, pendant or "
                "another client)"
            )
        session.command(self._command.Eval(context))


@witness_free
class VideoCaptureCamera(LeafSystem):
    """The camera over the table, through OpenCV's ``VideoCapture``.

    .. pydrake_system::

        name: VideoCaptureCamera
        output_ports:
        - rgb_image

    - rgb_image: the latest frame, (H, W, 3) uint8 RGB (abstract), grabbed
      when the port is evaluated.

    Args:
      device: a device index ("0"), a /dev/video path, a URL or an image
        file.
      resolution: [width, height] to ask for (pixels).
      exposure: a locked exposure (the device's units), or None for auto.
    """

    def __init__(self, device: str, resolution, exposure=None):
        super().__init__()
        self._device = device
        self._resolution = list(resolution)
        self._exposure = exposure
        self._capture = None
        width, height = self._resolution
        self.DeclareAbstractOutputPort(
            "rgb_image",
            lambda: AbstractValue.Make(np.zeros((height, width, 3), np.uint8)),
            self._calc_image,
        )

    def _open(self):
        import cv2

        source = int(self._device) if self._device.isdigit() else self._device
        capture = cv2.VideoCapture(source)
        if not capture.isOpened():
            raise InputError(
                f"driver.camera_device = {self._device!r}: OpenCV cannot open "
                "it; give a device index, a /dev/video path, a URL or an "
                "image file."
            )
        width, height = self._resolution
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        if self._exposure is not None:
            capture.set(cv2.CAP_PROP_AUTO_EXPOSURE, 0.25)  # Manual (V4L2).
            capture.set(cv2.CAP_PROP_EXPOSURE, float(self._exposure))
        return capture

    def grab(self) -> np.ndarray:
        """One frame, RGB."""
        import cv2

        capture = self._open() if self._capture is None else self._capture
        self._capture = capture
        ok, frame = capture.read()
        if not ok and not self._device.isdigit():
            # An image file gives one frame: reopen for the next.
            capture.release()
            self._capture = capture = self._open()
            ok, frame = capture.read()
        if not ok or frame is None:
            raise InputError(
                f"camera {self._device!r}: no frame could be read."
            )
        return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)

    def _calc_image(self, context, output) -> None:
        output.set_value(self.grab())
