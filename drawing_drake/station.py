"""MakeDrawingStation: the simulated drawing station as one Drake Diagram.

A UR5e under joint position control (finite gains, like ``servoJ``; its
weight compensated exactly, as the UR controller does with its model), a
rigid holder tilting a pencil by gamma, and a sheet of paper on a table that
pushes back on the pencil by the world's force law: through Drake's own
point contact where that realises the law (``simulation.paper_contact``),
else through ``PaperContact``'s applied force. A wrist
force/torque sensor and the TCP pose are reported as a UR controller would.
The world's ``ToolWear`` and ``Deposition`` lay graphite; a second
``ToolWear`` with the planning model's parameters estimates the tip from the
measured signals, as the hardware station does. Ports are named as
docs/design.md lays out; the ``world.*`` ports are the simulated truth and
exist only here.
"""

import copy
import dataclasses as dc
import math

import numpy as np
from pydrake.geometry import (
    MeshcatVisualizer,
    MeshcatVisualizerParams,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    Multiplexer,
    StateInterpolatorWithDiscreteDerivative,
)

from drawing_drake.lab import (
    add_paper_point_contact,
    add_table_and_paper,
    add_ur5e_with_pencil,
    register_pencil_visuals,
    remove_proximity,
    uses_point_contact,
)
from drawing_drake.measurement.photograph import CameraConfig
from drawing_drake.ports import (
    CAMERA_RGB_IMAGE,
    POSITION_COMMANDED,
    POSITION_MEASURED,
    TCP_FORCE_MEASURED,
    TCP_POSE_MEASURED,
    VELOCITY_ESTIMATED,
    WORLD_CONTACT_FORCE,
    WORLD_COVERAGE,
    WORLD_IN_CONTACT,
    WORLD_TIP_POSITION,
    WORLD_TIP_STATE,
)
from drawing_drake.scenario import Scenario, Ur5eRtdeDriver, validate_scenario
from drawing_drake.servo import latency_steps, servo_gains
from drawing_drake.systems import Deposition, ToolWear
from drawing_drake.systems.camera import CanvasCamera
from drawing_drake.systems.deposition import SpreadAxes
from drawing_drake.systems.filters import first_order_low_pass, sample_delay
from drawing_drake.systems.paper_contact import PaperContact
from drawing_drake.systems.sensors import (
    TcpPoseSensor,
    add_tip_estimator,
    add_wrist_force_sensor,
)
from drawing_drake.systems.stroke_visualizer import (
    STROKES_PATH,
    StrokeVisualizer,
)


def MakeDrawingStation(
    scenario: Scenario,
    meshcat=None,
    *,
    hardware=False,
    stroke_path: str = STROKES_PATH,
):
    """The station Diagram: simulated, or the real robot's interface.

    Args:
      scenario: the run's configuration (validated here).
      meshcat: a ``pydrake.geometry.Meshcat`` to draw in, or None (the
        hardware station draws in none).
      stroke_path: the Meshcat path the simulated station draws the
        deposited stroke at (``StrokeVisualizer``'s ``path``).
      hardware: build the hardware-interface diagram even without a
        ``!Ur5eRtdeDriver`` driver (which then fails).

    Both export ``ports.STATION_PORTS`` with the same sizes; the simulated
    one adds the world's truth (``ports.WORLD_*``).

    Raises:
      InputError: for an invalid scenario, or for hardware without a
        ``!Ur5eRtdeDriver`` driver.
    """
    validate_scenario(scenario)
    if hardware or isinstance(scenario.driver, Ur5eRtdeDriver):
        from drawing_drake.hardware.station import MakeHardwareStation

        return MakeHardwareStation(scenario)
    return MakeSimulatedStation(scenario, meshcat, stroke_path=stroke_path)


@dc.dataclass
class _World:
    """The simulated world's systems the instruments and viewer read."""

    plant: object
    tcp: object
    X_WP: RigidTransform
    contact: object  # PaperContact
    deposited_axes: object  # the output port of the deposited ellipse


