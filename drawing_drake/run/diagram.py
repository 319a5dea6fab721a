"""The run diagram: plan commands, station, width measurement, logger."""

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from drawing_drake import ports
from drawing_drake.systems.camera import WidthMeasurement

#: What a run logs at each plan sample, where its station has the port:
#: the run's names for them and the station's output ports.
LOGGED = {
    "pose": ports.TCP_POSE_MEASURED,
    "wrench": ports.TCP_FORCE_MEASURED,
    "estimated": ports.TIP_STATE_ESTIMATED,
    "true_force": ports.WORLD_CONTACT_FORCE,
    "true_tip": ports.WORLD_TIP_STATE,
    "true_position": ports.WORLD_TIP_POSITION,
}


@dc.dataclass
class RunDiagram:
    """The built diagram and the parts the loop reads.

    Attributes:
      diagram: the whole run.
      station: the station subsystem ("station").
      measurement: the ``WidthMeasurement`` ("width_measurement"), or None
        without a reference.
      logged: ``LOGGED``'s keys the station has, in log order, with their
        sizes.
      sink: the ``VectorLogSink`` of the logged ports.
      epsilon: how long after each sample its outputs are read (s).
    """

    diagram: object
    station: object
    measurement: object
    logged: dict
    sink: object
    epsilon: float


def build_run_diagram(
    station_diagram,
    trajectory,
    reference=None,
    H_paper_from_image=None,
    lens=None,
    method="subpixel",
    feedforward: float = 0.0,
    replanner=None,
) -> RunDiagram:
    """The run around ``station_diagram``, commanding ``trajectory``'s
    joints q plus ``feedforward`` (s) times their velocity; with a
    ``reference`` and its camera calibration, the widths are measured in
    the station's ``camera.rgb_image`` by ``method``
    (``measurement.widths.METHODS``). With a ``replanner`` (a
    ``StrokeReplanner`` for ``trajectory``, feedforward its own), it
    commands the joints instead, from the station's measured TCP pose,
    wrench and tip estimate: the stroke closed loop."""
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", station_diagram)
    measurement = None
    if reference is not None:
        measurement = builder.AddNamedSystem(
            "width_measurement",
            WidthMeasurement(
                reference, H_paper_from_image, method=method, lens=lens
            ),
        )
        builder.Connect(
            station.GetOutputPort(ports.CAMERA_RGB_IMAGE),
            measurement.GetInputPort("rgb_image"),
        )
    joints = PiecewisePolynomial.FirstOrderHold(trajectory.t, trajectory.q.T)
    if replanner is not None:
        commands = builder.AddNamedSystem("stroke_replanner", replanner)
        for name in (
            ports.TCP_POSE_MEASURED,
            ports.TCP_FORCE_MEASURED,
            ports.TIP_STATE_ESTIMATED,
        ):
            builder.Connect(
                station.GetOutputPort(name),
                replanner.GetInputPort(name.split(".", 1)[1]),
            )
    elif feedforward > 0:
        source = builder.AddNamedSystem(
            "joints", TrajectorySource(joints, output_derivative_order=1)
        )
        eye = np.eye(joints.rows())
        commands = builder.AddNamedSystem(
            "commands", MatrixGain(np.hstack([eye, feedforward * eye]))
        )
        builder.Connect(source.get_output_port(), commands.get_input_port())
    else:
        commands = builder.AddNamedSystem("commands", TrajectorySource(joints))
    command = (
        commands.get_output_port()
        if replanner is None
        else replanner.GetOutputPort("position_commanded")
    )
    builder.Connect(command, station.GetInputPort(ports.POSITION_COMMANDED))
    logged = {
        key: station.GetOutputPort(name).size()
        for key, name in LOGGED.items()
        if station.HasOutputPort(name)
    }
    # Each sample's outputs just after its updates, at t + epsilon, as the
    # real robot's loop reads them.
    epsilon = 1e-3 * trajectory.dt
    sink = _log_every_sample(
        builder,
        [station.GetOutputPort(LOGGED[key]) for key in logged],
        trajectory.dt,
        epsilon,
    )
    return RunDiagram(
        builder.Build(), station, measurement, logged, sink, epsilon
    )


def _log_every_sample(builder, logged_ports, dt: float, delay: float):
    """Log ``logged_ports`` at ``delay`` after each multiple of ``dt`` (s),
    in C++.

    The ports are concatenated, held by a zero-order hold sampling at
    k dt + delay, and the hold is logged at (k + 1) dt: the log's entry at
    (k + 1) dt is the ports as they were at k dt + delay.
    """
    mux = builder.AddNamedSystem(
        "log_mux", Multiplexer([port.size() for port in logged_ports])
    )
    for i, port in enumerate(logged_ports):
        builder.Connect(port, mux.get_input_port(i))
    hold = builder.AddNamedSystem(
        "log_hold",
        ZeroOrderHold(dt, mux.get_output_port().size(), offset_sec=delay),
    )
    builder.Connect(mux.get_output_port(), hold.get_input_port())
    return LogVectorOutput(hold.get_output_port(), builder, dt)


def logged_samples(run: RunDiagram, context, times, dt: float) -> dict:
    """The logged ports at the sample ``times`` that the log reached:
    ``run.logged``'s keys to (k, size) arrays, k the samples reached."""
    log = run.sink.FindLog(context)
    logged_times = log.sample_times()
    if not len(logged_times):
        return {key: np.zeros((0, n)) for key, n in run.logged.items()}
    index = np.searchsorted(logged_times, times + dt - 0.25 * dt)
    reached = index < len(logged_times)
    reached &= np.isclose(
        logged_times[np.minimum(index, len(logged_times) - 1)],
        times + dt,
        rtol=0,
        atol=0.25 * dt,
    )
    count = int(np.argmin(reached)) if not reached.all() else len(times)
    data = log.data()[:, index[:count]].T
    sizes = list(run.logged.values())
    blocks = np.split(data, np.cumsum(sizes)[:-1], axis=1)
    return {
        key: block.copy() for key, block in zip(run.logged, blocks, strict=True)
    }
