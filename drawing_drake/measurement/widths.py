"""Stroke widths along the reference, measured in a photograph.

Two methods, both per reference sample, across the path (perpendicular to
its tangent), mapped through the camera's homography:

- ``subpixel`` (default): the grey-level profile along the normal, sampled
  in the paper frame every quarter pixel; the paper's grey is read from the
  profile's outer ends and the ink's from its darkest part; each edge is
  where the profile crosses halfway between them, linearly interpolated.
  Local levels make it robust to uneven light. Wide strokes are read
  again from the image smoothed to a blur of ``SMOOTHED_BLUR`` px, which
  removes the aliasing of a sharp camera's edges.
- ``contour``: the paper's pipeline: grey, an Otsu threshold, the stroke's
  contour (the largest), and the extent of the filled contour along the
  normal.

Samples where no stroke is found, or whose normal leaves the image, are
NaN, and a warning says how many.

With a calibrated lens (``camera.yaml``'s K and distortion) the homography
maps undistorted pixels to P, and every point sampled on the paper is
mapped through it and then through the lens's distortion to the
photograph's own pixels (``measurement/lens.py``). The photograph is not
undistorted first: that would resample every pixel once more, smoothing
the edges before their profiles are read, and cost a 4K remap per
photograph, where mapping the sampled points is exact and costs a few
multiplications per point.
"""

import functools
import logging
import math

import cv2
import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.stroke import ReferenceStroke

METHODS = ("subpixel", "contour")
#: The systematic error (px) of a line's width read by the subpixel method
#: that a fit allows for: docs/measurement.md's benchmark leaves 0.010-0.074
#: px per case (clean lines to 2 px of blur), 0.11 on ragged graphite.
SYSTEMATIC_PX = 0.05
_log = logging.getLogger(__name__)
#: Unmeasured samples, as a fraction, above which a warning is logged.
LOST_WARNING = 0.05
#: How grey-level profiles of narrow strokes are sampled between pixel
#: centres (see ``SMOOTHED_MIN_PIXELS`` for wide ones). Bicubic:
#: bilinear sampling bends a sharp edge's profile by an amount that depends
#: on where the edge falls within its pixel, which reads widths 0.05-0.1 px
#: off in a pattern that follows the stroke's sub-pixel position.
PROFILE_INTERPOLATION = cv2.INTER_CUBIC
#: Strokes at least ``SMOOTHED_MIN_PIXELS`` wide are measured a second
#: time, on profiles sampled by an exact cubic spline from the image
#: smoothed to a total blur (Gaussian sigma, its own and the smoothing's)
#: of ``SMOOTHED_BLUR`` px. A camera whose own blur is under a pixel
#: aliases a sharp edge, and the halfway crossing then moves with where the
#: edge falls within its pixel: 0.02 px of systematic width error on a
#: stroke along the pixel rows. Smoothing first removes most of that, and
#: bicubic sampling (Keys, a = -0.75) of a smoothed image reintroduces it,
#: hence the spline. Narrower strokes keep the unsmoothed profiles: for
#: them the blur's widening must be undone, and the less blur the better
#: that goes.
SMOOTHED_BLUR = 1.3
SMOOTHED_MIN_PIXELS = 6.0
#: Reference samples per smoothed window: each window is the bounding box
#: of this many consecutive profiles, so a long stroke smooths a thin band
#: of the image, not its whole bounding box.
SMOOTHED_CHUNK = 32
#: Reference samples per cv2.remap call: OpenCV refuses maps of 32767 rows
#: or more (SHRT_MAX). Each output row reads only its own map row, so the
#: chunks give the same values as one call.
REMAP_CHUNK = 16384


def _grey(image: np.ndarray, source: str) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.size == 0:
        raise InputError(f"{source}: the image is empty.")
    if image.ndim == 3 and image.shape[2] in (3, 4):
        return cv2.cvtColor(image[:, :, :3], cv2.COLOR_RGB2GRAY).astype(
            np.float32
        )
    if image.ndim == 2:
        return image.astype(np.float32)
    raise InputError(
        f"{source}: an image of shape {image.shape} is neither grey nor RGB(A)."
    )


def check_homography(H, source: str = "camera", error=InputError) -> np.ndarray:
    """H_paper_from_image as a finite, non-singular 3x3 array.

    Raises ``error`` (an InputError subclass) naming ``source`` otherwise.
    """
    H = np.asarray(H, dtype=float)
    if H.shape != (3, 3) or not np.all(np.isfinite(H)):
        raise error(
            f"{source}: H_paper_from_image has shape {H.shape}; it must be a "
            "finite 3x3 matrix."
        )
    if abs(np.linalg.det(H)) < 1e-300 or np.linalg.cond(H) > 1e15:
        raise error(f"{source}: H_paper_from_image is singular.")
    return H


