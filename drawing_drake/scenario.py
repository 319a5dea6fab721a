"""Scenario: everything a station run needs, loaded from YAML in layers.

``LoadScenario`` reads defaults, then a file, then an override string
(``--scenario-text``), each with ``yaml_load_typed``, so an unknown or
misspelt key fails loudly. The planning model's estimates (``planning_model``)
and the world's truth (``world``) are separate sections: the planner reads
only the first.
"""

import copy
import dataclasses as dc
import math
import re
from pathlib import Path

from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drawing_drake.config import (
    DEFAULT_SHEET,
    DepositionConfig,
    PlanningModelConfig,
    ToolConfig,
    validate_deposition,
    validate_tool,
)
from drawing_drake.errors import InputError
from drawing_drake.measurement.photograph import CameraConfig, validate_camera
from drawing_drake.measurement.widths import METHODS as WIDTH_METHODS
from drawing_drake.planning.ocp_problem import PlannerConfig, validate_planner
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.ranges import Range, check_ranges, table
from drawing_drake.world import (
    WorldConfig,
    point_contact_cannot_realise,
)
from drawing_drake.yaml_input import (
    find_field,
    load_typed,
    location,
    read_yaml_text,
)

#: Elbow up, wrist down, tool0's z at the table (rad).
HOME = [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0]


def _transform(xyz, rpy_deg=(0.0, 0.0, 0.0)) -> Transform:
    text = f"translation: {list(xyz)}\nrotation: !Rpy {{deg: {list(rpy_deg)}}}"
    return yaml_load_typed(schema=Transform, data=text)


@dc.dataclass(kw_only=True)
class Ur5eSimDriver:
    """The simulated UR5e: joint position control like ``servoJ``.

    A command is delayed by ``latency``, low-passed at ``bandwidth``, and
    followed by the joints' PD gains (``drawing_drake.servo``). The
    defaults are what servoJ gives on a UR5e with the hardware driver's
    lookahead_time 0.1 s and gain 300: ``models/scenarios/arms/
    ur5e_servoj.yaml`` states them with each figure's source, and
    ``arms/ideal.yaml`` is the ideal servo of the project's first figures.
    """

    # Joint stiffness (N m/rad) per joint, shoulder pan to wrist 3.
    kp: list[float] = dc.field(
        default_factory=lambda: [2.0e4, 2.0e4, 1.0e4, 2.0e3, 2.0e3, 2.0e3]
    )
    # Joint damping (N m s/rad).
    kd: list[float] = dc.field(
        default_factory=lambda: [400.0, 400.0, 200.0, 20.0, 20.0, 20.0]
    )
    # Command latency (s), >= 0: from the command to the servo acting on
    # it, rounded to whole plant steps (simulation.time_step). The world's
    # tracking_lag latency adds to it. servoJ's: the RTDE link's 2 cycles.
    latency: float = 0.004
    # Tracking bandwidth (Hz): a first-order low-pass on the commanded
    # joint positions, sampled at the plant's step (its step response
    # reaches 63 % after 1 / (2 pi bandwidth)); null for none. servoJ's:
    # its ramp lag of lookahead_time = 0.1 s, as 1 / (2 pi 0.1 s). The run
    # cancels it with motion.command_feedforward.
    bandwidth: float | None = 1.5915494
    # Tip stiffness (N/m) along the paper's normal, at the middle of the
    # sheet (servo.drawing_pose): kp is scaled uniformly (kd by the square
    # root) to give it; null keeps kp as given. The world's tracking_lag
    # gain_scale scales it further. servoJ's: 50 kN/m, assumed (UR publish
    # none; the default gains give 37-58 kN/m).
    tip_stiffness: float | None = 5.0e4


SIM_DRIVER_RANGES = table(
    Ur5eSimDriver,
    {
        "kp": Range(length=6, gt=0, unit="N m/rad"),
        "kd": Range(length=6, gt=0, unit="N m s/rad"),
        "latency": Range(ge=0, le=0.5, unit="s"),
        "bandwidth": Range(gt=0, le=250, optional=True, unit="Hz"),
        "tip_stiffness": Range(
            gt=0, optional=True, unit="N/m", note="along the paper's normal"
        ),
    },
)


