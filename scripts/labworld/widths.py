"""The lab's width measurement: half-depth crossings of averaged profiles.

At each reference sample the path's tangent is taken over +-0.5 mm of arc
length. Seven profiles across the normal (+-1.6 mm, 10 um apart), spaced
50 um along the tangent, are sampled from the photograph by bicubic
interpolation through H (paper to image) and averaged. The paper level is
the median of the outer 0.4 mm on both sides; the core level the median of
the samples within 5 % of the depth of the darkest one. The width is
the distance between the two crossings of the half-depth level on either
side of the darkest point (linear interpolation between samples). NaN where
the depth is under 30 DN, the darkest point lies more than 0.8 mm off the
reference, or a crossing is missing.

Systematic error on effect-free strokes (check.py): see the package's
__init__ docstring.
"""

from __future__ import annotations

import cv2
import numpy as np

HALF_SPAN = 1.6e-3
STEP = 1e-5
ALONG = np.arange(-3, 4) * 5e-5
MIN_DEPTH = 30.0
CORE_FRACTION = 0.05


def _tangents(x, y):
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    su, xu, yu = s[keep], x[keep], y[keep]
    if len(su) < 2:
        return np.ones_like(x), np.zeros_like(x)
    ahead, back = np.minimum(s + 5e-4, su[-1]), np.maximum(s - 5e-4, 0.0)
    tx = np.interp(ahead, su, xu) - np.interp(back, su, xu)
    ty = np.interp(ahead, su, yu) - np.interp(back, su, yu)
    n = np.hypot(tx, ty)
    return tx / n, ty / n


def measure(img, h_paper_from_image, x, y) -> np.ndarray:
    """Widths (m) at the reference samples (x, y); NaN where not found."""
    h_img = np.linalg.inv(np.asarray(h_paper_from_image, dtype=float))
    tx, ty = _tangents(np.asarray(x, float), np.asarray(y, float))
    nx, ny = -ty, tx
    off = np.arange(-HALF_SPAN, HALF_SPAN + STEP / 2, STEP)
    px = (
        x[:, None, None]
        + ALONG[None, :, None] * tx[:, None, None]
        + off[None, None, :] * nx[:, None, None]
    )
    py = (
        y[:, None, None]
        + ALONG[None, :, None] * ty[:, None, None]
        + off[None, None, :] * ny[:, None, None]
    )
    w = h_img[2, 0] * px + h_img[2, 1] * py + h_img[2, 2]
    mu = ((h_img[0, 0] * px + h_img[0, 1] * py + h_img[0, 2]) / w).astype(
        np.float32
    )
    mv = ((h_img[1, 0] * px + h_img[1, 1] * py + h_img[1, 2]) / w).astype(
        np.float32
    )
    n, a, m = mu.shape
    grey = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    samp = cv2.remap(
        grey.astype(np.float32),
        mu.reshape(n * a, m),
        mv.reshape(n * a, m),
        cv2.INTER_CUBIC,
        borderMode=cv2.BORDER_REPLICATE,
    ).reshape(n, a, m)
    prof = samp.mean(axis=1)
    outer = int(round(4e-4 / STEP))
    paper = np.median(
        np.concatenate([prof[:, :outer], prof[:, -outer:]], axis=1), axis=1
    )
    i0 = prof.argmin(axis=1)
    darkest = prof[np.arange(n), i0]
    near = darkest[:, None] + CORE_FRACTION * (paper - darkest)[:, None]
    core = np.nanmedian(np.where(prof <= near, prof, np.nan), axis=1)
    level = 0.5 * (paper + core)
    idx = np.arange(m)[None, :]
    above = prof >= level[:, None]
    left_i = np.where(above & (idx < i0[:, None]), idx, -1).max(axis=1)
    right_i = np.where(above & (idx > i0[:, None]), idx, m).min(axis=1)
    ok = (
        (paper - core >= MIN_DEPTH)
        & (np.abs(off[i0]) <= 8e-4)
        & (left_i >= 0)
        & (right_i < m)
    )
    li = np.clip(left_i, 0, m - 2)
    ri = np.clip(right_i, 1, m - 1)
    rows = np.arange(n)

    def cross(i_hi, i_lo):
        # level crossing between samples i_hi (above) and i_lo (below)
        p_hi, p_lo = prof[rows, i_hi], prof[rows, i_lo]
        frac = (p_hi - level) / np.where(p_hi != p_lo, p_hi - p_lo, 1.0)
        return off[i_hi] + frac * (off[i_lo] - off[i_hi])

    width = cross(ri, ri - 1) - cross(li, li + 1)
    return np.where(ok, width, np.nan)
