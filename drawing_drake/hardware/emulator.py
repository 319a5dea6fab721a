"""A loopback UR e-series controller: RTDE, the dashboard server and the
script ports on 127.0.0.1, with an emulated arm behind them.

What the real clients meet, as far as ur_rtde's clients need it:

- RTDE on 30004 (protocol version 2): controller version 5.11, output
  recipes of any known variable at the requested rate (500 Hz by default),
  input recipes whose registers the arm reads;
- the dashboard server on 29999: the text commands a lab's script sends
  (robotmode, programState, power on, brake release, play, stop, ...);
- the script ports 30001-30003: a URScript program sent there is kept
  (``scripts``). This project's servo loop is run: the arm then follows
  the servo protocol's registers (``drawing_drake.hardware.servo_protocol``).
  So is ur_rtde's own control script, which ``RTDEControlInterface``
  uploads: its command protocol (the command in input_int_register_0,
  arguments in the input double registers, ready 1 and done 2 in
  output_int_register_0) is interpreted for servoJ, moveJ (done when the
  arm is there), servoStop, setWatchdog (the controller's RTDE watchdog
  on input_int_register_0) and stopScript; its other commands are
  acknowledged and not carried out.

The arm (``EmulatedArm``) is the UR5e's kinematics with a servo lag, and
the world's paper pushing back on the tip, its force law and surface
(``drawing_drake.world``). It steps at the control rate on its own thread.
"""

import collections
import socket
import struct
import threading
import time

import numpy as np

from drawing_drake import frames, world
from drawing_drake.hardware import clock
from drawing_drake.hardware import rtde_protocol as rtde
from drawing_drake.hardware import servo_protocol as servo
from drawing_drake.planning import ur5e_kinematics as kinematics

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
SCRIPT_PORTS = (30001, 30002, 30003)
CONTROLLER_VERSION = (5, 11, 0, 0)
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL, SAFETY_MODE_PROTECTIVE_STOP = 1, 3
RUNTIME_STOPPED, RUNTIME_PLAYING = 1, 2