@dc.dataclass(kw_only=True)
class Ur5eRtdeDriver:
    """A real UR5e over RTDE: the hardware-interface station
    (``drawing_drake.hardware``)."""

    # Robot controller address (the emulator listens on 127.0.0.1).
    robot_ip: str = "192.168.1.10"
    # Control loop rate (Hz): 500 for e-series, 125 for CB-series.
    control_rate: float = 500.0
    # servoJ lookahead time (s), in [0.03, 0.2].
    lookahead_time: float = 0.1
    # servoJ gain, in [100, 2000].
    gain: float = 300.0
    # How joint commands reach the controller: "servo_loop", the project's
    # URScript servo loop over RTDE input registers, or "ur_rtde", ur_rtde's
    # RTDEControlInterface (its own control script; servoJ).
    command_interface: str = "servo_loop"
    # The host's silence (s) after which the controller stops the arm.
    watchdog: float = 0.1
    # The TCP set on the controller, as a UR pose [x, y, z, rx, ry, rz] in
    # tool0 (m, rad); null for the pencil's tip as the holder and the
    # tool's gamma place it. The station's IK and tip pose always use the
    # holder's tip; the controller's TCP only shows on its pendant.
    tcp_offset: list[float] | None = None
    # Payload mass (kg) and centre of mass in tool0 (m): the holder and
    # pencil, set on the controller before moving.
    payload: float = 0.15
    payload_cog: list[float] = dc.field(
        default_factory=lambda: [0.0, 0.0, 0.05]
    )
    # Normal force (N) that stops the motion at once: the rigid mount makes
    # excess force a hard limit.
    force_limit: float = 6.0
    # The limit applies to the normal force low-passed (first order) with
    # this time constant (s). The UR5e's own sensor reads each sample to
    # +-3.5 N (its datasheet's precision), so one sample past the limit is
    # noise: 0.05 s at 500 Hz takes 1.75 N of white noise to 0.25 N (0.02
    # s left 0.39 N, and the noise's peaks tripped 6 N on a stroke pressing
    # 4-5 N) and delays a real force's crossing by about 0.05 s. 0 checks
    # each sample.
    force_limit_time_constant: float = 0.05
    # The workspace a plan must stay in: the sheet, grown by this margin
    # (m), and from this far below the surface to this far above (m).
    workspace_margin: float = 0.01
    workspace_depth: float = 0.004
    workspace_height: float = 0.05
    # Largest tip speed (m/s) and joint speed (rad/s) a plan may ask for.
    max_tip_speed: float = 0.1
    max_joint_speed: float = 2.5
    # The camera: an OpenCV VideoCapture device (an index such as "0", a
    # /dev/video path, a URL or an image file), its resolution [width,
    # height] (pixels), and a locked exposure (the device's units), or
    # null for automatic.
    camera_device: str = "0"
    camera_resolution: list[int] = dc.field(
        default_factory=lambda: [3840, 2160]
    )
    camera_exposure: float | None = None
    # Wait this long (s) after the lift-off before photographing.
    camera_settle: float = 1.0
    # A camera.yaml from ``camera calibrate --board`` whose lens (K and
    # distortion) the runs use, or null for a camera without distortion. A
    # wide webcam (the paper's Brio) needs it: a homography alone reads its
    # widths wrong by up to a pixel and misses lines. The homography is
    # found again on a frame before the first stroke, through this lens,
    # since the sheet may have moved since the calibration.
    camera_lens: str | None = None


#: That robot_ip is not empty is checked in validate_rtde_driver.
RTDE_DRIVER_RANGES = table(
    Ur5eRtdeDriver,
    {
        "control_rate": Range(ge=1, le=1000, unit="Hz"),
        "lookahead_time": Range(
            ge=0.03, le=0.2, unit="s", note="servoJ's range"
        ),
        "gain": Range(ge=100, le=2000, note="servoJ's range"),
        "command_interface": Range(choices=("servo_loop", "ur_rtde")),
        "watchdog": Range(ge=0.004, le=1, unit="s"),
        "tcp_offset": Range(
            length=6,
            optional=True,
            note="a UR pose [x, y, z, rx, ry, rz] in tool0 (m, rad)",
        ),
        "payload": Range(ge=0, le=5, unit="kg", note="the UR5e's"),
        "payload_cog": Range(length=3, unit="m", note="[x, y, z] in tool0"),
        "force_limit": Range(gt=0, le=50, unit="N"),
        "force_limit_time_constant": Range(ge=0, le=0.5, unit="s"),
        "workspace_margin": Range(ge=0, le=0.1, unit="m"),
        "workspace_depth": Range(gt=0, le=0.02, unit="m"),
        "workspace_height": Range(gt=0, le=0.5, unit="m"),
        "max_tip_speed": Range(gt=0, le=0.5, unit="m/s"),
        "max_joint_speed": Range(gt=0, le=3.14, unit="rad/s"),
        "camera_resolution": Range(
            length=2, integer=True, gt=0, unit="pixels", note="[width, height]"
        ),
        "camera_exposure": Range(optional=True),
        "camera_settle": Range(ge=0, le=30, unit="s"),
    },
)


