"""The paper's fits: the force map by least squares, and the wear.

Both read only what a station measures (``measured.csv`` and the camera's
``widths.csv`` of run logs), never the world's truth.
"""

import dataclasses as dc
import math

import numpy as np
from scipy import stats

from drawing_drake import tool
from drawing_drake.config import ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.measurement.widths import (
    SYSTEMATIC_PX,
    reference_pixel_size,
)
from drawing_drake.planning.surface_map import SurfaceMap

#: Measured force (N) above which a sample counts as in contact.
CONTACT_FORCE = 0.1


def mean_press(force) -> tuple[float, float]:
    """(the mean measured force, the least mean that says the tip pressed)
    over a stroke's samples (N): CONTACT_FORCE, or three standard errors
    of the mean when the sensor is noisier (the UR5e's own reads each
    sample to +-3.5 N, so its largest reading says nothing)."""
    force = np.asarray(force, float)
    force = force[np.isfinite(force)]
    if len(force) < 2:
        return float(np.sum(force)), CONTACT_FORCE
    error = 3.0 * float(np.std(force)) / math.sqrt(len(force))
    return float(np.mean(force)), max(CONTACT_FORCE, error)


def touch_off_height(z, force) -> tuple[float, float, float]:
    """Where a descent met the paper: the hinge F = a max(0, z0 - z) + b
    fitted to the measured force over the measured tip height ``z`` (m) by
    least squares, z0 searched over the descent. Returns (z0 (m), a (N/m),
    the force the fit reaches at the deepest sample (N)). Every sample is
    used, pressing or not: a noisy sensor cannot say which press."""
    z, force = np.asarray(z, float), np.asarray(force, float)
    low, high = float(np.min(z)), float(np.max(z))

    def best(candidates):
        hinge = np.maximum(0.0, candidates[:, None] - z[None, :])
        h_mean = hinge.mean(axis=1, keepdims=True)
        centred = hinge - h_mean
        var = np.sum(centred**2, axis=1)
        a = np.where(var > 0, centred @ (force - force.mean()), 0.0) / np.where(
            var > 0, var, 1.0
        )
        b = force.mean() - a * h_mean[:, 0]
        sse = np.sum((force - a[:, None] * hinge - b[:, None]) ** 2, axis=1)
        k = int(np.argmin(sse))
        return candidates[k], a[k]

    step = (high - low) / 200
    z0, _ = best(np.linspace(low, high, 201))
    z0, a = best(np.linspace(z0 - step, z0 + step, 201))
    return float(z0), float(a), float(a * max(0.0, z0 - low))


@dc.dataclass
class Fit:
    """A fitted parameter vector with its uncertainty.

    Attributes:
      values: the estimates.
      intervals: 95 % confidence half-widths, one per value.
      residual_std: the residuals' standard deviation.
      samples: how many samples the fit used.
      bounds: the most each value can move, one per value, under a
        systematic error of the measured quantity bounded by the fit's
        ``systematic`` (any pattern over the samples; zeros when none was
        given). Noise averages away as samples are added; a systematic
        error repeated on every stroke does not, so a stroke that says
        little about a value keeps a wide bound however often it is drawn.
    """

    values: np.ndarray
    intervals: np.ndarray
    residual_std: float
    samples: int
    bounds: np.ndarray | None = None


def least_squares(A, b, names, what, systematic=0.0):
    A, b = np.asarray(A, float), np.asarray(b, float)
    n, k = A.shape
    if n <= k + 1:
        raise InputError(
            f"{what}: {n} samples cannot determine {k} parameters {names}; "
            f"at least {k + 2} are needed."
        )
    scale = np.linalg.norm(A, axis=0)
    if np.any(scale == 0):
        raise InputError(
            f"{what}: the data does not vary; {names} undetermined."
        )
    condition = np.linalg.cond(A / scale)
    if condition > 1e8:
        raise InputError(
            f"{what}: the data cannot tell {names} apart (condition number "
            f"{condition:.3g}); vary the inputs more."
        )
    values, *_ = np.linalg.lstsq(A, b, rcond=None)
    residual = b - A @ values
    dof = n - k
    sigma2 = float(residual @ residual) / dof
    covariance = sigma2 * np.linalg.inv(A.T @ A)
    t = stats.t.ppf(0.975, dof)
    # The worst pattern e, |e_i| <= systematic_i, moves value k by the L1
    # norm of row k of the pseudo-inverse, weighted by the bound.
    pseudo_inverse = np.linalg.solve(A.T @ A, A.T)
    bounds = np.abs(pseudo_inverse) @ np.broadcast_to(systematic, (n,))
    return Fit(
        values,
        t * np.sqrt(np.diag(covariance)),
        math.sqrt(sigma2),
        n,
        bounds,
    )