class EmulatedArm:
    """The UR5e behind the emulator.

    Joints servo towards their target with time constant ``servo_lag``
    (s), at most ``VELOCITY_LIMIT``; the TCP is the DH forward kinematics
    with the scenario's holder; the wrist reads the world's paper force at
    the tip (in B, the environment's wrench on the tool at the TCP). A
    force above ``protective_stop_force`` (N) protective-stops the arm.
    """

    def __init__(self, scenario, *, servo_lag=0.01, protective_stop_force=150):
        self.scenario = scenario
        self.servo_lag = servo_lag
        self.protective_stop_force = protective_stop_force
        holder = scenario.holder
        self._X_tool0_T = frames.X_tool0_tcp(
            scenario.tool.gamma, holder.mount_length, holder.pencil_length
        )
        X_WB = scenario.robot.X_WB.GetDeterministicValue()
        X_WP = scenario.paper.X_WP.GetDeterministicValue()
        self._X_PB = X_WP.inverse() @ X_WB
        self._normal_B = (X_WB.inverse() @ X_WP).rotation().matrix()[:, 2]
        self.q = np.array(scenario.robot.initial_position, float)
        self.qd = np.zeros(6)
        self.target = self.q.copy()
        self.force = 0.0
        self.safety_mode = SAFETY_MODE_NORMAL
        self.program_running = False
        self.watchdog = 0.1
        # The servo loop's force limit (N) along its normal in B, or None.
        self.force_limit = None
        self.limit_normal_B = self._normal_B
        self.stop_reason = ""
        self.time = 0.0
        self._heartbeat = None
        self._quiet = 0.0
        self.stop_time = None
        # Which program drives the arm: this project's servo loop
        # ("servo") or ur_rtde's control script ("ur_rtde", interpreted by
        # the controller, which sets ``target``).
        self.protocol = "servo"
        # (time, normal force) of the last 2000 control steps.
        self.trace = collections.deque(maxlen=2000)
        self._lock = threading.Lock()

    def X_BT(self, q=None):
        """The TCP in B at joint positions ``q`` (default: now)."""
        from pydrake.math import RigidTransform

        tool0 = RigidTransform(
            kinematics.forward_kinematics(self.q if q is None else q)
        )
        return tool0 @ self._X_tool0_T

    def step(self, dt: float, inputs: dict) -> None:
        """Advance ``dt`` seconds under the servo protocol's ``inputs``."""
        with self._lock:
            self.time += dt
            self._update_program(dt, inputs)
            error = self.target - self.q
            rate = np.clip(
                error / max(self.servo_lag, dt),
                -kinematics.VELOCITY_LIMIT,
                kinematics.VELOCITY_LIMIT,
            )
            self.qd = rate
            self.q = self.q + rate * dt
            self.force = self._paper_force()
            if self.force > self.protective_stop_force:
                self.safety_mode = SAFETY_MODE_PROTECTIVE_STOP
                self.program_running = False
                self.stop_reason = "protective stop: force limit"

    def _update_program(self, dt: float, inputs: dict) -> None:
        """The servo loop's logic: watchdog, commands, stops (locked)."""
        if self.protocol != "servo":
            self.trace.append((self.time, self.force))
            if not self.program_running:
                self.target = self.q.copy()
            return
        command = inputs.get(servo.COMMAND, servo.HOLD)
        beat = inputs.get(servo.HEARTBEAT)
        if beat != self._heartbeat:
            self._heartbeat, self._quiet = beat, 0.0
        else:
            self._quiet += dt
        self.trace.append((self.time, self.force))
        was_running = self.program_running
        if self.program_running and self._quiet > self.watchdog:
            self.program_running = False
            self.stop_reason = "watchdog: the host went silent"
        if self.program_running and command == servo.SERVO:
            self.target = np.array(
                [inputs.get(name, 0.0) for name in servo.TARGET]
            )
        if self.program_running and command == servo.STOP:
            self.program_running = False
            self.stop_reason = "stopped by the host"
        if (
            self.program_running
            and self.force_limit is not None
            and self.wrench()[:3] @ self.limit_normal_B > self.force_limit
        ):
            self.program_running = False
            self.stop_reason = "stopped by the servo loop's force limit"
        if was_running and not self.program_running:
            self.stop_time = self.time
        if not self.program_running or self.safety_mode != SAFETY_MODE_NORMAL:
            # stopj: the arm stays where it is.
            self.target = self.q.copy()

    def stop_report(self, limit: float) -> str:
        """When the last program stopped, and since when before that the
        normal force had been over ``limit`` (N)."""
        with self._lock:
            trace = list(self.trace)
            stop, reason = self.stop_time, self.stop_reason
        if stop is None:
            return "no stop"
        since = None
        for t, force in trace:
            if t > stop:
                break
            if force > limit:
                since = t if since is None else since
            else:
                since = None
        if since is None:
            return f"stop at t={stop:.4f} s ({reason}); force under {limit} N"
        return (
            f"stop at t={stop:.4f} s ({reason}); force over {limit} N since "
            f"t={since:.4f} s"
        )

    def _paper_force(self) -> float:
        p_PT = (self._X_PB @ self.X_BT()).translation()
        truth = self.scenario.world
        surface = world.surface_height(
            p_PT[0], p_PT[1], truth.effects.surface_height
        )
        return float(
            world.normal_force(
                float(surface) - p_PT[2],
                truth.theta,
                truth.theta0,
                truth.effects.force_nonlinearity,
            )
        )

    def wrench(self) -> np.ndarray:
        """The environment's wrench on the tool at the TCP, in B (the
        controller's actual_TCP_force and get_tcp_force())."""
        return np.concatenate([self.force * self._normal_B, np.zeros(3)])

    def outputs(self) -> dict:
        """The RTDE output variables this arm gives values to."""
        with self._lock:
            pose = frames.to_ur_pose(self.X_BT())
            wrench = self.wrench()
            running = self.program_running
            status = 0b1 | (0b10 if running else 0)
            return {
                "timestamp": self.time,
                "actual_q": list(self.q),
                "target_q": list(self.target),
                "actual_qd": list(self.qd),
                "target_qd": list(self.qd),
                "actual_TCP_pose": list(pose),
                "target_TCP_pose": list(pose),
                "actual_TCP_force": list(wrench),
                "ft_raw_wrench": list(wrench),
                "robot_mode": ROBOT_MODE_RUNNING,
                "safety_mode": self.safety_mode,
                "safety_status": self.safety_mode,
                "runtime_state": RUNTIME_PLAYING
                if running
                else RUNTIME_STOPPED,
                "robot_status_bits": status,
                "safety_status_bits": 1
                if self.safety_mode == SAFETY_MODE_NORMAL
                else 0b100,
                "speed_scaling": 1.0,
                "target_speed_fraction": 1.0,
                "joint_mode": [255] * 6,
            }

    def unlock_protective_stop(self) -> None:
        with self._lock:
            self.safety_mode = SAFETY_MODE_NORMAL
            self.target = self.q.copy()


