"""The closed loop's surface estimate: a plane added to the surface map.

The ``StrokeReplanner`` estimates, from the measured force against the
commanded height, a plane ``h(x, y) = c0 + c1 (x - x0) + c2 (y - y0)`` (m,
in P; (x0, y0) the plan's first point) where the planning model would
press what the sensor reads, by a Kalman filter (``kalman_step``). These
are its pieces: the plane's height and standard deviation at points, and
the surface map with the plane added.
"""

import dataclasses as dc

import numpy as np

from drawing_drake.planning.surface_map import SurfaceMap


@dc.dataclass(frozen=True)
class SurfaceEstimate:
    """The plane's estimate: ``mean`` [c0, c1, c2] (m, -, -) and its
    ``covariance`` (3, 3), about the stroke's first point."""

    mean: tuple
    covariance: tuple


def correction_height(correction, origin, x, y):
    """h(x, y) = c0 + c1 (x - x0) + c2 (y - y0) (m) of a correction."""
    c0, c1, c2 = correction
    return (
        c0 + c1 * (np.asarray(x) - origin[0]) + c2 * (np.asarray(y) - origin[1])
    )


def corrected_map(surface: SurfaceMap, correction, origin) -> SurfaceMap:
    """``surface`` plus the plane ``correction`` about ``origin`` (P, m)."""
    c0, c1, c2 = (float(v) for v in correction)
    x0, y0 = surface.origin
    coefficients = [list(row) for row in surface.coefficients]
    while len(coefficients) < 2:
        coefficients.append([])
    for row in coefficients[:1]:
        while len(row) < 2:
            row.append(0.0)
    while len(coefficients[1]) < 1:
        coefficients[1].append(0.0)
    constant = c0 + c1 * (x0 - origin[0]) + c2 * (y0 - origin[1])
    coefficients[0][0] += constant
    coefficients[0][1] += c2
    coefficients[1][0] += c1
    return SurfaceMap(coefficients=coefficients, origin=list(surface.origin))


def kalman_step(mean, covariance, regressor, measurement, noise, drift):
    """One Kalman update of a correction (``mean`` (3,), ``covariance``
    (3, 3)) by a ``measurement`` (m) of ``regressor @ mean`` with SD
    ``noise`` (m), after a random walk of SD ``drift`` (m) on the offset."""
    P = covariance.copy()
    P[0, 0] += drift**2
    h = np.asarray(regressor, float)
    s = float(h @ P @ h) + noise**2
    gain = P @ h / s
    mean = mean + gain * (measurement - float(h @ mean))
    P = P - np.outer(gain, h @ P)
    return mean, 0.5 * (P + P.T)


def correction_sd(covariance, origin, x, y) -> np.ndarray:
    """The SD (m) of the correction's height h(x, y) at points (P, m)
    under its ``covariance`` (3, 3) about ``origin``."""
    x, y = np.atleast_1d(x), np.atleast_1d(y)
    regressors = np.stack([np.ones(len(x)), x - origin[0], y - origin[1]])
    variance = np.einsum("in,ij,jn->n", regressors, covariance, regressors)
    return np.sqrt(np.maximum(variance, 0.0))