@dc.dataclass(kw_only=True)
class RobotConfig:
    """Where the UR5e stands and how it starts."""

    # URDF of the arm.
    model: str = "package://drawing_drake/ur5e/ur5e.urdf"
    # The controller's base frame B in the world W.
    X_WB: Transform = dc.field(default_factory=lambda: _transform([0, 0, 0]))
    # Joint positions at the start of a run (rad).
    initial_position: list[float] = dc.field(default_factory=lambda: list(HOME))
    # Where a run returns to (motion.return_to_start; rad); null:
    # initial_position. A drawing's paths start where the last one ended,
    # with this the drawing's initial_position.
    home_position: list[float] | None = None


ROBOT_RANGES = table(
    RobotConfig,
    {
        "initial_position": Range(length=6, unit="rad", note="joint angles"),
        "home_position": Range(
            length=6, unit="rad", note="joint angles", optional=True
        ),
    },
)


@dc.dataclass(kw_only=True)
class HolderConfig:
    """The rigid pencil holder on tool0; it tilts the pencil by tool.gamma."""

    # From tool0 along its z axis to the pencil's pivot (m).
    mount_length: float = 0.05
    # From the pivot along the pencil to its sharpened tip, the TCP (m).
    pencil_length: float = 0.10
    # Holder and pencil mass (kg).
    mass: float = 0.3


HOLDER_RANGES = table(
    HolderConfig,
    {
        "mount_length": Range(gt=0, unit="m"),
        "pencil_length": Range(gt=0, unit="m"),
        "mass": Range(gt=0, unit="kg"),
    },
)


@dc.dataclass(kw_only=True)
class PaperConfig:
    """The sheet on the table."""

    # Paper frame P in W: origin at the lower-left corner, z out of the
    # paper; z = 0 in P is the nominal surface.
    X_WP: Transform = dc.field(
        default_factory=lambda: _transform([-0.55, -0.25, 0.0])
    )
    # Sheet size [along x, along y] (m).
    size: list[float] = dc.field(default_factory=lambda: list(DEFAULT_SHEET))


PAPER_RANGES = table(
    PaperConfig,
    {"size": Range(length=2, gt=0, unit="m", note="[along x, along y]")},
)


@dc.dataclass(kw_only=True)
class MotionConfig:
    """How a run approaches, touches down and lifts off around a plan."""

    # Joint-space move from the initial position to above the first sample
    # (s).
    approach_time: float = 1.5
    # Straight descent from hover to the plan's first sample (s).
    touch_down_time: float = 0.4
    # Straight lift to hover after the last sample (s).
    lift_off_time: float = 0.4
    # Height above the first and last samples to hover at (m).
    hover_height: float = 0.01
    # Zero the wrist force sensor (``zero_ftsensor()``) at the hover, just
    # before the touch-down, as a careful lab does before reading it: on
    # hardware the servo loop calls it, in simulation the run removes the
    # sensor's bias and drift so far at the same moment.
    zero_force_sensor: bool = True
    # Velocity feedforward (s): each joint command is the plan's joints q
    # plus this time T times their velocity, q + T dq/dt, which cancels a
    # first-order lag of time constant T. servoJ follows a ramp its
    # lookahead_time behind (docs/hardware.md): uncorrected, that draws a
    # stroke 2.5 mm behind at 25 mm/s, rounds its corners and lifts off
    # before its end. null: the simulated driver's modelled lag,
    # ``servo.command_lag`` (1 / (2 pi bandwidth); 0 without a low-pass);
    # 0 on hardware, whose lag is the lab's to measure.
    command_feedforward: float | None = None
    # End the run back at robot.home_position (or initial_position): null
    # on a robot (!Ur5eRtdeDriver: the next run finds the arm where this
    # one left it), false in simulation (every run starts afresh). A
    # drawing on a robot returns after its last path and before each
    # re-sharpening only.
    return_to_start: bool | None = None