def MakeSimulatedStation(
    scenario: Scenario, meshcat=None, *, stroke_path: str = STROKES_PATH
):
    """The simulated station Diagram (``scenario`` already validated): the
    arm under its servo, the world's paper, wear and graphite, and the
    instruments a lab reads; in ``meshcat``, when given, the station and
    the stroke as it is deposited (at ``stroke_path``)."""
    builder = DiagramBuilder()
    plant, scene_graph, ur5e, tcp, X_WP = _add_arm_and_paper(builder, scenario)
    _add_servo(builder, plant, ur5e, scenario)
    world = _add_world(builder, plant, tcp, X_WP, scenario)
    _add_instruments(builder, world, scenario)
    if meshcat is not None:
        _add_viewer(builder, scene_graph, meshcat, world, scenario, stroke_path)
    diagram = builder.Build()
    diagram.set_name("drawing_station")
    return diagram


def _add_arm_and_paper(builder, scenario: Scenario):
    """The plant: the UR5e with its pencil, the table and the paper, with
    the servo's gains; returns (plant, scene graph, arm, TCP, X_WP)."""
    step = scenario.simulation.time_step
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=step, discrete_contact_approximation="sap"
        ),
        builder,
    )
    plant.set_name("plant")
    ur5e, tcp = add_ur5e_with_pencil(plant, scenario)
    register_pencil_visuals(plant, scenario, tcp)
    X_WP = add_table_and_paper(plant, scenario)
    kp, kd = servo_gains(scenario)
    # Before Finalize, actuators are listed for the whole plant only.
    arm = [
        plant.get_mutable_joint_actuator(index)
        for index in plant.GetJointActuatorIndices()
        if plant.get_joint_actuator(index).model_instance() == ur5e
    ]
    for actuator, p, d in zip(arm, kp, kd, strict=True):
        actuator.set_controller_gains(PdControllerGains(p=p, d=d))
    # The UR controller compensates the arm's weight with its own model;
    # here that compensation is exact.
    plant.set_gravity_enabled(ur5e, False)
    paper_geometry = (
        add_paper_point_contact(plant, scenario, tcp, X_WP)
        if uses_point_contact(scenario)
        else ()
    )
    plant.Finalize()
    plant.SetDefaultPositions(ur5e, scenario.robot.initial_position)
    remove_proximity(plant, scene_graph, keep=paper_geometry)
    return plant, scene_graph, ur5e, tcp, X_WP


#: The servo's blocks on the command, in order: the latency's buffer and
#: the tracking bandwidth's low-pass (each only when configured), then the
#: interpolator giving the plant its desired state.
COMMAND_LATENCY = "command_latency"
COMMAND_LOW_PASS = "command_low_pass"
COMMAND_INTERPOLATOR = "command_interpolator"


def _add_servo(builder, plant, ur5e, scenario: Scenario) -> None:
    """Command -> latency (the driver's and the world's tracking_lag's) ->
    the driver's tracking low-pass -> desired state; and the measured
    joints out."""
    step = scenario.simulation.time_step
    interpolator = builder.AddNamedSystem(
        COMMAND_INTERPOLATOR,
        StateInterpolatorWithDiscreteDerivative(6, step, True),
    )
    builder.Connect(
        interpolator.get_output_port(), plant.get_desired_state_input_port(ur5e)
    )
    command_input = interpolator.get_input_port()
    if scenario.driver.bandwidth is not None:
        # Sampled with the plant, it reads the filter's value from before
        # their shared update: the continuous filter's at that instant.
        low_pass = builder.AddNamedSystem(
            COMMAND_LOW_PASS,
            first_order_low_pass(scenario.driver.bandwidth, step, 6),
        )
        builder.Connect(low_pass.get_output_port(), command_input)
        command_input = low_pass.get_input_port()
    steps = latency_steps(scenario)
    if steps > 0:
        delay = builder.AddNamedSystem(
            COMMAND_LATENCY, sample_delay(steps, step, 6)
        )
        builder.Connect(delay.get_output_port(), command_input)
        command_input = delay.get_input_port()
    builder.ExportInput(command_input, POSITION_COMMANDED)

    state = builder.AddNamedSystem("state_split", Demultiplexer([6, 6]))
    builder.Connect(plant.get_state_output_port(ur5e), state.get_input_port())
    builder.ExportOutput(state.get_output_port(0), POSITION_MEASURED)
    builder.ExportOutput(state.get_output_port(1), VELOCITY_ESTIMATED)