class StationArm(EmulatedArm):
    """The simulated station behind the emulator: the MultibodyPlant UR5e
    with the pencil, the world's paper, wear and graphite, stepped in real
    time by the control loop. Joint targets go to
    ``ur5e.position_commanded``; the measured ports come back over RTDE.
    ``photograph`` is the station's camera image of the sheet.
    """

    def __init__(self, scenario, **kwargs):
        super().__init__(scenario, **kwargs)
        from pydrake.systems.analysis import Simulator

        from drawing_drake import station

        self._station = station.MakeDrawingStation(scenario)
        self._simulator = Simulator(self._station)
        self._context = self._simulator.get_mutable_context()
        plant = self._station.GetSubsystemByName("plant")
        plant.SetPositions(
            plant.GetMyMutableContextFromRoot(self._context), self.q
        )
        interpolator = self._station.GetSubsystemByName("command_interpolator")
        interpolator.set_initial_position(
            interpolator.GetMyMutableContextFromRoot(self._context), self.q
        )
        self._command = self._station.GetInputPort(station.POSITION_COMMANDED)
        self._command.FixValue(self._context, self.q)
        self._simulator.Initialize()
        self._wrench = np.zeros(6)
        self._pose = np.zeros(6)
        self._names = station

    def step(self, dt: float, inputs: dict) -> None:
        station = self._names
        with self._lock:
            self._update_program(dt, inputs)
            self._command.FixValue(self._context, self.target)
            self.time += dt
            self._simulator.AdvanceTo(self.time)

            def read(name):
                return self._station.GetOutputPort(name).Eval(self._context)

            self.q = np.array(read(station.POSITION_MEASURED))
            self.qd = np.array(read(station.VELOCITY_ESTIMATED))
            self._pose = np.array(read(station.TCP_POSE_MEASURED))
            self._wrench = np.array(read(station.TCP_FORCE_MEASURED))
            self.force = float(self._wrench[:3] @ self._normal_B)
            if self.force > self.protective_stop_force:
                self.safety_mode = SAFETY_MODE_PROTECTIVE_STOP
                self.program_running = False
                self.stop_reason = "protective stop: force limit"

    def wrench(self) -> np.ndarray:
        return self._wrench

    def outputs(self) -> dict:
        values = super().outputs()
        with self._lock:
            values["actual_TCP_pose"] = list(self._pose)
            values["actual_TCP_force"] = list(self._wrench)
            values["ft_raw_wrench"] = list(self._wrench)
        return values

    def photograph(self) -> np.ndarray:
        with self._lock:
            return np.array(
                self._station.GetOutputPort(self._names.CAMERA_RGB_IMAGE).Eval(
                    self._context
                )
            )


def _zero(kind: str):
    if kind.startswith("VECTOR"):
        return [0] * (3 if kind == "VECTOR3D" else 6)
    return False if kind == "BOOL" else 0


