"""The station's measurements: wrist force/torque, TCP pose, measured tip.

These are what the real UR5e reports, computed from the simulated world, so a
simulated log and a hardware log read alike.
"""

import math

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    LinearSystem,
    MatrixGain,
    Multiplexer,
    RandomSource,
    ZeroOrderHold,
)

from drawing_drake import frames, ports
from drawing_drake.systems.filters import first_order_low_pass
from drawing_drake.systems.tool_wear import ToolWear
from drawing_drake.systems.witness import witness_free
from drawing_drake.world import ForceSensorConfig


def add_wrist_force_sensor(
    builder, force_W, config: ForceSensorConfig, R_BW, plant_step: float
):
    """A sampled, filtered, delayed, noisy, biased and drifting wrist
    force/torque sensor, in C++ blocks.

    ``force_W`` (an output port: the force the environment applies on the
    tip, in W, N) is turned into B, held every ``config.period`` (a UR
    e-series streams at 500 Hz), low-passed at ``config.bandwidth`` (a
    discrete first-order filter at the period: the continuous filter's
    step response, one sample early), delayed by
    ``config.delay`` (whole periods), then summed with Gaussian noise (a
    ``RandomSource`` sampled at the same period, scaled per axis), the
    bias, the drift (a random walk: Gaussian steps summed every period)
    and the tare (``wrist_force_tare``, zero until ``zero_wrist_force``
    sets it). Returns the output port: [Fx, Fy, Fz, Tx, Ty, Tz], the wrench
    at the TCP in B (N, N m). The torques are noise, bias and drift alone,
    since the paper pushes at the TCP itself.

    A period no longer than ``plant_step`` (s), the discrete plant's step,
    needs no hold: the plant's state, and so the force, already changes
    only once a step, and a hold would only delay it by one. Whichever
    block samples first (hold, filter or delay) reads a discrete plant's
    force from before the plant's update at the same instant: one plant
    step older than the force of the instant, on top of ``delay``.

    The noise and drift live in the context; seed them with
    ``SetRandomContext``. The filter, delay and drift blocks are added only
    when the config asks for them, so an ideal sensor draws the same noise
    as before they existed.
    """
    period = config.period
    to_base = np.zeros((6, 3))
    to_base[:3, :] = np.asarray(
        R_BW.matrix() if hasattr(R_BW, "matrix") else R_BW
    )
    rotate = builder.AddNamedSystem("wrist_force_rotation", MatrixGain(to_base))
    builder.Connect(force_W, rotate.get_input_port())
    sampled = rotate.get_output_port()
    steps = delay_steps(config)
    # The first discrete block samples the force; each one after it reads
    # its input's value from before their shared update, a period late.
    # So the hold is only for a sensor with neither filter nor delay, and
    # a delay after the filter is one step shorter.
    sampler = config.bandwidth is not None or steps > 0
    if period > plant_step * (1 + 1e-9) and not sampler:
        hold = builder.AddNamedSystem(
            "wrist_force_hold", ZeroOrderHold(period, 6)
        )
        builder.Connect(sampled, hold.get_input_port())
        sampled = hold.get_output_port()
    if config.bandwidth is not None:
        low_pass = builder.AddNamedSystem(
            "wrist_force_low_pass",
            first_order_low_pass(config.bandwidth, period, 6),
        )
        builder.Connect(sampled, low_pass.get_input_port())
        sampled = low_pass.get_output_port()
    if steps > 0:
        if config.bandwidth is None:
            block = DiscreteTimeDelay(period, steps, 6)
        elif steps > 1:
            block = DiscreteTimeDelay(period, steps - 1, 6)
        else:
            block = ZeroOrderHold(period, 6)
        delay = builder.AddNamedSystem("wrist_force_delay", block)
        builder.Connect(sampled, delay.get_input_port())
        sampled = delay.get_output_port()
    noise = builder.AddNamedSystem(
        "wrist_force_noise",
        RandomSource(RandomDistribution.kGaussian, 6, period),
    )
    sigma = [config.force_noise] * 3 + [config.torque_noise] * 3
    scale = builder.AddNamedSystem(
        "wrist_force_noise_scale", MatrixGain(np.diag(sigma))
    )
    bias = builder.AddNamedSystem(
        "wrist_force_bias",
        ConstantVectorSource(np.asarray(config.bias, dtype=float)),
    )
    tare = builder.AddNamedSystem(
        "wrist_force_tare", ConstantVectorSource(np.zeros(6))
    )
    terms = [sampled, scale.get_output_port(), bias.get_output_port()]
    terms.append(tare.get_output_port())
    if config.force_drift > 0 or config.torque_drift > 0:
        steps_noise = builder.AddNamedSystem(
            "wrist_force_drift_steps",
            RandomSource(RandomDistribution.kGaussian, 6, period),
        )
        step_sigma = np.sqrt(period) * np.array(
            [config.force_drift] * 3 + [config.torque_drift] * 3
        )
        step_scale = builder.AddNamedSystem(
            "wrist_force_drift_scale", MatrixGain(np.diag(step_sigma))
        )
        eye = np.eye(6)
        walk = builder.AddNamedSystem(
            DRIFT, LinearSystem(eye, eye, eye, np.zeros((6, 6)), period)
        )
        builder.Connect(
            steps_noise.get_output_port(), step_scale.get_input_port()
        )
        builder.Connect(step_scale.get_output_port(), walk.get_input_port())
        terms.append(walk.get_output_port())
    total = builder.AddNamedSystem("wrist_force_sensor", Adder(len(terms), 6))
    builder.Connect(noise.get_output_port(), scale.get_input_port())
    for k, term in enumerate(terms):
        builder.Connect(term, total.get_input_port(k))
    return total.get_output_port()