def start_arm_at(station, context, q) -> None:
    """The simulated arm at rest at joints ``q`` (rad) in ``context``: the
    plant there, and the servo holding it there (the interpolator, and the
    latency's buffer and the low-pass, which would otherwise start from
    zero and pull the arm towards it)."""
    q = np.asarray(q, dtype=float)
    plant = station.GetSubsystemByName("plant")
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q)
    interpolator = station.GetSubsystemByName(COMMAND_INTERPOLATOR)
    interpolator.set_initial_position(
        interpolator.GetMyMutableContextFromRoot(context), q
    )
    for name in (COMMAND_LATENCY, COMMAND_LOW_PASS):
        if station.HasSubsystemNamed(name):
            block = station.GetSubsystemByName(name)
            state = block.GetMyMutableContextFromRoot(
                context
            ).get_mutable_discrete_state_vector()
            state.SetFromVector(np.tile(q, state.size() // 6))


def _add_world(builder, plant, tcp, X_WP, scenario: Scenario) -> _World:
    """The world: the paper's push, the tip's wear and the graphite, with
    their truth exported as ``world.*``."""
    world = scenario.world
    offset = world.effects.tip_offset
    contact = builder.AddNamedSystem(
        "paper_contact",
        PaperContact(
            plant,
            tcp,
            X_WP,
            world,
            initial_depth=scenario.tool.d0
            + (0.0 if offset is None else offset.offset),
        ),
    )
    builder.Connect(
        plant.get_body_poses_output_port(), contact.GetInputPort("body_poses")
    )
    builder.Connect(
        plant.get_body_spatial_velocities_output_port(),
        contact.GetInputPort("body_spatial_velocities"),
    )
    if not uses_point_contact(scenario):
        builder.Connect(
            contact.GetOutputPort("applied_spatial_force"),
            plant.get_applied_spatial_force_input_port(),
        )
    world_wear = builder.AddNamedSystem(
        "world_tool_wear",
        ToolWear(
            scenario.tool,
            world.K_d,
            scenario.simulation.wear_period,
            wear_law=world.effects.wear_law,
            tip_offset=0.0 if offset is None else offset.offset,
            width_law="swept",
        ),
    )
    builder.Connect(
        contact.GetOutputPort("contact_force"),
        world_wear.GetInputPort("contact_force"),
    )
    builder.Connect(
        contact.GetOutputPort("tip_position"),
        world_wear.GetInputPort("tip_position"),
    )
    paper = builder.AddNamedSystem(
        "deposition",
        Deposition(scenario.deposition, scenario.simulation.deposition_period),
    )
    builder.Connect(
        contact.GetOutputPort("contact_pose"),
        paper.GetInputPort("contact_pose"),
    )
    deposited_axes = world_wear.GetOutputPort("ellipse_axes")
    if world.effects.graphite_spread is not None:
        spread = builder.AddNamedSystem(
            "graphite_spread",
            SpreadAxes(world.effects.graphite_spread.per_newton),
        )
        builder.Connect(deposited_axes, spread.GetInputPort("ellipse_axes"))
        builder.Connect(
            contact.GetOutputPort("contact_force"),
            spread.GetInputPort("contact_force"),
        )
        deposited_axes = spread.GetOutputPort("ellipse_axes")
    if world.effects.tip_recession is not None:
        builder.Connect(
            world_wear.GetOutputPort("tip_depth"),
            contact.GetInputPort("tip_depth"),
        )
    builder.Connect(deposited_axes, paper.GetInputPort("ellipse_axes"))
    builder.Connect(
        contact.GetOutputPort("in_contact"), paper.GetInputPort("in_contact")
    )
    world_tip = builder.AddNamedSystem("world_tip_state", Multiplexer([1, 2]))
    builder.Connect(
        world_wear.GetOutputPort("tip_depth"), world_tip.get_input_port(0)
    )
    builder.Connect(
        world_wear.GetOutputPort("ellipse_axes"), world_tip.get_input_port(1)
    )
    builder.ExportOutput(
        contact.GetOutputPort("contact_force"), WORLD_CONTACT_FORCE
    )
    builder.ExportOutput(contact.GetOutputPort("in_contact"), WORLD_IN_CONTACT)
    builder.ExportOutput(
        contact.GetOutputPort("tip_position"), WORLD_TIP_POSITION
    )
    builder.ExportOutput(world_tip.get_output_port(), WORLD_TIP_STATE)
    builder.ExportOutput(paper.GetOutputPort("coverage"), WORLD_COVERAGE)
    camera = builder.AddNamedSystem(
        "camera", CanvasCamera(world_camera(scenario), seed=scenario.seed)
    )
    builder.Connect(
        paper.GetOutputPort("coverage"), camera.GetInputPort("coverage")
    )
    builder.ExportOutput(camera.GetOutputPort("rgb_image"), CAMERA_RGB_IMAGE)
    return _World(plant, tcp, X_WP, contact, deposited_axes)


def _add_instruments(builder, world: _World, scenario: Scenario) -> None:
    """What the robot reports: the wrist's wrench, the TCP pose, and the
    planning model's estimate of the measured tip."""
    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    tcp_force = add_wrist_force_sensor(
        builder,
        world.contact.GetOutputPort("force_W"),
        scenario.world.force_sensor,
        X_WB.inverse().rotation(),
        scenario.simulation.time_step,
    )
    builder.ExportOutput(tcp_force, TCP_FORCE_MEASURED)
    pose = builder.AddNamedSystem(
        "tcp_pose_sensor", TcpPoseSensor(world.tcp, X_WB)
    )
    builder.Connect(
        world.plant.get_body_poses_output_port(),
        pose.GetInputPort("body_poses"),
    )
    builder.ExportOutput(pose.GetOutputPort("tcp_pose"), TCP_POSE_MEASURED)
    add_tip_estimator(
        builder, scenario, X_WB.inverse() @ world.X_WP, pose, tcp_force
    )


def _add_viewer(
    builder, scene_graph, meshcat, world: _World, scenario, stroke_path: str
):
    """The station in Meshcat, and the stroke as it is drawn."""
    if scenario.visualization.aim_camera:
        _look_at_paper(meshcat, world.X_WP, scenario.paper.size)
    params = MeshcatVisualizerParams()
    params.publish_period = scenario.visualization.publish_period
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    if not scenario.visualization.show_stroke:
        return
    strokes = builder.AddNamedSystem(
        "stroke_visualizer",
        StrokeVisualizer(
            meshcat,
            world.X_WP,
            scenario.visualization.publish_period,
            scenario.simulation.deposition_period,
            path=stroke_path,
        ),
    )
    builder.Connect(
        world.contact.GetOutputPort("contact_pose"),
        strokes.GetInputPort("contact_pose"),
    )
    builder.Connect(
        world.contact.GetOutputPort("in_contact"),
        strokes.GetInputPort("in_contact"),
    )
    builder.Connect(world.deposited_axes, strokes.GetInputPort("ellipse_axes"))


def world_camera(scenario: Scenario) -> CameraConfig:
    """The scenario's camera with the world's ``camera_bias`` applied."""
    config = copy.deepcopy(scenario.camera)
    bias = scenario.world.effects.camera_bias
    if bias is not None:
        config.blur = math.hypot(config.blur, bias.extra_blur)
        config.response_gamma = config.response_gamma * bias.response_gamma
    return config


def _look_at_paper(meshcat, X_WP, size) -> None:
    """Point Meshcat's camera at the sheet from the front, above."""
    centre = X_WP.multiply([size[0] / 2, size[1] / 2, 0.0])
    meshcat.SetCameraPose(centre + np.array([0.75, -0.85, 0.6]), centre)