def _pixels(H_image_from_paper, x, y):
    w = (
        H_image_from_paper[2, 0] * x
        + H_image_from_paper[2, 1] * y
        + H_image_from_paper[2, 2]
    )
    u = (
        H_image_from_paper[0, 0] * x
        + H_image_from_paper[0, 1] * y
        + H_image_from_paper[0, 2]
    ) / w
    v = (
        H_image_from_paper[1, 0] * x
        + H_image_from_paper[1, 1] * y
        + H_image_from_paper[1, 2]
    ) / w
    return u, v


def _image_pixels(H_image_from_paper, lens, x, y):
    """Photograph pixels (u, v) of paper points: the homography, then the
    lens's distortion when there is one."""
    u, v = _pixels(H_image_from_paper, x, y)
    if lens is None:
        return u, v
    from drawing_drake.measurement.lens import distort_pixels

    return distort_pixels(lens, u, v)


def pixel_size(H_paper_from_image, u: float, v: float) -> float:
    """Paper length (m) of one pixel near (u, v): the mean of both axes."""
    H = H_paper_from_image
    p = H @ np.array([[u, u + 1, u], [v, v, v + 1], [1, 1, 1]], dtype=float)
    p = p[:2] / p[2]
    return 0.5 * (
        np.linalg.norm(p[:, 1] - p[:, 0]) + np.linalg.norm(p[:, 2] - p[:, 0])
    )


def measure_widths(
    image: np.ndarray,
    H_paper_from_image,
    reference: ReferenceStroke,
    *,
    method: str = "subpixel",
    max_width: float | None = None,
    source: str = "image",
    require_stroke: bool = True,
    blur: float | None = None,
    layout=None,
    lens=None,
):
    """Widths (m) at each reference sample, NaN where not found.

    Args:
      image: the photograph (grey or RGB uint8).
      H_paper_from_image: the camera calibration.
      reference: the reference stroke in P.
      method: "subpixel" or "contour".
      max_width: the widest stroke to expect (m); default twice the widest
        reference width.
      source: how to name the image in errors.
      require_stroke: raise when no sample finds a stroke (else all NaN,
        with the warning).
      blur: the image's blur as a Gaussian sigma (m of paper); by default
        read off the calibration markers (``layout``, default the standard
        sheet), and 0 where they are not in view. The subpixel method uses
        it to undo the blur's widening of strokes a few pixels wide, and to
        smooth wide strokes' profiles up to ``SMOOTHED_BLUR``.
      layout: the marker layout, for the blur estimate.
      lens: the calibrated lens (measurement.lens.Lens), or None for a
        distortion-free camera; with it, H_paper_from_image maps
        undistorted pixels to P (see the module's docstring).

    Returns:
      (widths, edges): widths (N,), and (N, 2, 2) edge points in P (m),
      NaN where not found, for overlays.
    """
    if method not in METHODS:
        raise InputError(
            f"method = {method!r}: valid methods are {list(METHODS)}."
        )
    grey = _grey(image, source)
    H = check_homography(H_paper_from_image)
    H_inv = np.linalg.inv(H)
    rows, cols = grey.shape
    if max_width is None:
        max_width = 2.0 * float(np.max(reference.width))
    centre = np.array([(cols - 1) / 2, (rows - 1) / 2])
    px = pixel_size(H, *centre)
    step = 0.25 * px
    half = 1.5 * max_width + 4 * px
    offsets = np.arange(-half, half + 0.5 * step, step)
    headings = reference.tangent_headings()
    normals = np.column_stack([-np.sin(headings), np.cos(headings)])
    xs = reference.x[:, None] + offsets[None, :] * normals[:, :1]
    ys = reference.y[:, None] + offsets[None, :] * normals[:, 1:]
    u, v = _image_pixels(H_inv, lens, xs, ys)
    inside = (u >= 0) & (u <= cols - 1) & (v >= 0) & (v <= rows - 1)
    in_view = inside.all(axis=1)
    if method == "subpixel":
        if blur is None:
            from drawing_drake.measurement.markers import MarkerLayout

            blur = estimate_blur(grey, H, layout or MarkerLayout(), lens)
        widths, left, right = _subpixel_widths(
            grey, u, v, offsets, blur, px, in_view
        )
    else:
        middle = u.shape[1] // 2
        mask = _stroke_mask(grey, u[:, middle], v[:, middle])
        samples = _remap(mask, u, v, cv2.INTER_NEAREST)
        widths, left, right = _mask_widths(samples > 0, offsets)
    widths[~in_view] = np.nan
    left[~in_view] = np.nan
    right[~in_view] = np.nan
    lost = int(np.sum(~np.isfinite(widths)))
    if lost == len(widths) and require_stroke:
        raise InputError(
            f"{source}: no stroke found at any of the {len(widths)} reference "
            "samples (is the reference inside the image and the camera "
            "calibration right?)."
        )
    if lost:
        # A few samples at the stroke's ends are routine; more is news,
        # unless the reference asks for no width (a calibration's sweeps
        # and touch-offs draw nothing).
        asked = bool(np.any(np.asarray(reference.width) > 0))
        many = lost > LOST_WARNING * len(widths)
        log = _log.warning if many and asked else _log.info
        log(
            "%s: %d of %d reference samples not measured (no stroke found, "
            "or outside the image); their widths are NaN.",
            source,
            lost,
            len(widths),
        )
    edges = np.stack(
        [
            np.column_stack(
                [
                    reference.x + left * normals[:, 0],
                    reference.y + left * normals[:, 1],
                ]
            ),
            np.column_stack(
                [
                    reference.x + right * normals[:, 0],
                    reference.y + right * normals[:, 1],
                ]
            ),
        ],
        axis=1,
    )
    return widths, edges