#: The drift's random-walk block (its state is the drift so far).
DRIFT = "wrist_force_drift"


def delay_steps(config: ForceSensorConfig) -> int:
    """The reading delay in whole sample periods."""
    return int(round(config.delay / config.period))


def zero_wrist_force(system, context) -> np.ndarray:
    """``zero_ftsensor()`` on the simulated sensor: from now on, readings
    lose the bias and the drift so far (what a tare above the paper, with
    nothing touching, removes). ``system`` is the diagram holding the
    sensor (the station), ``context`` its context. Returns the tare
    (N, N m) set, the negative of what was removed.

    The noise of the instant is not removed: the model takes a real tare
    as averaged over enough samples to make it negligible.
    """
    offset = np.asarray(
        system.GetSubsystemByName("wrist_force_bias")
        .get_source_value(
            system.GetSubsystemByName("wrist_force_bias").GetMyContextFromRoot(
                context
            )
        )
        .value(),
        dtype=float,
    ).copy()
    if system.HasSubsystemNamed(DRIFT):
        walk = system.GetSubsystemByName(DRIFT)
        offset += (
            walk.GetMyContextFromRoot(context)
            .get_discrete_state_vector()
            .value()
        )
    tare = system.GetSubsystemByName("wrist_force_tare")
    tare.get_mutable_source_value(
        tare.GetMyMutableContextFromRoot(context)
    ).SetFromVector(-offset)
    return -offset


@witness_free
class TcpPoseSensor(LeafSystem):
    """The TCP pose as a UR controller reports it.

    .. pydrake_system::

        name: TcpPoseSensor
        input_ports:
        - body_poses
        output_ports:
        - tcp_pose

    - body_poses: the plant's output (abstract).
    - tcp_pose: [x, y, z, rx, ry, rz] of the TCP in the base frame B (m,
      rotation vector in rad).

    Args:
      tcp_frame: the TCP frame, fixed on a body.
      X_WB: the base frame in W.
    """

    def __init__(self, tcp_frame, X_WB: RigidTransform):
        super().__init__()
        self._body_index = tcp_frame.body().index()
        self._X_BodyT = tcp_frame.GetFixedPoseInBodyFrame()
        self._X_BW = X_WB.inverse()
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        # The pose alone, not the time: a read just after an update reuses
        # the value the update computed.
        self.DeclareVectorOutputPort(
            "tcp_pose",
            6,
            self._calc,
            prerequisites_of_calc={self._poses_port.ticket()},
        )

    def _calc(self, context, output) -> None:
        X_WBody = self._poses_port.Eval(context)[self._body_index]
        output.SetFromVector(
            frames.to_ur_pose(self._X_BW @ X_WBody @ self._X_BodyT)
        )