MOTION_RANGES = table(
    MotionConfig,
    {
        "command_feedforward": Range(ge=0, le=0.5, optional=True, unit="s"),
        "approach_time": Range(gt=0, unit="s"),
        "touch_down_time": Range(gt=0, unit="s"),
        "lift_off_time": Range(gt=0, unit="s"),
        "hover_height": Range(gt=0, lt=0.2, unit="m"),
    },
)


#: SimulationConfig.paper_contact's choices.
PAPER_CONTACT_CHOICES = ("auto", "point_contact", "applied_force")


@dc.dataclass(kw_only=True)
class SimulationConfig:
    """Time steps of the simulated station."""

    # MultibodyPlant step (s): a UR e-series 500 Hz loop.
    time_step: float = 0.002
    # ToolWear update period (s), of the world's tip and of the estimate;
    # the planning model's dt, so both wear as the model discretizes it.
    wear_period: float = 0.008
    # Deposition update period (s).
    deposition_period: float = 0.008
    # How the paper pushes back on the plant: "point_contact" is Drake's
    # compliant point contact (solved in the plant's C++, and faster; see
    # docs/performance.md), which realises a linear law on a flat
    # paper with no tip recession; "applied_force" is PaperContact's force,
    # by any law of the world; "auto" takes point_contact wherever it
    # realises the world.
    paper_contact: str = "auto"


#: point_contact on a world it cannot realise is refused in
#: validate_scenario.
SIMULATION_RANGES = table(
    SimulationConfig,
    {
        "time_step": Range(gt=0, unit="s"),
        "wear_period": Range(gt=0, unit="s"),
        "deposition_period": Range(gt=0, unit="s"),
        "paper_contact": Range(choices=PAPER_CONTACT_CHOICES),
    },
)


@dc.dataclass(kw_only=True)
class VisualizationConfig:
    """Meshcat."""

    # Meshcat publish period (s).
    publish_period: float = 0.04
    # Draw the deposited stroke on the paper as it appears.
    show_stroke: bool = True
    # Point Meshcat's camera at the sheet when the station is built (a
    # drawing does so for its first path only, leaving the view to you).
    aim_camera: bool = True


VISUALIZATION_RANGES = table(
    VisualizationConfig, {"publish_period": Range(gt=0, unit="s")}
)


@dc.dataclass(kw_only=True)
class MeasurementConfig:
    """How a run measures the widths in its photograph."""

    # "subpixel": grey-level profiles across the path, each edge at its
    # half-way grey; "contour": the paper's pipeline, an Otsu threshold and
    # the stroke's contour (docs/measurement.md).
    method: str = "subpixel"


MEASUREMENT_RANGES = table(
    MeasurementConfig, {"method": Range(choices=WIDTH_METHODS)}
)


@dc.dataclass(kw_only=True)
class Scenario:
    """A station run: robot, tool, paper, models, world and drivers."""

    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    tool: ToolConfig = dc.field(default_factory=ToolConfig)
    holder: HolderConfig = dc.field(default_factory=HolderConfig)
    paper: PaperConfig = dc.field(default_factory=PaperConfig)
    # The planning model's estimates: what the planner believes.
    planning_model: PlanningModelConfig = dc.field(
        default_factory=PlanningModelConfig
    )
    # The planner's surface map z_ref(x, y): flat until one is fitted.
    surface_map: SurfaceMap = dc.field(default_factory=SurfaceMap)
    # The stroke planner's weights, bounds and solver.
    planner: PlannerConfig = dc.field(default_factory=PlannerConfig)
    # The world's truth and effects: what the robot meets.
    world: WorldConfig = dc.field(default_factory=WorldConfig)
    driver: Ur5eSimDriver | Ur5eRtdeDriver = dc.field(
        default_factory=Ur5eSimDriver
    )
    deposition: DepositionConfig = dc.field(default_factory=DepositionConfig)
    # The camera over the paper (the world's camera_bias effect adds to it).
    camera: CameraConfig = dc.field(default_factory=CameraConfig)
    motion: MotionConfig = dc.field(default_factory=MotionConfig)
    # How the run measures widths in the photograph.
    measurement: MeasurementConfig = dc.field(default_factory=MeasurementConfig)
    simulation: SimulationConfig = dc.field(default_factory=SimulationConfig)
    visualization: VisualizationConfig = dc.field(
        default_factory=VisualizationConfig
    )
    # Seed of the world's noise.
    seed: int = 0


