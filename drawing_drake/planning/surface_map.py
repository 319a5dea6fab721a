"""The paper's surface map: the height z_ref(x, y) of the paper in P.

A polynomial in the paper frame, ``z_ref = sum c[i][j] (x - x0)^i
(y - y0)^j`` (m), so it is smooth, cheap, and what the learning fits from
touch-off points. Flat (all zero) by default.
"""

import dataclasses as dc

import numpy as np

from drawing_drake.ranges import Range, table


@dc.dataclass(kw_only=True)
class SurfaceMap:
    """z_ref(x, y) in the paper frame P."""

    # Coefficients c[i][j] of (x - x0)^i (y - y0)^j (m / m^(i+j)); empty is
    # flat.
    coefficients: list[list[float]] = dc.field(default_factory=list)
    # The expansion point [x0, y0] in P (m).
    origin: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])

    def height(self, x, y) -> np.ndarray:
        """z_ref (m) at (x, y) (m), elementwise."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        z = np.zeros(np.broadcast(x, y).shape)
        dx, dy = x - self.origin[0], y - self.origin[1]
        for i, row in enumerate(self.coefficients):
            for j, c in enumerate(row):
                if c:
                    z = z + c * dx**i * dy**j
        return z


SURFACE_MAP_RANGES = table(
    SurfaceMap,
    {
        "coefficients": Range(each=True, note="c[i][j] in m / m^(i+j)"),
        "origin": Range(length=2, unit="m", note="[x0, y0] in P"),
    },
)