@witness_free
class MeasuredTip(LeafSystem):
    """The tip's position and normal force in P from the robot's reports.

    .. pydrake_system::

        name: MeasuredTip
        input_ports:
        - tcp_pose
        - tcp_force
        output_ports:
        - tip_position
        - normal_force
        - contact_pose

    - tcp_pose: [x, y, z, rx, ry, rz] of the TCP in B.
    - tcp_force: [Fx, Fy, Fz, Tx, Ty, Tz] on the tool at the TCP, in B.
    - tip_position: the TCP in the paper frame P (m).
    - normal_force: the force along P's z (N), positive when pressing.
    - contact_pose: [x, y, heading of the pencil's lean] in P.

    The same arithmetic serves the simulated and the hardware station.

    Args:
      X_BP: the paper frame in B.
    """

    def __init__(self, X_BP: RigidTransform):
        super().__init__()
        self._X_PB = X_BP.inverse()
        self._R_PB = self._X_PB.rotation().matrix().copy()
        self._p_PB = self._X_PB.translation().copy()
        self._normal_B = X_BP.rotation().matrix()[:, 2].copy()
        self._pose_port = self.DeclareVectorInputPort("tcp_pose", 6)
        self._force_port = self.DeclareVectorInputPort("tcp_force", 6)
        self.DeclareVectorOutputPort(
            "tip_position",
            3,
            self._calc_position,
            prerequisites_of_calc={self._pose_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "normal_force",
            1,
            self._calc_force,
            prerequisites_of_calc={self._force_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "contact_pose",
            3,
            self._calc_contact_pose,
            prerequisites_of_calc={self._pose_port.ticket()},
        )

    def _X_PT(self, context) -> RigidTransform:
        return self._X_PB @ frames.from_ur_pose(self._pose_port.Eval(context))

    def _calc_position(self, context, output) -> None:
        # The position alone needs no rotation: the estimator reads it at
        # every wear update.
        p_BT = self._pose_port.Eval(context)[:3]
        output.SetFromVector(self._R_PB @ p_BT + self._p_PB)

    def _calc_force(self, context, output) -> None:
        force = self._force_port.Eval(context)[:3]
        output.SetAtIndex(0, float(self._normal_B @ force))

    def _calc_contact_pose(self, context, output) -> None:
        X_PT = self._X_PT(context)
        p = X_PT.translation()
        output.SetFromVector([p[0], p[1], frames.lean_heading(X_PT.rotation())])


#: The tip estimator's force is low-passed with this time constant (s): a
#: UR5e's 1.75 N of noise at 500 Hz falls to about 0.4 N; 0.5 mm of travel
#: at 25 mm/s. The estimator sums it as read, unclipped (``ToolWear``'s
#: ``clip_force``).
ESTIMATOR_FORCE_TIME_CONSTANT = 0.02


def add_tip_estimator(builder, scenario, X_BP, pose, tcp_force) -> None:
    """tool.tip_state_estimated: the model's wear of the measured tip, from
    ``pose``'s ``tcp_pose`` output and the ``tcp_force`` port (both in B).

    The measured normal force is low-passed
    (``ESTIMATOR_FORCE_TIME_CONSTANT``) and wears the estimate, as read
    (unclipped: zero-mean noise adds no wear), only while the tip is at
    the planner's surface (``ToolWear``'s ``surface``).
    """
    measured = builder.AddNamedSystem("measured_tip", MeasuredTip(X_BP))
    builder.Connect(
        pose.GetOutputPort("tcp_pose"), measured.GetInputPort("tcp_pose")
    )
    builder.Connect(tcp_force, measured.GetInputPort("tcp_force"))
    estimator = builder.AddNamedSystem(
        "tip_estimator",
        ToolWear(
            scenario.tool,
            scenario.planning_model.K_d,
            scenario.simulation.wear_period,
            surface=scenario.surface_map,
            clip_force=False,
        ),
    )
    smoothed = builder.AddNamedSystem(
        "estimator_force_low_pass",
        first_order_low_pass(
            1 / (2 * math.pi * ESTIMATOR_FORCE_TIME_CONSTANT),
            scenario.simulation.time_step,
            1,
        ),
    )
    builder.Connect(
        measured.GetOutputPort("normal_force"), smoothed.get_input_port()
    )
    builder.Connect(
        smoothed.get_output_port(), estimator.GetInputPort("contact_force")
    )
    builder.Connect(
        measured.GetOutputPort("tip_position"),
        estimator.GetInputPort("tip_position"),
    )
    tip = builder.AddNamedSystem("tip_state", Multiplexer([1, 2]))
    builder.Connect(estimator.GetOutputPort("tip_depth"), tip.get_input_port(0))
    builder.Connect(
        estimator.GetOutputPort("ellipse_axes"), tip.get_input_port(1)
    )
    builder.ExportOutput(tip.get_output_port(), ports.TIP_STATE_ESTIMATED)