#: The sections' tables are their classes'.
SCENARIO_RANGES = table(
    Scenario,
    {
        "seed": Range(
            integer=True, ge=0, lt=2**32, note="the world's noise seed"
        ),
    },
)


def LoadScenario(
    *,
    filename=None,
    scenario_text: str | None = None,
    defaults: Scenario | None = None,
) -> Scenario:
    """Defaults, then ``filename``, then ``scenario_text``; validated.

    A layer with no YAML document (an empty file, blank or comment-only
    text) changes nothing. Every field's range is checked here, once the
    layers are merged.

    Raises:
      InputError: one line, ``scenario FILE:line:column: ...`` or
        ``--scenario-text:line:column: ...``, naming the field, its value
        and what would be valid (a range error names where the field was
        last set; without a location it was a default or set in code).
    """
    result = copy.deepcopy(defaults) if defaults is not None else Scenario()
    layers = []
    if filename is not None:
        source = f"scenario {Path(filename)}"
        text = read_yaml_text(Path(filename), InputError, "scenario")
        result, root = load_typed(Scenario, text, source, defaults=result)
        layers.append((source, root))
    if scenario_text:
        source = "--scenario-text"
        result, root = load_typed(
            Scenario, scenario_text, source, defaults=result
        )
        layers.append((source, root))
    try:
        validate_scenario(result)
    except InputError as error:
        raise InputError(_where_set(str(error), layers)) from None
    return result


def _where_set(message: str, layers) -> str:
    """``message`` (a validation error "field = value: ...") prefixed with
    where the field was last set: the override text, the file, or the
    defaults."""
    match = re.match(r"([\w.\[\]]+) = ", message)
    if match:
        for source, root in reversed(layers):
            node = find_field(root, match.group(1))
            if node is not None:
                return f"{location(source, node)}: {message}"
    return f"scenario field {message}" if match else f"scenario: {message}"


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML that ``LoadScenario`` reads back.

    Drake's YAML writer leaves out an optional field that is null, and a
    reader then takes its default: for the simulated driver's
    ``bandwidth`` and ``tip_stiffness``, whose defaults are servoJ's
    figures, that would turn the ideal servo into servoJ's. Those nulls
    are written out.
    """
    text = yaml_dump_typed(scenario)
    driver = scenario.driver
    if not isinstance(driver, Ur5eSimDriver):
        return text
    defaults = Ur5eSimDriver()
    nulls = [
        f"  {f.name}: null"
        for f in dc.fields(driver)
        if getattr(driver, f.name) is None
        and getattr(defaults, f.name) is not None
    ]
    if not nulls:
        return text
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("driver:"))
    if lines[k].strip() != "driver:":
        # An inline mapping: every field of the driver is on this line.
        raise AssertionError(f"unexpected driver YAML: {lines[k]!r}")
    lines[k + 1 : k + 1] = nulls
    return "\n".join(lines) + "\n"


def validate_scenario(scenario: Scenario) -> None:
    """Raise InputError naming the first field out of range."""
    check_ranges(scenario)
    validate_tool(scenario.tool)
    validate_camera(scenario.camera)
    validate_planner(scenario.planner)
    validate_deposition(scenario.deposition)
    if isinstance(scenario.driver, Ur5eRtdeDriver):
        validate_rtde_driver(scenario.driver)
    if scenario.simulation.paper_contact == "point_contact":
        why_not = point_contact_cannot_realise(scenario.world)
        if why_not is not None:
            raise InputError(
                "simulation.paper_contact = 'point_contact': Drake's point "
                f"contact cannot realise this world ({why_not}); use "
                "'applied_force' or 'auto'."
            )


def validate_planning_model(model: PlanningModelConfig) -> None:
    """Raise InputError naming the first ``planning_model`` field out of
    range (the planner adds its own needs, such as theta < 0)."""
    check_ranges(model, "planning_model")


def validate_rtde_driver(driver: Ur5eRtdeDriver) -> None:
    """Raise InputError naming the first ``driver`` field out of range."""
    check_ranges(driver, "driver")
    if not driver.robot_ip.strip():
        raise InputError("driver.robot_ip is empty: give the robot's address.")
