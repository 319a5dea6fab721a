"""StrokeVisualizer: the deposited stroke drawn on the paper in Meshcat."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Rgba
from pydrake.systems.framework import LeafSystem

from drawing_drake import tool
from drawing_drake.systems.witness import witness_free

_LIFT = 2e-4  # m above the paper, so the ribbon is not hidden in it.
#: Where a run's strokes are drawn in Meshcat unless told otherwise.
STROKES_PATH = "/drawing/strokes"


@witness_free
class StrokeVisualizer(LeafSystem):
    """Shows each stroke as a graphite ribbon of its swept width.

    .. pydrake_system::

        name: StrokeVisualizer
        input_ports:
        - contact_pose
        - in_contact
        - ellipse_axes

    - contact_pose: [x, y, heading of the major axis] in P (m, rad).
    - in_contact: 1 while the tip touches the paper.
    - ellipse_axes: [alpha, beta] (m).

    The samples drawn so far are abstract state (a tuple of strokes, each a
    tuple of [x, y, heading, alpha, beta]), updated every ``sample_period``;
    Meshcat is told every ``publish_period``.

    Args:
      meshcat: the Meshcat to draw in.
      X_WP: the paper frame in W.
      publish_period, sample_period: (s).
      path: the Meshcat path of the strokes: stroke k (0, 1, ...: each
        touch-down starts one) is the triangle mesh at ``path/k``.
    """

    def __init__(
        self,
        meshcat,
        X_WP,
        publish_period: float,
        sample_period: float,
        path: str = STROKES_PATH,
    ):
        super().__init__()
        self._meshcat = meshcat
        self._X_WP = X_WP
        self._path = path
        self._pose_port = self.DeclareVectorInputPort("contact_pose", 3)
        self._contact_port = self.DeclareVectorInputPort("in_contact", 1)
        self._axes_port = self.DeclareVectorInputPort("ellipse_axes", 2)
        # (strokes, drawing): strokes is a tuple of tuples of samples.
        self._state = self.DeclareAbstractState(AbstractValue.Make(((), False)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            sample_period, 0.0, self._sample
        )
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def _sample(self, context, state) -> None:
        strokes, drawing = context.get_abstract_state(self._state).get_value()
        touching = float(self._contact_port.Eval(context)[0]) > 0.5
        if touching:
            sample = (
                *self._pose_port.Eval(context),
                *self._axes_port.Eval(context),
            )
            if drawing and strokes:
                strokes = strokes[:-1] + (strokes[-1] + (tuple(sample),),)
            else:
                strokes = strokes + ((tuple(sample),),)
        state.get_mutable_abstract_state(self._state).set_value(
            (strokes, touching)
        )

    def _publish(self, context) -> None:
        strokes, _ = context.get_abstract_state(self._state).get_value()
        for k, stroke in enumerate(strokes):
            if len(stroke) < 2:
                continue
            vertices, faces = ribbon(np.array(stroke))
            p_W = self._X_WP.multiply(vertices.T)
            self._meshcat.SetTriangleMesh(
                f"{self._path}/{k}", p_W, faces.T, Rgba(0.15, 0.15, 0.17, 1.0)
            )


def ribbon(samples: np.ndarray):
    """Vertices (2N, 3) in P and faces (2N - 2, 3) of a stroke's ribbon.

    ``samples``: (N, 5) rows [x, y, heading, alpha, beta]. The ribbon is as
    wide as the ellipse sweeps across the path at each sample.
    """
    xy = samples[:, :2]
    step = np.diff(xy, axis=0)
    step = np.vstack([step, step[-1:]])
    tangent = np.arctan2(step[:, 1], step[:, 0])
    psi = samples[:, 2] - tangent - math.pi / 2
    width = tool.swept_width(samples[:, 3], samples[:, 4], psi)
    normal = np.column_stack([-np.sin(tangent), np.cos(tangent)])
    left = xy + 0.5 * width[:, None] * normal
    right = xy - 0.5 * width[:, None] * normal
    count = len(xy)
    vertices = np.zeros((2 * count, 3))
    vertices[0::2, :2], vertices[1::2, :2] = left, right
    vertices[:, 2] = _LIFT
    faces = []
    for i in range(count - 1):
        a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
        faces += [(a, b, c), (b, d, c)]
    return vertices, np.array(faces, dtype=np.int32)