class UrControllerEmulator:
    """The loopback controller; use as a context manager, or ``start`` and
    ``stop``. ``kill`` drops every connection at once, as a controller that
    loses power or network does."""

    def __init__(
        self,
        arm: EmulatedArm,
        *,
        host="127.0.0.1",
        rate=500.0,
        camera_file=None,
    ):
        self.arm = arm
        self.host = host
        self.rate = rate
        self.camera_file = camera_file
        self.scripts = []
        self.inputs = {}
        # Output registers a running script has written.
        self.registers = {}
        self._executing = False
        self._awaiting_move = False
        # The RTDE watchdog ur_rtde's setWatchdog asks for: the register,
        # the longest silence (s), and when each input register last came.
        self._rtde_watchdog = None
        self._updated = {}
        self._stop = threading.Event()
        self._threads = []
        self._servers = []
        self._connections = set()
        self._lock = threading.Lock()

    # --- Life cycle ---

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    def start(self) -> None:
        self._stop.clear()
        # The blank sheet, for the camera's calibration.
        self.write_photograph()
        self._serve(RTDE_PORT, self._rtde_client)
        self._serve(DASHBOARD_PORT, self._dashboard_client)
        for port in SCRIPT_PORTS:
            self._serve(port, self._script_client)
        self._thread(self._control_loop)

    def stop(self) -> None:
        self._stop.set()
        for server in self._servers:
            server.close()
        with self._lock:
            for connection in list(self._connections):
                _close(connection)
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._servers, self._threads = [], []

    def kill(self) -> None:
        """Drop all connections without a word (lost power or network)."""
        self.stop()

    def _thread(self, target, *args) -> None:
        thread = threading.Thread(target=target, args=args, daemon=True)
        thread.start()
        self._threads.append(thread)

    def _serve(self, port, handler) -> None:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            server.bind((self.host, port))
        except OSError as error:
            server.close()
            self.stop()
            raise OSError(
                f"emulator: cannot listen on {self.host}:{port} ({error}); "
                "is another controller or emulator running?"
            ) from None
        server.listen(8)
        server.settimeout(0.2)
        self._servers.append(server)
        self._thread(self._accept, server, handler)

    def _accept(self, server, handler) -> None:
        while not self._stop.is_set():
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._connections.add(connection)
            self._thread(self._guard, handler, connection)

    def _guard(self, handler, connection) -> None:
        try:
            handler(connection)
        except (ConnectionError, OSError):
            pass
        finally:
            with self._lock:
                self._connections.discard(connection)
            _close(connection)

    # --- The arm's clock ---

    def write_photograph(self) -> None:
        """The camera's view of the sheet, to ``camera_file`` (atomically),
        when the arm has a camera (``StationArm``)."""
        if self.camera_file is None or not hasattr(self.arm, "photograph"):
            return
        import cv2

        from drawing_drake.files import atomic_write_bytes

        image = self.arm.photograph()
        ok, png = cv2.imencode(".png", image[:, :, ::-1])
        atomic_write_bytes(self.camera_file, png.tobytes())

    def _control_loop(self) -> None:
        period = 1.0 / self.rate
        running = [self.arm.program_running]

        def step():
            with self._lock:
                inputs = dict(self.inputs)
            if self.arm.protocol == "ur_rtde" and self.arm.program_running:
                self._ur_rtde_step(inputs)
            self.arm.step(period, inputs)
            ended = running[0] and not self.arm.program_running
            running[0] = self.arm.program_running
            if ended:
                # A program ended: the camera sees the stroke.
                self.write_photograph()
            return ended

        clock.every(period, step, lambda: not self._stop.is_set())

    # --- RTDE ---

    def _rtde_client(self, connection) -> None:
        outputs = {}
        inputs = {}
        streaming = threading.Event()
        send_lock = threading.Lock()

        def send(kind, payload=b""):
            with send_lock:
                connection.sendall(rtde.package(kind, payload))

        while not self._stop.is_set():
            kind, payload = rtde.read_package(connection)
            if kind == rtde.REQUEST_PROTOCOL_VERSION:
                (version,) = struct.unpack(">H", payload[:2])
                send(kind, struct.pack(">B", 1 if version in (1, 2) else 0))
            elif kind == rtde.GET_URCONTROL_VERSION:
                send(kind, struct.pack(">IIII", *CONTROLLER_VERSION))
            elif kind == rtde.CONTROL_PACKAGE_SETUP_OUTPUTS:
                (frequency,) = struct.unpack(">d", payload[:8])
                names = _names(payload[8:])
                types = [rtde.variable_type(n) or "NOT_FOUND" for n in names]
                recipe = len(outputs) + 1
                if "NOT_FOUND" not in types:
                    outputs[recipe] = (names, types, frequency)
                else:
                    recipe = 0
                send(kind, bytes([recipe]) + ",".join(types).encode())
            elif kind == rtde.CONTROL_PACKAGE_SETUP_INPUTS:
                names = _names(payload)
                types = [
                    rtde.variable_type(n)
                    if n.startswith("input_") or n.endswith("_mask")
                    else None
                    for n in names
                ]
                types = [t or "NOT_FOUND" for t in types]
                recipe = len(inputs) + 1
                if "NOT_FOUND" not in types:
                    inputs[recipe] = (names, types, rtde.recipe_struct(types))
                else:
                    recipe = 0
                send(kind, bytes([recipe]) + ",".join(types).encode())
            elif kind == rtde.CONTROL_PACKAGE_START:
                send(kind, b"\x01")
                if outputs and not streaming.is_set():
                    streaming.set()
                    self._thread(self._stream, send, outputs, streaming)
            elif kind == rtde.CONTROL_PACKAGE_PAUSE:
                streaming.clear()
                send(kind, b"\x01")
            elif kind == rtde.DATA_PACKAGE:
                recipe = payload[0]
                if recipe in inputs:
                    names, types, layout = inputs[recipe]
                    values = rtde.unflatten(layout.unpack(payload[1:]), types)
                    now = time.monotonic()
                    with self._lock:
                        self.inputs.update(zip(names, values, strict=True))
                        self._updated.update(dict.fromkeys(names, now))

    def _stream(self, send, outputs, streaming) -> None:
        recipes = []
        for recipe, (names, types, frequency) in outputs.items():
            hz = frequency if frequency > 0 else self.rate
            recipes.append(
                (recipe, names, types, rtde.recipe_struct(types), hz)
            )
        period = 1.0 / max(r[4] for r in recipes)

        def step():
            values = self.arm.outputs()
            with self._lock:
                registers = {**self.inputs, **self.registers}
            for recipe, names, types, layout, _ in recipes:
                row = [
                    values.get(n, registers.get(n, _zero(t)))
                    for n, t in zip(names, types, strict=True)
                ]
                data = layout.pack(*rtde.flatten(row, types))
                send(rtde.DATA_PACKAGE, bytes([recipe]) + data)

        try:
            clock.every(
                period,
                step,
                lambda: streaming.is_set() and not self._stop.is_set(),
            )
        except OSError:
            return

    # --- Dashboard and scripts ---

    def _dashboard_client(self, connection) -> None:
        connection.sendall(b"Connected: Universal Robots Dashboard Server\n")
        buffer = b""
        while not self._stop.is_set():
            chunk = connection.recv(1024)
            if not chunk:
                return
            buffer += chunk
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                command = line.decode("utf-8", "replace").strip()
                reply = self._dashboard_reply(command)
                connection.sendall((reply + "\n").encode())
                if command == "quit":
                    return

    def _dashboard_reply(self, command: str) -> str:
        arm = self.arm
        running = arm.program_running
        replies = {
            "robotmode": "Robotmode: RUNNING",
            "programState": ("PLAYING" if running else "STOPPED")
            + " drawing_drake_servo",
            "running": f"Program running: {str(running).lower()}",
            "is in remote control": "true",
            "PolyscopeVersion": "URSoftware 5.11.0.108249 (Jun 17 2021)",
            "version": "5.11.0.108249",
            "safetymode": "Safetymode: "
            + ("NORMAL" if arm.safety_mode == 1 else "PROTECTIVE_STOP"),
            "safetystatus": "Safetystatus: "
            + ("NORMAL" if arm.safety_mode == 1 else "PROTECTIVE_STOP"),
            "power on": "Powering on",
            "power off": "Powering off",
            "brake release": "Brake releasing",
            "play": "Starting program",
            "pause": "Pausing program",
            "close popup": "closing popup",
            "close safety popup": "closing safety popup",
            "get robot model": "UR5",
            "get serial number": "20215500000",
            "isProgramSaved": "true drawing_drake_servo",
            "get loaded program": "Loaded program: drawing_drake_servo",
            "quit": "Disconnected",
        }
        if command == "stop":
            arm.program_running = False
            return "Stopped"
        if command == "unlock protective stop":
            arm.unlock_protective_stop()
            return "Protective stop releasing"
        if command.startswith("drawing-drake stop report "):
            # An emulator extension (no UR controller has it).
            try:
                limit = float(command.split()[-1])
            except ValueError:
                return f"could not understand: '{command}'"
            return arm.stop_report(limit)
        if command.startswith("load "):
            return f"Loading program: {command[5:]}"
        return replies.get(command, f"could not understand: '{command}'")

    def _script_client(self, connection) -> None:
        text = b""
        connection.settimeout(0.5)
        while not self._stop.is_set():
            try:
                chunk = connection.recv(65536)
            except TimeoutError:
                if text:
                    self._run_script(text.decode("utf-8", "replace"))
                    text = b""
                continue
            if not chunk:
                break
            text += chunk
        if text:
            self._run_script(text.decode("utf-8", "replace"))

    #: ur_rtde's realtime commands: processed every cycle, then ready.
    UR_RTDE_REALTIME = {6, 9, 10, 11, 24, 25, 26, 27, 38, 58, 66, 67, 68, 69}
    UR_RTDE_SERVOJ, UR_RTDE_SERVO_STOP, UR_RTDE_STOP_SCRIPT = 11, 16, 255
    UR_RTDE_MOVEJ, UR_RTDE_SET_WATCHDOG = 1, 35

    def _ur_rtde_step(self, inputs: dict) -> None:
        """ur_rtde's control script, interpreted: the command in
        input_int_register_0, its arguments in the input double registers,
        readiness (1) and done (2) in output_int_register_0. servoJ, moveJ,
        servoStop, stopScript are carried out; other commands are
        acknowledged and ignored."""
        cmd = int(inputs.get("input_int_register_0", 0))
        arm = self.arm

        def doubles(first, count):
            return [
                float(inputs.get(f"input_double_register_{i}", 0.0))
                for i in range(first, first + count)
            ]

        ready = {"output_int_register_0": 1}
        if self._rtde_watchdog is not None:
            name, silence = self._rtde_watchdog
            last = self._updated.get(name, time.monotonic())
            if time.monotonic() - last > silence:
                with arm._lock:
                    arm.program_running = False
                    arm.stop_reason = "RTDE watchdog: the host went silent"
                    arm.stop_time = arm.time
                return
        if cmd == 0:
            self._executing = False
            self.registers.update(ready)
            return
        if cmd in self.UR_RTDE_REALTIME:
            if cmd == self.UR_RTDE_SERVOJ:
                with arm._lock:
                    arm.target = np.array(doubles(0, 6))
            self.registers.update(ready)
            return
        if self._executing:
            if self._awaiting_move:
                with arm._lock:
                    reached = np.max(np.abs(arm.target - arm.q)) < 1e-5
                if reached:
                    # moveJ blocks until the arm is there.
                    self._awaiting_move = False
                    self.registers["output_int_register_0"] = 2
            return
        self._executing = True
        with arm._lock:
            if cmd == self.UR_RTDE_MOVEJ:
                arm.target = np.array(doubles(0, 6))
                self._awaiting_move = True
                return
            elif cmd == self.UR_RTDE_SERVO_STOP:
                arm.target = arm.q.copy()
            elif cmd == self.UR_RTDE_SET_WATCHDOG:
                frequency = doubles(0, 1)[0]
                if frequency > 0:
                    self._rtde_watchdog = (
                        "input_int_register_0",
                        1 / frequency,
                    )
            elif cmd == self.UR_RTDE_STOP_SCRIPT:
                arm.program_running = False
                arm.stop_reason = "stopScript from ur_rtde"
                arm.stop_time = arm.time
                return
        self.registers["output_int_register_0"] = 2

    def _run_script(self, text: str) -> None:
        self.scripts.append(text)
        if "RTDE Control Script" in text:
            # ur_rtde's RTDEControlInterface uploaded its own script.
            with self._lock:
                self.registers = {"output_int_register_0": 1}
                self._executing = False
                self._rtde_watchdog = None
                self.arm.protocol = "ur_rtde"
                self.arm.stop_reason = ""
                self.arm.target = self.arm.q.copy()
            self.arm.program_running = True
            return
        if "drawing_drake_servo" in text:
            self.arm.protocol = "servo"
            settings = servo.script_settings(text)
            with self._lock:
                self.inputs[servo.COMMAND] = servo.HOLD
                if settings["watchdog"] is not None:
                    self.arm.watchdog = settings["watchdog"]
                self.arm.force_limit = settings["force_limit"]
                if settings["normal"] is not None:
                    self.arm.limit_normal_B = np.array(settings["normal"])
                self.arm._quiet = 0.0
                self.arm.stop_reason = ""
                self.arm.target = self.arm.q.copy()
            self.arm.program_running = True


