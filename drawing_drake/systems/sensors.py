"""The station's measurements: wrist force/torque, TCP pose, measured tip.

These are what the real UR5e reports, computed from the simulated world, so a
simulated log and a hardware log read alike.
"""

import functools

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drawing_drake import frames
from drawing_drake.world import ForceSensorConfig

_BLOCK = 256


@functools.lru_cache(maxsize=8)
def _noise_block(seed: int, block: int) -> np.ndarray:
    """Normal noise (256, 6) of samples block * 256 to block * 256 + 255."""
    rng = np.random.default_rng([seed, block])
    noise = rng.standard_normal((_BLOCK, 6))
    noise.flags.writeable = False
    return noise


class WristForceSensor(LeafSystem):
    """A sampled, noisy, biased wrist force/torque sensor.

    .. pydrake_system::

        name: WristForceSensor
        input_ports:
        - force_W
        output_ports:
        - tcp_force

    - force_W: the force the environment applies on the tip, in W (N).
    - tcp_force: [Fx, Fy, Fz, Tx, Ty, Tz], that wrench at the TCP expressed
      in the base frame B (N, N m), plus white noise and the configured
      bias, held between samples.

    The noise of sample k is a pure function of (seed, k) (``_noise``), so
    it lives in no member variable and replays exactly.

    Args:
      config: noise, bias and sample period.
      R_BW: the world's orientation in B.
      seed: the noise seed.
    """

    def __init__(self, config: ForceSensorConfig, R_BW, seed: int = 0):
        super().__init__()
        self._R_BW = np.asarray(
            R_BW.matrix() if hasattr(R_BW, "matrix") else R_BW
        )
        self._period = config.period
        self._sigma = np.array(
            [config.force_noise] * 3 + [config.torque_noise] * 3
        )
        self._bias = np.asarray(config.bias, dtype=float)
        self._seed = int(seed)
        self._force_port = self.DeclareVectorInputPort("force_W", 3)
        state = self.DeclareDiscreteState(6)
        self.DeclarePeriodicDiscreteUpdateEvent(
            config.period, 0.0, self._sample
        )
        self.DeclareStateOutputPort("tcp_force", state)

    def _sample(self, context, discrete_state) -> None:
        k = int(round(context.get_time() / self._period))
        block, row = divmod(k, _BLOCK)
        noise = _noise_block(self._seed, block)[row]
        wrench = np.zeros(6)
        wrench[:3] = self._R_BW @ self._force_port.Eval(context)
        discrete_state.get_mutable_vector(0).SetFromVector(
            wrench + self._bias + self._sigma * noise
        )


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
        self.DeclareVectorOutputPort("tcp_pose", 6, self._calc)

    def _calc(self, context, output) -> None:
        X_WBody = self._poses_port.Eval(context)[self._body_index]
        output.SetFromVector(
            frames.to_ur_pose(self._X_BW @ X_WBody @ self._X_BodyT)
        )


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
        self._normal_B = X_BP.rotation().matrix()[:, 2].copy()
        self._pose_port = self.DeclareVectorInputPort("tcp_pose", 6)
        self._force_port = self.DeclareVectorInputPort("tcp_force", 6)
        self.DeclareVectorOutputPort(
            "tip_position",
            3,
            lambda c, o: o.SetFromVector(self._X_PT(c).translation()),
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

    def _calc_force(self, context, output) -> None:
        force = self._force_port.Eval(context)[:3]
        output.SetAtIndex(0, float(self._normal_B @ force))

    def _calc_contact_pose(self, context, output) -> None:
        X_PT = self._X_PT(context)
        p = X_PT.translation()
        output.SetFromVector([p[0], p[1], frames.lean_heading(X_PT.rotation())])
