"""The lab's camera: a 5 MP grey photograph of the sheet, seen in perspective.

- Sensor 2592 x 1944 px, focal length 3600 px, principal point at the centre,
  no lens distortion. It hangs 0.32 m above the table, 60 mm in front of
  the sheet's centre (towards y < 0), looking at the centre: 0.087 mm
  per pixel at the sheet's near edge to 0.094 mm at its far edge (a view
  about 10 deg off the normal).
- Each run's sheet lies on the table up to 2 mm and 1 deg away from its
  nominal place, so each photograph has its own homography.
- Six printed fiducial squares (6 mm, at 8 mm from the sheet's edges, at the
  corners and the middles of the long edges) are found by thresholding and
  connected components; their darkness-weighted centroids and their known
  centres in P give H_paper_from_image by least squares (cv2.findHomography).
- Image formation: reflectance (table 0.25, paper 0.85 with 1 % texture,
  fiducials 90 % dark, graphite 60 % dark with an 8 % per-pixel grain), a
  vignetting of 6 % to the corners, every mark rendered with its exact
  coverage of a pixel's footprint (a ramp one pixel wide at each edge), a
  Gaussian blur of 0.8 px (optics and pixel), a linear response (paper at
  about 217 DN), 1.0 DN of read noise and 8-bit quantisation.
- The graphite: the region the contact ellipse sweeps, computed in P for
  each camera pixel near the stroke: inside wherever its distance across
  the tip's path from the nearest point of the path is below half the
  ellipse's extent across the direction of motion there, plus the
  ellipses at the start and the end (this is the envelope of the moving
  ellipse; exact for a translating ellipse, and close while the path's
  radius and the wrist's turn are slow against the ellipse's size).
- camera_bias {tone_exponent: g, extra_blur: px}: the camera's response is
  R^g (a contrast curve the width pipeline does not know) and the optics
  are defocused by extra_blur px more; g = 1.6 and 0.5 px read lines about
  30 um wider, nearly whatever their width.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from . import strokes, tip

SIZE = (2592, 1944)
FOCAL = 3600.0
EYE = np.array([0.1, 0.075 - 0.06, 0.32])
BLUR = 0.8
R_PAPER, R_TABLE = 0.85, 0.25
DARK_GRAPHITE, DARK_FIDUCIAL = 0.60, 0.90
GRAIN = 0.08
READ_NOISE = 1.0
FIDUCIAL_SIDE = 0.006
FIDUCIALS = np.array(
    [
        [0.008, 0.008],
        [0.100, 0.008],
        [0.192, 0.008],
        [0.008, 0.142],
        [0.100, 0.142],
        [0.192, 0.142],
    ]
)


def image_from_table() -> np.ndarray:
    """Homography from table coordinates (the nominal P) to pixels."""
    target = np.array([0.1, 0.075, 0.0])
    zc = target - EYE
    zc /= np.linalg.norm(zc)
    xc = np.array([1.0, 0.0, 0.0]) - zc[0] * zc
    xc /= np.linalg.norm(xc)
    yc = np.cross(zc, xc)
    rot = np.stack([xc, yc, zc])
    t = -rot @ EYE
    k = np.array(
        [
            [FOCAL, 0, (SIZE[0] - 1) / 2],
            [0, FOCAL, (SIZE[1] - 1) / 2],
            [0, 0, 1],
        ]
    )
    return k @ np.column_stack([rot[:, 0], rot[:, 1], t])


def placement(rng) -> np.ndarray:
    """Where this run's sheet lies on the table: P to table, 3x3."""
    a = np.deg2rad(rng.uniform(-1.0, 1.0))
    ox, oy = rng.uniform(-0.002, 0.002, size=2)
    c = np.array([0.1, 0.075])
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    t = c + np.array([ox, oy]) - r @ c
    out = np.eye(3)
    out[:2, :2] = r
    out[:2, 2] = t
    return out


