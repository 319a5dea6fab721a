"""ToolWear: the pencil tip's depth d, worn by force and travel."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drawing_drake import tool
from drawing_drake.config import (
    ToolConfig,
    WearLawConfig,
    validate_tool,
    validate_wear_law,
)
from drawing_drake.errors import InputError
from drawing_drake.systems.witness import witness_free

#: Width laws the ``width`` output can follow.
WIDTH_LAWS = ("paper", "swept")

# The memory state's layout: the last update's position and force.
_X, _Y, _FORCE, _HAS_PREVIOUS = range(4)


@witness_free
class ToolWear(LeafSystem):
    """The tip's wear state, updated every ``period`` seconds.

    .. pydrake_system::

        name: ToolWear
        input_ports:
        - contact_force
        - tip_position
        - psi
        output_ports:
        - tip_depth
        - ellipse_axes
        - width

    - contact_force: normal force of the tip on the paper (N), >= 0 (negative
      values read as no contact).
    - tip_position: tip position p_PT in the paper frame P (m), size 3; only
      x and y wear the tip.
    - psi: angle from the ellipse's projected minor axis to the stroke
      tangent (rad), size 1; used by ``width`` only.
    - tip_depth: d, depth of the paper plane below the cone apex (m), size 1.
    - ellipse_axes: [alpha, beta], full major and minor axes (m).
    - width: deposition width across the tangent (m), by ``width_law``.

    At each update ``d <- wear_step(d, F_prev, |xy - xy_prev|, K_d, ...)``,
    which is the paper's ``d(t+1) = d(t) + K_d F(t) |xy(t+1) - xy(t)|``: the
    force at the start of a segment wears the tip along it. The first update
    only records the position. Outputs depend on the state (and ``width`` on
    ``psi``), never on force or position, so the system has no feedthrough
    from them and closes no algebraic loop.

    Args:
      tool: cone slope, tilt and the nominal sharpened depth d0.
      K_d: wear coefficient (1/N).
      period: update period (s).
      wear_law: the world's wear law; the default is the paper's.
      tip_offset: true initial depth minus ``tool.d0`` (m), docs/design.md's
        ``tip_offset`` effect; 0 by default.
      width_law: "paper" for max(alpha cos psi, beta sin psi), "swept" for
        the ellipse's exact extent.
      surface: for an estimator reading a measured force, the planner's
        surface map: the force wears the tip only while the tip is less
        than ``contact_margin`` (m) above it, so that a sensor's noise and
        bias off the paper (1.75 N and up to 4 N on a UR5e) wear nothing.
        None (the world's own tip, whose force is the true contact's) for
        no gate.
      clip_force: read a negative force as none (the world's tip). An
        estimator of the paper's linear law sums a measured force as read
        (``clip_force=False``): clipping a sensor's zero-mean noise adds
        wear (0.08 N at a 0.2 N press under the UR5e's low-passed 0.4 N,
        3-4 um of d over the paper's first leg).
    """

    def __init__(
        self,
        tool_config: ToolConfig,
        K_d: float,
        period: float,
        *,
        wear_law: WearLawConfig | None = None,
        tip_offset: float = 0.0,
        width_law: str = "paper",
        surface=None,
        contact_margin: float = 2e-3,
        clip_force: bool = True,
    ):
        super().__init__()
        validate_tool(tool_config)
        wear_law = wear_law if wear_law is not None else WearLawConfig()
        validate_wear_law(wear_law)
        if not (math.isfinite(K_d) and K_d >= 0):
            raise InputError(f"K_d = {K_d!r} 1/N: must be >= 0.")
        if not (math.isfinite(period) and period > 0):
            raise InputError(f"period = {period!r} s: must be > 0.")
        initial_d = tool_config.d0 + tip_offset
        if not (math.isfinite(tip_offset) and initial_d >= 0):
            raise InputError(
                f"tip_offset = {tip_offset!r} m with d0 = {tool_config.d0!r}"
                " m: the true initial depth d0 + tip_offset must be >= 0."
            )
        if width_law not in WIDTH_LAWS:
            raise InputError(
                f"width_law = {width_law!r}: valid laws are {list(WIDTH_LAWS)}."
            )
        self._m = tool_config.m
        self._gamma = tool_config.gamma
        self._K_d = K_d
        self._period = period
        self._wear_law = wear_law
        self._width = (
            tool.deposition_width if width_law == "paper" else tool.swept_width
        )

        self._surface = surface
        self._contact_margin = contact_margin
        linear = (
            wear_law.force_exponent == 1.0 and wear_law.speed_coefficient == 0
        )
        if not clip_force and not linear:
            raise InputError(
                "clip_force=False sums a measured force as read, which only "
                "the paper's linear wear law allows; this wear law is "
                f"{wear_law}."
            )
        self._clip = clip_force
        self._force_port = self.DeclareVectorInputPort("contact_force", 1)
        self._position_port = self.DeclareVectorInputPort("tip_position", 3)
        self._psi_port = self.DeclareVectorInputPort("psi", 1)
        self._depth_index = self.DeclareDiscreteState([initial_d])
        self._memory_index = self.DeclareDiscreteState(np.zeros(4))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

        self.DeclareStateOutputPort("tip_depth", self._depth_index)
        depth_ticket = self.discrete_state_ticket(self._depth_index)
        self.DeclareVectorOutputPort(
            "ellipse_axes",
            2,
            self._calc_axes,
            prerequisites_of_calc={depth_ticket},
        )
        self.DeclareVectorOutputPort(
            "width",
            1,
            self._calc_width,
            prerequisites_of_calc={depth_ticket, self._psi_port.ticket()},
        )

    @property
    def period(self) -> float:
        """Update period (s)."""
        return self._period

    def _depth(self, context) -> float:
        return context.get_discrete_state(self._depth_index).GetAtIndex(0)

    def _update(self, context, discrete_state) -> None:
        # Python floats: numpy scalars would take wear_step's array checks.
        old_x, old_y, old_force, has_previous = (
            context.get_discrete_state(self._memory_index).value().tolist()
        )
        depth = self._depth(context)
        x, y, z = self._position_port.Eval(context).tolist()
        force = self._force_port.Eval(context).item(0)
        if self._clip:
            force = max(force, 0.0)
        if self._surface is not None and z > (
            float(self._surface.height(x, y)) + self._contact_margin
        ):
            force = 0.0
        if has_previous and not self._clip:
            # The paper's law on the force as read; d stays >= 0.
            distance = math.hypot(x - old_x, y - old_y)
            depth = max(depth + self._K_d * old_force * distance, 0.0)
        elif has_previous:
            distance = math.hypot(x - old_x, y - old_y)
            law = self._wear_law
            depth = tool.wear_step(
                depth,
                old_force,
                distance,
                self._K_d,
                force_exponent=law.force_exponent,
                reference_force=law.reference_force,
                speed=distance / self._period,
                speed_coefficient=law.speed_coefficient,
            )
        discrete_state.get_mutable_vector(self._depth_index).SetAtIndex(
            0, depth
        )
        discrete_state.get_mutable_vector(self._memory_index).SetFromVector(
            [x, y, force, 1.0]
        )

    def _calc_axes(self, context, output: BasicVector) -> None:
        alpha, beta = tool.ellipse_axes(
            self._depth(context), self._m, self._gamma
        )
        output.SetFromVector([alpha, beta])

    def _calc_width(self, context, output: BasicVector) -> None:
        alpha, beta = tool.ellipse_axes(
            self._depth(context), self._m, self._gamma
        )
        psi = float(self._psi_port.Eval(context)[0])
        output.SetAtIndex(0, float(self._width(alpha, beta, psi)))