def _subpixel_widths(grey, u, v, offsets, blur, px, in_view):
    """Half-maximum widths of the profiles at pixels (``u``, ``v``) (rows:
    samples), the blur's widening undone; wide strokes in view from
    smoothed profiles (``SMOOTHED_MIN_PIXELS``). Returns (widths, left,
    right), offsets along the normal (m)."""
    profiles = _remap(grey, u, v, PROFILE_INTERPOLATION)
    widths, left, right = _undo_blur(*_profile_widths(profiles, offsets), blur)
    wide = np.flatnonzero(in_view & (widths >= SMOOTHED_MIN_PIXELS * px))
    if wide.size == 0:
        return widths, left, right
    smoothing = math.sqrt(max(SMOOTHED_BLUR**2 - (blur / px) ** 2, 0.0))
    smoothed = _smoothed_profiles(grey, u[wide], v[wide], smoothing)
    found = _undo_blur(
        *_profile_widths(smoothed, offsets), math.hypot(blur, smoothing * px)
    )
    kept = np.isfinite(found[0])
    for column, values in zip((widths, left, right), found, strict=True):
        column[wide[kept]] = values[kept]
    return widths, left, right


def _remap(image, u, v, interpolation) -> np.ndarray:
    """``image`` at pixels (``u``, ``v``) (rows: samples), by cv2.remap in
    chunks of ``REMAP_CHUNK`` rows, so any number of samples works."""
    u, v = u.astype(np.float32), v.astype(np.float32)
    parts = [
        cv2.remap(
            image,
            u[first : first + REMAP_CHUNK],
            v[first : first + REMAP_CHUNK],
            interpolation,
        )
        for first in range(0, len(u), REMAP_CHUNK)
    ]
    return np.concatenate(parts, axis=0)


def _undo_blur(widths, left, right, blur: float):
    """Half-maximum widths and edges with the blur's widening undone."""
    corrected = correct_half_maximum(widths, blur)
    grow = 0.5 * (corrected - widths)
    return corrected, left - grow, right + grow


def _smoothed_profiles(grey, u, v, smoothing: float) -> np.ndarray:
    """``grey`` at pixels (``u``, ``v``) (finite, in the image), smoothed by
    a Gaussian of sigma ``smoothing`` (px) and sampled by a cubic spline;
    each ``SMOOTHED_CHUNK`` rows from their own window of the image."""
    from scipy.ndimage import map_coordinates

    rows, cols = grey.shape
    margin = int(math.ceil(4.0 * smoothing)) + 3
    profiles = np.empty(u.shape, np.float32)
    for first in range(0, len(u), SMOOTHED_CHUNK):
        part = slice(first, first + SMOOTHED_CHUNK)
        uu, vv = u[part], v[part]
        c0 = max(int(np.floor(np.nanmin(uu))) - margin, 0)
        r0 = max(int(np.floor(np.nanmin(vv))) - margin, 0)
        c1 = min(int(np.ceil(np.nanmax(uu))) + margin + 1, cols)
        r1 = min(int(np.ceil(np.nanmax(vv))) + margin + 1, rows)
        window = grey[r0:r1, c0:c1]
        if smoothing > 0:
            window = cv2.GaussianBlur(
                window, (0, 0), smoothing, borderType=cv2.BORDER_REPLICATE
            )
        profiles[part] = map_coordinates(
            window, [vv - r0, uu - c0], order=3, mode="nearest"
        )
    return profiles