def _apply(h, x, y):
    w = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    return (
        (h[0, 0] * x + h[0, 1] * y + h[0, 2]) / w,
        (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / w,
    )


def _ramp(signed_inside, px):
    return np.clip(0.5 + signed_inside / px, 0.0, 1.0)


def _stroke_coverage(motion, gamma, h_img, h_paper, px):
    """Graphite coverage of the pixels near the swept path (sparse)."""
    x, y = motion.x, motion.y
    vx, vy = np.gradient(x), np.gradient(y)
    speed = np.hypot(vx, vy)
    ok = speed > 1e-9
    idx = np.arange(len(x))
    near = idx[ok][np.clip(np.searchsorted(idx[ok], idx), 0, ok.sum() - 1)]
    heading = np.arctan2(vy[near], vx[near])
    half = 0.5 * tip.extent(
        motion.alpha, motion.beta, motion.phi, heading + np.pi / 2
    )
    reach = float(max(motion.alpha.max(), motion.beta.max()) / 2 + 3 * px)
    u, v = _apply(h_img, x, y)
    mask = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    pts = np.round(np.column_stack([u, v]) * 16).astype(np.int32)
    thick = int(np.ceil(2 * reach / (0.8 * px))) + 4
    cv2.polylines(mask, [pts], False, 255, thick, cv2.LINE_8, 4)
    vv, uu = np.nonzero(mask)
    px_x, px_y = _apply(h_paper, uu.astype(float), vv.astype(float))
    tree = cKDTree(np.column_stack([x, y]))
    _, j = tree.query(np.column_stack([px_x, px_y]))
    best_in = np.full(len(uu), -np.inf)
    n = len(x)
    for lo in (j - 1, j):
        lo = np.clip(lo, 0, n - 2)
        hi = lo + 1
        ex, ey = x[hi] - x[lo], y[hi] - y[lo]
        seg2 = ex * ex + ey * ey
        r = np.where(
            seg2 > 0,
            ((px_x - x[lo]) * ex + (px_y - y[lo]) * ey)
            / np.maximum(seg2, 1e-30),
            0.0,
        )
        interior = (r >= 0) & (r <= 1)
        r = np.clip(r, 0, 1)
        cx, cy = x[lo] + r * ex, y[lo] + r * ey
        dist = np.hypot(px_x - cx, px_y - cy)
        hw = half[lo] + r * (half[hi] - half[lo])
        inside = np.where(interior, hw - dist, -np.inf)
        best_in = np.maximum(best_in, inside)
    for k in (0, n - 1):
        a, b = motion.alpha[k] / 2, motion.beta[k] / 2
        c, s = np.cos(motion.phi[k]), np.sin(motion.phi[k])
        qx = (px_x - x[k]) * c + (px_y - y[k]) * s
        qy = -(px_x - x[k]) * s + (px_y - y[k]) * c
        f = np.hypot(qx / a, qy / b)
        grad = np.hypot(qx / a**2, qy / b**2) / np.maximum(f, 1e-12)
        best_in = np.maximum(best_in, (1.0 - f) / np.maximum(grad, 1e-12))
    cov = _ramp(best_in, px)
    return vv, uu, cov


def photograph(motion, gamma, effects, rng):
    """The sheet's photograph (uint8) and the true P-from-image homography."""
    h_img = image_from_table() @ placement(rng)
    h_img /= h_img[2, 2]
    h_paper = np.linalg.inv(h_img)
    vv, uu = np.mgrid[0 : SIZE[1], 0 : SIZE[0]].astype(np.float32)
    px_x, px_y = _apply(h_paper.astype(np.float32), uu, vv)
    # local pixel footprint in P (m)
    px = float(
        np.hypot(
            *np.subtract(
                _apply(h_paper, 1.0 + SIZE[0] / 2, SIZE[1] / 2.0),
                _apply(h_paper, SIZE[0] / 2, SIZE[1] / 2.0),
            )
        )
    )
    sheet = _ramp(
        np.minimum.reduce(
            [px_x, strokes.SHEET[0] - px_x, px_y, strokes.SHEET[1] - px_y]
        ),
        px,
    )
    texture = 1.0 + 0.01 * rng.standard_normal(sheet.shape, dtype=np.float32)
    refl = R_TABLE + (R_PAPER * texture - R_TABLE) * sheet
    half = FIDUCIAL_SIDE / 2
    for cx, cy in FIDUCIALS:
        cu, cv = _apply(h_img, cx, cy)
        r = int(40 * half / px) + 4
        sl = (
            slice(max(int(cv) - r, 0), int(cv) + r),
            slice(max(int(cu) - r, 0), int(cu) + r),
        )
        ins = np.minimum(
            half - np.abs(px_x[sl] - cx), half - np.abs(px_y[sl] - cy)
        )
        refl[sl] *= 1.0 - DARK_FIDUCIAL * _ramp(ins, px)
    rv, ru, cov = _stroke_coverage(motion, gamma, h_img, h_paper, px)
    grain = 1.0 + GRAIN * rng.standard_normal(len(cov))
    refl[rv, ru] *= 1.0 - DARK_GRAPHITE * np.clip(cov * grain, 0, 1.2)
    rr = ((uu - SIZE[0] / 2) ** 2 + (vv - SIZE[1] / 2) ** 2) / (
        (SIZE[0] / 2) ** 2 + (SIZE[1] / 2) ** 2
    )
    refl *= 1.0 - 0.06 * rr
    bias = effects.get("camera_bias") or {}
    sigma = np.hypot(BLUR, bias.get("extra_blur", 0.0))
    refl = cv2.GaussianBlur(refl, (0, 0), sigma)
    g = bias.get("tone_exponent", 1.0)
    level = np.clip(refl, 0.0, 1.0) ** g * 255.0
    level += READ_NOISE * rng.standard_normal(level.shape, dtype=np.float32)
    img = np.clip(np.rint(level), 0, 255).astype(np.uint8)
    return img, h_paper / h_paper[2, 2]


def calibrate(img) -> np.ndarray:
    """H_paper_from_image from the fiducials found in the photograph."""
    blur = cv2.GaussianBlur(img, (0, 0), 1.0)
    _, dark = cv2.threshold(
        blur, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU
    )
    n, lab, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    found = []
    nominal = image_from_table()
    expect = FIDUCIAL_SIDE * FOCAL / 0.33
    for k in range(1, n):
        x0, y0, w, h, area = stats[k]
        if not (
            0.6 * expect < w < 1.5 * expect and 0.6 * expect < h < 1.5 * expect
        ):
            continue
        if area < 0.75 * w * h:
            continue
        pad = 10
        sl = (
            slice(max(y0 - pad, 0), y0 + h + pad),
            slice(max(x0 - pad, 0), x0 + w + pad),
        )
        patch = img[sl].astype(float)
        ring = np.concatenate(
            [
                patch[:2].ravel(),
                patch[-2:].ravel(),
                patch[:, :2].ravel(),
                patch[:, -2:].ravel(),
            ]
        )
        paper = np.median(ring)
        wgt = np.clip(paper - patch, 0, None)
        yy, xx = np.mgrid[sl]
        found.append(
            (np.sum(wgt * xx) / wgt.sum(), np.sum(wgt * yy) / wgt.sum())
        )
    if len(found) < 4:
        raise RuntimeError(f"found {len(found)} fiducials, need 4")
    found = np.array(found)
    pu, pv = _apply(nominal, FIDUCIALS[:, 0], FIDUCIALS[:, 1])
    pred = np.column_stack([pu, pv])
    dist = np.linalg.norm(found[:, None, :] - pred[None, :, :], axis=2)
    pick = dist.argmin(axis=0)
    ok = dist[pick, np.arange(len(pred))] < 80
    h, _ = cv2.findHomography(found[pick[ok]], FIDUCIALS[ok], 0)
    return h / h[2, 2]
