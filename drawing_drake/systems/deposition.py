"""Deposition: graphite laid on the paper by the contact ellipse."""

import copy
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from drawing_drake.canvas import CoverageCanvas
from drawing_drake.config import DepositionConfig, validate_deposition
from drawing_drake.errors import InputError

# Discrete state layout: the pose, axes and contact of the last update.
_X, _Y, _HEADING, _ALPHA, _BETA, _CONTACT, _HAS_PREVIOUS = range(7)


class Deposition(LeafSystem):
    """The paper's graphite coverage, updated every ``period`` seconds.

    .. pydrake_system::

        name: Deposition
        input_ports:
        - contact_pose
        - ellipse_axes
        - in_contact
        output_ports:
        - coverage

    - contact_pose: [x, y, heading]: the contact ellipse's centre in the
      paper frame P (m) and its major axis's direction from P's +x axis
      (rad).
    - ellipse_axes: [alpha, beta], full major and minor axes (m).
    - in_contact: 1 where the tip touches the paper, 0 elsewhere (a value
      > 0.5 reads as contact).
    - coverage: the ``CoverageCanvas`` (abstract), coverage in [0, 1] per
      pixel; see ``drawing_drake.canvas`` for its pixel convention.

    Each update in contact covers the region the ellipse sweeps between the
    last pose and this one (the union of interpolated ellipses: the move is
    split where heading or axes change by more than a quarter pixel at the
    rim, so a pencil turning in place at a corner paints the fan it sweeps).
    Touching down paints the ellipse where it lands. The canvas is abstract
    state whose copies share unchanged tiles, so cloning a context is cheap.

    Args:
      config: raster resolution, extent and tile size.
      period: update period (s).
    """

    def __init__(self, config: DepositionConfig, period: float):
        super().__init__()
        validate_deposition(config)
        if not (math.isfinite(period) and period > 0):
            raise InputError(f"period = {period!r} s: must be > 0.")
        self._config = copy.deepcopy(config)
        self._period = period
        self._pose_port = self.DeclareVectorInputPort("contact_pose", 3)
        self._axes_port = self.DeclareVectorInputPort("ellipse_axes", 2)
        self._contact_port = self.DeclareVectorInputPort("in_contact", 1)
        blank = CoverageCanvas(
            config.extent, config.resolution, config.tile_size
        )
        self._canvas_index = self.DeclareAbstractState(
            AbstractValue.Make(blank)
        )
        self._last_index = self.DeclareDiscreteState(np.zeros(7))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("coverage", self._canvas_index)

    @property
    def period(self) -> float:
        """Update period (s)."""
        return self._period

    def get_canvas(self, context) -> CoverageCanvas:
        """The coverage canvas held in ``context``."""
        return context.get_abstract_state(self._canvas_index).get_value()

    def _update(self, context, state) -> None:
        last = context.get_discrete_state(self._last_index).value()
        pose = self._pose_port.Eval(context)
        axes = self._axes_port.Eval(context)
        contact = float(self._contact_port.Eval(context)[0]) > 0.5
        now = np.array([pose[0], pose[1], pose[2], axes[0], axes[1]])
        if contact:
            canvas = copy.deepcopy(self.get_canvas(context))
            if last[_HAS_PREVIOUS] and last[_CONTACT]:
                _sweep(canvas, last[:5], now)
            else:
                _sweep(canvas, now, now)
            state.get_mutable_abstract_state(self._canvas_index).set_value(
                canvas
            )
        record = np.concatenate([now, [1.0 if contact else 0.0, 1.0]])
        state.get_mutable_discrete_state(self._last_index).SetFromVector(record)


def _sweep(canvas: CoverageCanvas, start, end) -> None:
    """Paint the union of ellipses from ``start`` to ``end``.

    ``start``, ``end``: [x, y, heading, alpha, beta]. The heading is taken
    modulo pi (an ellipse is symmetric), the shortest way round.
    """
    turn = (end[2] - start[2] + math.pi / 2) % math.pi - math.pi / 2
    rim = 0.5 * max(start[3], end[3])
    change = max(
        abs(turn) * rim,
        0.5 * abs(end[3] - start[3]),
        0.5 * abs(end[4] - start[4]),
    )
    pieces = max(1, math.ceil(change / (0.25 * canvas.resolution)))
    previous = np.asarray(start[:2], dtype=float)
    for k in range(1, pieces + 1):
        s = k / pieces
        point = (1 - s) * np.asarray(start[:2]) + s * np.asarray(end[:2])
        heading = start[2] + s * turn
        alpha = (1 - s) * start[3] + s * end[3]
        beta = (1 - s) * start[4] + s * end[4]
        canvas.deposit_capsule(previous, point, alpha, beta, heading)
        previous = point