def _profile_widths(profiles: np.ndarray, offsets: np.ndarray):
    """Half-maximum widths (m) of ``profiles`` (rows: samples, along
    ``offsets``), with the left and right edges; NaN where none is found."""
    count, length = profiles.shape
    ends = max(4, length // 10)
    paper = np.median(
        np.concatenate([profiles[:, :ends], profiles[:, -ends:]], axis=1),
        axis=1,
    )
    smooth = cv2.blur(profiles, (5, 1))
    darkest = np.argmin(smooth, axis=1)
    ink = smooth[np.arange(count), darkest]
    contrast = paper - ink
    noise = np.std(profiles[:, :ends], axis=1) + 1.0
    rows = np.flatnonzero(contrast > 6.0 * noise)
    widths = np.full(count, np.nan)
    left = np.full(count, np.nan)
    right = np.full(count, np.nan)
    p, centre = profiles[rows], darkest[rows]
    a, b = _crossings(p, offsets, centre, paper[rows] - 0.5 * contrast[rows])
    # Second pass: the ink's grey from the raw profile over the band's
    # middle third (a smoothed minimum is too shallow on a band only a few
    # pixels wide, which would widen it).
    third = (b - a) / 3
    with np.errstate(invalid="ignore"):
        middle = (offsets > (a + third)[:, None]) & (
            offsets < (b - third)[:, None]
        )
    taken = middle.sum(axis=1)
    mean = np.where(middle, p, 0.0).sum(axis=1) / np.maximum(taken, 1)
    near = np.clip(centre[:, None] + np.array([-1, 0, 1]), 0, length - 1)
    lowest = np.take_along_axis(p, near, axis=1).min(axis=1)
    ink_level = np.where(taken >= 3, mean, lowest)
    a, b = _crossings(p, offsets, centre, 0.5 * (paper[rows] + ink_level))
    left[rows], right[rows], widths[rows] = a, b, b - a
    return widths, left, right


def _crossings(p, offsets, centre, threshold):
    """Per row of ``p``, the offsets where it rises through ``threshold``
    either side of ``centre``, linearly interpolated; NaN where it does
    not (or where ``threshold`` is NaN)."""
    length = p.shape[1]
    index = np.arange(length)
    with np.errstate(invalid="ignore"):
        above = p > threshold[:, None]
    before = above & (index < centre[:, None])
    after = above & (index >= centre[:, None])
    found = before.any(axis=1) & after.any(axis=1)
    i = length - 1 - np.argmax(before[:, ::-1], axis=1)  # p[i] > threshold
    i = np.minimum(i, length - 2)
    j = np.maximum(np.argmax(after, axis=1), 1)  # p[j] > threshold
    rows = np.arange(len(p))
    pi, pi1 = p[rows, i], p[rows, i + 1]
    pj1, pj = p[rows, j - 1], p[rows, j]
    with np.errstate(invalid="ignore", divide="ignore"):
        a = offsets[i] + (pi - threshold) / (pi - pi1) * (
            offsets[i + 1] - offsets[i]
        )
        b = offsets[j - 1] + (threshold - pj1) / (pj - pj1) * (
            offsets[j] - offsets[j - 1]
        )
    return np.where(found, a, np.nan), np.where(found, b, np.nan)


def _stroke_mask(grey: np.ndarray, u, v) -> np.ndarray:
    """The paper's contour method: Otsu threshold, the stroke's contour.

    The stroke is the dark connected region most of the reference samples
    (pixels ``u``, ``v``) fall in, so the table around the sheet and the
    markers are not taken for it.
    """
    image = np.clip(grey, 0, 255).astype(np.uint8)
    _, binary = cv2.threshold(
        image, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU
    )
    _, labels = cv2.connectedComponents(binary)
    rows, cols = labels.shape
    iu = np.clip(np.round(u).astype(int), 0, cols - 1)
    iv = np.clip(np.round(v).astype(int), 0, rows - 1)
    hits = labels[iv, iu]
    hits = hits[hits > 0]
    mask = np.zeros_like(binary)
    if hits.size:
        stroke = np.bincount(hits).argmax()
        region = (labels == stroke).astype(np.uint8) * 255
        contours, _ = cv2.findContours(
            region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
        )
        cv2.drawContours(mask, contours, -1, 255, thickness=cv2.FILLED)
    return mask


def _mask_widths(samples: np.ndarray, offsets: np.ndarray):
    count = samples.shape[0]
    middle = samples.shape[1] // 2
    step = offsets[1] - offsets[0]
    widths = np.full(count, np.nan)
    left = np.full(count, np.nan)
    right = np.full(count, np.nan)
    for k in range(count):
        row = samples[k]
        if not row[middle]:
            continue
        gaps_left = np.flatnonzero(~row[:middle])
        gaps_right = np.flatnonzero(~row[middle:])
        i = gaps_left[-1] + 1 if gaps_left.size else 0
        j = middle + gaps_right[0] if gaps_right.size else len(row)
        left[k], right[k] = offsets[i] - 0.5 * step, offsets[j - 1] + 0.5 * step
        widths[k] = right[k] - left[k]
    return widths, left, right


def reference_pixel_size(H_paper_from_image, shape) -> float:
    """Paper length (m) of a pixel at the image centre."""
    rows, cols = shape[:2]
    return pixel_size(
        check_homography(H_paper_from_image), (cols - 1) / 2, (rows - 1) / 2
    )


__all__ = [
    "METHODS",
    "SYSTEMATIC_PX",
    "measure_widths",
    "check_homography",
    "pixel_size",
    "math",
]


# --- Fine lines: the blur's bias on half-maximum widths ----------------------


@functools.lru_cache(maxsize=1)
def _half_maximum_table():
    """(h / sigma, w / sigma) for a band of width w blurred by a Gaussian.

    The profile is Phi((s + w/2)/sigma) - Phi((s - w/2)/sigma); h is the
    width at half its own peak. h > w for narrow bands, h -> w for wide.
    """
    from scipy.special import ndtr

    ratios = np.concatenate(
        [np.linspace(0.05, 8.0, 400), np.linspace(8.05, 20, 60)]
    )
    half = []
    for r in ratios:
        peak = ndtr(r / 2) - ndtr(-r / 2)
        low, high = 0.0, r / 2 + 8.0
        for _ in range(60):
            s = 0.5 * (low + high)
            value = ndtr(s + r / 2) - ndtr(s - r / 2)
            low, high = (s, high) if value > 0.5 * peak else (low, s)
        half.append(2 * low)
    return np.array(half), ratios


def correct_half_maximum(widths, sigma: float) -> np.ndarray:
    """True band widths (m) from half-maximum widths (m) at blur ``sigma``.

    Only narrow strokes change: at h = 6 sigma the correction is under 1e-4
    of the width.
    """
    widths = np.asarray(widths, dtype=float)
    if not sigma > 0:
        return widths
    table_h, table_w = _half_maximum_table()
    scaled = widths / sigma
    corrected = np.interp(scaled, table_h, table_w) * sigma
    narrow = np.isfinite(scaled) & (scaled < table_h[-1])
    return np.where(narrow, corrected, widths)


def estimate_blur(grey, H_paper_from_image, layout, lens=None) -> float:
    """The image's blur, as a Gaussian's sigma in paper metres (0 if unknown).

    Read off the markers' straight outer edges: across a blurred step the
    16 % to 84 % rise is two sigma. The median over every edge found.
    """
    H_inv = np.linalg.inv(H_paper_from_image)
    rows, cols = grey.shape
    step = 2e-6
    offsets = np.arange(-1.0e-3, 1.0e-3 + step / 2, step)
    sigmas = []
    for corners in layout.corners().values():
        centre = corners.mean(axis=0)
        for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
            along = np.linspace(0.3, 0.7, 9)[:, None]
            points = a + along * (b - a)
            edge = (b - a) / np.linalg.norm(b - a)
            normal = np.array([-edge[1], edge[0]])
            if normal @ (centre - points[0]) < 0:
                normal = -normal  # Point into the (dark) marker.
            xs = points[:, :1] + offsets[None, :] * normal[0]
            ys = points[:, 1:] + offsets[None, :] * normal[1]
            u, v = _image_pixels(H_inv, lens, xs, ys)
            if (
                u.min() < 0
                or v.min() < 0
                or u.max() > cols - 1
                or v.max() > rows - 1
            ):
                continue
            profiles = cv2.remap(
                grey,
                u.astype(np.float32),
                v.astype(np.float32),
                cv2.INTER_LINEAR,
            ).mean(axis=0)
            white = np.median(profiles[: len(offsets) // 4])
            black = np.median(profiles[-len(offsets) // 4 :])
            if white - black < 50:
                continue
            level = (white - profiles) / (white - black)
            s16 = np.interp(0.16, level, offsets)
            s84 = np.interp(0.84, level, offsets)
            if np.all(
                np.diff(level[len(offsets) // 4 : -len(offsets) // 4]) > -0.05
            ):
                sigmas.append(0.5 * (s84 - s16))
    return float(np.median(sigmas)) if sigmas else 0.0