def _names(payload: bytes) -> list[str]:
    """A recipe's variable names; clients may end the list with a comma."""
    return [n.strip() for n in payload.decode("ascii").split(",") if n.strip()]


def _close(connection) -> None:
    try:
        connection.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    connection.close()


def wait_for(condition, timeout: float, what: str) -> None:
    """Poll ``condition`` until it holds; TimeoutError naming ``what``."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise TimeoutError(f"{what} within {timeout} s")
        time.sleep(0.005)


__all__ = ["EmulatedArm", "UrControllerEmulator", "wait_for"]


def serve(
    scenario,
    *,
    host="127.0.0.1",
    rate=500.0,
    arm="kinematic",
    camera_file=None,
    protective_stop_force=150.0,
    ready=None,
) -> None:
    """Run the emulator until SIGINT or SIGTERM; ``ready()`` is called once
    it listens. It needs its own process: ur_rtde's clients hold Python's
    interpreter lock while they wait for the controller."""
    import signal

    done = threading.Event()

    def finish(*_):
        done.set()

    signal.signal(signal.SIGTERM, finish)
    signal.signal(signal.SIGINT, finish)
    kind = StationArm if arm == "station" else EmulatedArm
    robot = kind(scenario, protective_stop_force=protective_stop_force)
    with UrControllerEmulator(
        robot, host=host, rate=rate, camera_file=camera_file
    ):
        if ready is not None:
            ready()
        while not done.wait(0.2):
            pass


class EmulatorProcess:
    """``drawing-drake emulator`` in a child process, for tests and
    benchmarks: ``with EmulatorProcess(scenario_text) as emulator: ...``;
    ``kill()`` ends it at once, as a controller losing power does."""

    def __init__(
        self,
        scenario_text: str = "",
        *,
        rate: float = 500.0,
        arm: str = "kinematic",
        camera_file=None,
        protective_stop_force: float = 150.0,
    ):
        self.scenario_text = scenario_text
        self.rate = rate
        self.arm = arm
        self.camera_file = camera_file
        self.protective_stop_force = protective_stop_force
        self.process = None

    def __enter__(self):
        import subprocess
        import sys

        command = [
            sys.executable,
            "-m",
            "drawing_drake.cli",
            "emulator",
            "--rate",
            str(self.rate),
        ]
        if self.scenario_text:
            command += ["--scenario-text", self.scenario_text]
        command += ["--arm", self.arm]
        command += ["--protective-stop-force", str(self.protective_stop_force)]
        if self.camera_file is not None:
            command += ["--camera-file", str(self.camera_file)]
        import tempfile

        # The child's log goes to a file, never to an unread pipe that
        # could fill and stall it.
        self._log = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=self._log,
            text=True,
        )
        line = self.process.stdout.readline()
        if "listening" not in line:
            self.process.kill()
            self.process.wait()
            self._log.seek(0)
            error = self._log.read()
            raise RuntimeError(f"the emulator did not start: {line}{error}")
        return self

    def kill(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def __exit__(self, *exc):
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except Exception:
                self.process.kill()
        if self.process is not None:
            self.process.stdout.close()
            self._log.close()