def fit_force(penetration, force, contact=None) -> Fit:
    """theta, theta0 of F = theta (z - z_ref) + theta0 by ordinary least
    squares (the paper's Theta-hat = (Z^T Z)^-1 Z^T F).

    Args:
      penetration: z_ref - z (m), positive when pressing.
      force: measured normal force (N).
      contact: which samples are in contact (booleans), or None for those
        whose force passes ``CONTACT_FORCE``. Choosing by the measured
        force biases the fit once the noise is comparable to the force
        (a 1.75 N sensor drops the low readings of a light press and
        flattens theta); a sweep that presses throughout passes its
        penetration instead.
    """
    depth = np.asarray(penetration, float)
    force = np.asarray(force, float)
    chosen = (
        force > CONTACT_FORCE
        if contact is None
        else np.asarray(contact, dtype=bool)
    )
    keep = np.isfinite(depth) & np.isfinite(force) & chosen
    A = np.column_stack([-depth[keep], np.ones(keep.sum())])
    return least_squares(A, force[keep], ["theta", "theta0"], "force fit")


def run_penetration(measured: dict, surface: SurfaceMap) -> np.ndarray:
    """z_ref(x, y) - z (m) of each measured sample."""
    return surface.height(measured["x"], measured["y"]) - measured["z"]


def wear_design(measured, widths, tool_config: ToolConfig, width_model="paper"):
    """Rows (a, b, c) of W = a + b K_d: the width model's prediction.

    d(t) = d0 + K_d S(t), S the measured force times the measured path,
    summed; the width law is linear in d at the measured psi, so W is
    linear in K_d. ``c`` is the measured width; NaN rows are dropped.

    The measured force is summed as read, not clipped at 0: the true force
    is never negative, and clipping a sensor's zero-mean noise would add a
    bias (0.7 N per sample off the paper for the UR5e's 1.75 N).
    """
    x, y = measured["x"], measured["y"]
    force = np.asarray(measured["force"], float)
    step = np.hypot(np.diff(x), np.diff(y))
    S = np.concatenate([[0.0], np.cumsum(force[:-1] * step)])
    c_alpha, c_beta = tool.ellipse_axes(1.0, tool_config.m, tool_config.gamma)
    psi = tool.fold_psi(np.asarray(measured["psi"], float))
    if tool_config.gamma == 0:
        psi = np.zeros_like(psi)
    if width_model == "swept":
        per_depth = tool.swept_width(c_alpha, c_beta, psi)
    else:
        per_depth = tool.deposition_width(c_alpha, c_beta, psi)
    a = per_depth * tool_config.d0
    b = per_depth * S
    c = np.asarray(widths, float)
    keep = np.isfinite(c) & np.isfinite(b)
    return a[keep], b[keep], c[keep]


def fit_wear(
    runs,
    tool_config: ToolConfig,
    width_model="paper",
    *,
    fit_d0=False,
    width_systematic=0.0,
) -> Fit:
    """K_d (1/N) and a width offset (m), or K_d and d0 (m), from strokes.

    Args:
      runs: (measured, widths) pairs: ``measured.csv`` columns and the
        camera's widths per sample (the same length).
      fit_d0: fit the sharpened depth d0 instead of the offset.
      width_systematic: the camera's systematic width error (m), one per
        run or one for all, for ``Fit.bounds`` (``width_systematic``
        gives a run's from its camera).

    The offset absorbs what the width law gets wrong at d0 (the paper's
    max() law under-reads the swept ellipse by a few percent), so it is not
    mistaken for wear. Returns values [K_d, offset] or [K_d, d0].
    """
    rows = [wear_design(m, w, tool_config, width_model) for m, w in runs]
    a = np.concatenate([r[0] for r in rows])
    b = np.concatenate([r[1] for r in rows])
    c = np.concatenate([r[2] for r in rows])
    per_run = np.broadcast_to(np.asarray(width_systematic, float), (len(rows),))
    systematic = np.concatenate(
        [np.full(len(r[0]), s) for r, s in zip(rows, per_run, strict=True)]
    )
    if fit_d0:
        A = np.column_stack([b, a / tool_config.d0])
        return least_squares(A, c, ["K_d", "d0"], "wear fit", systematic)
    A = np.column_stack([b, np.ones(len(b))])
    return least_squares(
        A, c - a, ["K_d", "width offset"], "wear fit", systematic
    )


def width_systematic(log) -> float:
    """The systematic width error (m) a run's camera is allowed: the
    measurer's ``widths.SYSTEMATIC_PX`` at the run's pixel size."""
    px = reference_pixel_size(log.H_paper_from_image, log.canvas.shape)
    return SYSTEMATIC_PX * px
