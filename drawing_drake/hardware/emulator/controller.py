"""The loopback controller: the arm, its control loop, and the servers on
their ports (RTDE, dashboard, scripts), with their threads and sockets."""

import socket
import sys
import threading

from drawing_drake.hardware import clock
from drawing_drake.hardware.emulator import urscript
from drawing_drake.hardware.emulator.dashboard import serve_dashboard
from drawing_drake.hardware.emulator.registers import Registers
from drawing_drake.hardware.emulator.rtde_server import RtdeServer

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
SCRIPT_PORTS = (30001, 30002, 30003)


class UrControllerEmulator:
    """The loopback controller; use as a context manager, or ``start`` and
    ``stop``. ``kill`` drops every connection at once, as a controller that
    loses power or network does. ``scripts`` keeps every program sent;
    ``program`` is the last one understood (``urscript``). ``fault`` says
    why the control loop failed (the emulated arm raised), or is None:
    the running program is then stopped, as a real controller's fault
    stops it, and the arm no longer moves.
    """

    def __init__(self, arm, *, host="127.0.0.1", rate=500.0, camera_file=None):
        self.arm = arm
        self.host = host
        self.rate = rate
        self.camera_file = camera_file
        self.scripts = []
        self.program = None
        self.fault = None
        self.registers = Registers()
        self._stop = threading.Event()
        self._threads = []
        self._servers = []
        self._connections = set()
        self._lock = threading.Lock()
        self._rtde = RtdeServer(
            arm,
            self.registers,
            rate=rate,
            stopping=self._stop,
            spawn=self._thread,
        )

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
        self._serve(RTDE_PORT, self._rtde.session)
        self._serve(DASHBOARD_PORT, self._dashboard_session)
        for port in SCRIPT_PORTS:
            self._serve(port, self._script_session)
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

    # --- Programs ---

    def run_script(self, text: str) -> None:
        """A URScript program arrived: keep it, and run it if understood."""
        self.scripts.append(text)
        program = urscript.program_for(text, self.arm, self.registers)
        if program is not None:
            self.program = program
            program.start()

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
        running = [self.arm.running]

        def step():
            if self.fault is not None:
                return False
            program = self.program
            try:
                if program is not None and self.arm.running:
                    program.step(period, self.registers.inputs())
                self.arm.step(period)
            except Exception as error:  # The emulated arm, whatever it is.
                self.fault = f"{type(error).__name__}: {error}"
                self.arm.stop(f"emulator fault: {self.fault}")
                print(
                    f"emulator: the control loop failed ({self.fault}); "
                    "the program is stopped and the arm no longer moves",
                    file=sys.stderr,
                    flush=True,
                )
                return False
            now = self.arm.running
            ended = running[0] and not now
            running[0] = now
            if ended:
                # A program ended: the camera sees the stroke.
                self.write_photograph()
            return ended

        clock.every(period, step, lambda: not self._stop.is_set())

    # --- Sessions ---

    def _dashboard_session(self, connection) -> None:
        serve_dashboard(connection, self.arm, self._stop)

    def _script_session(self, connection) -> None:
        urscript.receive_scripts(connection, self._stop, self.run_script)

    # --- Sockets and threads ---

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


def _close(connection) -> None:
    try:
        connection.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    connection.close()
