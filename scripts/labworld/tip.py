"""The pencil tip: a cone of slope m cut by the paper plane.

Written from the geometry in docs/model.md: the pencil axis leans gamma
from the paper normal, the paper is a plane of slope a = tan(gamma) in the
cone's frame at depth d below the apex, and the section is an ellipse with
full axes

    alpha = 2 m sqrt(1 + a^2) d / (m^2 - a^2)   (major, along the lean)
    beta  = 2 d / sqrt(m^2 - a^2)               (minor)

psi is the angle between the minor axis (projected on the paper) and the
stroke tangent, so the major axis points along tangent + psi + pi/2. The
ellipse is centred on the tool-centre point's (x, y).
"""

from __future__ import annotations

import numpy as np


def axes(d, m: float, gamma: float):
    """Full axes (alpha, beta) of the contact ellipse at tip depth d (m)."""
    a2 = np.tan(gamma) ** 2
    if a2 >= m * m:
        raise ValueError("the lean is too steep: the section is not closed")
    d = np.asarray(d, dtype=float)
    alpha = 2.0 * m * np.sqrt(1.0 + a2) * d / (m * m - a2)
    beta = 2.0 * d / np.sqrt(m * m - a2)
    return alpha, beta


def extent(alpha, beta, major_heading, across_heading):
    """The ellipse's full extent along the direction across_heading.

    Twice the support function of the ellipse (full axes alpha, beta, major
    axis at major_heading) in the unit direction across_heading.
    """
    c = np.cos(across_heading - major_heading)
    s = np.sin(across_heading - major_heading)
    return np.sqrt((alpha * c) ** 2 + (beta * s) ** 2)


def swept_width(alpha, beta, psi):
    """Width across the path of the region a rigid ellipse sweeps."""
    return np.sqrt((alpha * np.cos(psi)) ** 2 + (beta * np.sin(psi)) ** 2)
