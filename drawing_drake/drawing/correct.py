"""The camera's correction of the tip's estimated depth after a path.

The planning model's width law is linear in the tip depth d at a fixed
psi (both ellipse axes are), so each measured width w_i at the planned
psi_i gives the depth the camera saw, ``w_i / W(1, psi_i)``. Its offset
from the planned depth, ``w_i / W(1, psi_i) - plan.d_i`` (m), is taken as
the median over the samples where the width law holds, and added to the
planned depth at the path's end. Left out (``trusted_samples``):

- within ``END_WIDTHS`` of the path's widest width (m of arc) of an end
  (the photograph's end cap);
- within ``corner_span`` of a corner: the same, or more at an acute one,
  where the two legs' graphite bands touch across the photograph's
  normal out to ``w / 2 cot(theta / 2)`` from the corner (theta the
  interior angle), plus ``CORNER_MARGIN`` widths;
- where the path curves tighter than ``CURVE_WIDTHS`` widths of radius
  (the width law is a straight path's; across a tight curve the
  photograph reads wide).

Fewer than ``MIN_SAMPLES`` trusted samples with a width, or widths found
at fewer than half of them, correct nothing.

``trusted_width_error`` is a path's mean absolute width error over the
same samples, under the same rule: what ``draw --resharpen-error`` reads.

Two rules act on the corrected estimate (``CorrectionRules``):

- ``max_step``: a correction moves the estimate by at most this (m), so
  one misread path cannot throw it far; a true offset is reached over
  several paths.
- ``refit_wear``: the wear rate K_d (1/N) is re-fitted from the depth
  history: between two corrected estimates with no sharpening between,
  the camera's depth change over the planned work ``sum F |dxy|`` (N m)
  of the paths between (``WearFit``); the paths after are planned with it,
  so the estimate no longer lags a faster-wearing world by the wear
  model's error over each path.
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake import tool
from drawing_drake.measurement.raster import CORNER_TURN

#: A correction needs this many samples with a width away from the ends.
MIN_SAMPLES = 10
#: Samples within this many of the path's widest widths (m of arc) of an
#: end or corner are left out of the correction.
END_WIDTHS = 1.5
#: Beyond where an acute corner's legs touch, this many widest widths more
#: are left out (the photograph's paper level is read from the profile's
#: ends, which the other leg darkens).
CORNER_MARGIN = 1.0
#: So are samples where the path curves tighter than this many widest
#: widths of radius: the width law is a straight path's, and across a
#: tight curve the photograph reads wide (15 % at a 3 mm radius, 1 mm
#: wide).
CURVE_WIDTHS = 10.0
#: The wear fit needs this much planned work (N m) between corrected
#: estimates, and keeps K_d within this factor of the planning model's.
REFIT_MIN_WORK = 0.01
REFIT_FACTOR = 4.0


@dc.dataclass(frozen=True)
class Correction:
    """The camera's correction of the tip depth after a path.

    Attributes:
      offset: median of (the depth the camera saw - the planned depth) (m).
      samples: samples the median is over.
      applied: the part of ``offset`` applied to the estimate (m; less
        when ``max_step`` limits it).
    """

    offset: float
    samples: int
    applied: float = math.nan


@dc.dataclass(frozen=True)
class CorrectionRules:
    """How the camera's corrections act on the estimate.

    Attributes:
      max_step: the most one correction moves the estimate (m); None: no
        limit.
      refit_wear: re-fit K_d from the corrected depths (``WearFit``).
    """

    max_step: float | None = None
    refit_wear: bool = False


def corner_span(interior: float, width: float) -> float:
    """Arc (m) either side of a corner of ``interior`` angle (rad, pi: no
    turn) left out, for a path ``width`` (m) wide: ``END_WIDTHS`` widths,
    or to where the legs' bands part (``w / 2 cot(theta / 2)``) plus
    ``CORNER_MARGIN`` widths; infinite for a hairpin (theta = 0)."""
    half = 0.5 * max(float(interior), 0.0)
    if half <= 0.0:
        return math.inf
    touching = 0.5 * width / math.tan(half)
    return max(END_WIDTHS * width, touching + CORNER_MARGIN * width)


def corners(reference, width: float) -> list[tuple[float, float]]:
    """(arc (m), interior angle (rad)) of each corner of ``reference``:
    a run of steps each turning more than ``raster.CORNER_TURN``; its
    angle is the heading's whole change from ``width`` (m of arc) before
    the run to ``width`` after it."""
    arc = _arc(reference)
    heading = np.unwrap(reference.tangent_headings())
    turn = np.abs(np.diff(heading)) > CORNER_TURN
    found = []
    k = 0
    while k < len(turn):
        if not turn[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(turn) and turn[end + 1]:
            end += 1
        before = np.interp(arc[k] - width, arc, heading)
        after = np.interp(arc[end + 1] + width, arc, heading)
        change = min(abs(after - before), math.pi)
        found.append((0.5 * (arc[k] + arc[end + 1]), math.pi - change))
        k = end + 1
    return found


def trusted_samples(reference) -> np.ndarray:
    """True for the samples the correction uses (see the module)."""
    width = float(np.max(reference.width))
    arc = _arc(reference)
    trusted = (arc >= arc[0] + END_WIDTHS * width) & (
        arc <= arc[-1] - END_WIDTHS * width
    )
    for at, interior in corners(reference, width):
        trusted &= np.abs(arc - at) >= corner_span(interior, width)
    return trusted & (curvature(reference) * CURVE_WIDTHS * width < 1)


def width_per_depth(psi, tool_config, width_model: str):
    """The planning model's width (m) per metre of tip depth at ``psi``
    (rad): the width law at d = 1, since both ellipse axes scale with d."""
    c_alpha, c_beta = tool.ellipse_axes(1.0, tool_config.m, tool_config.gamma)
    psi = np.abs(np.asarray(psi, dtype=float))
    if width_model == "swept":
        return tool.swept_width(c_alpha, c_beta, psi)
    return tool.deposition_width(c_alpha, c_beta, psi)


def depth_from_widths(widths, plan, reference, scenario) -> Correction | None:
    """The camera's correction of the planned depth (see the module), or
    None with too few samples.

    Args:
      widths: measured width (m) per reference sample, NaN where not found.
      plan: the path's plan (its ``psi`` and predicted ``d``).
      reference: the path's reference stroke.
      scenario: the tool and the planner's width law the plan used.
    """
    widths = np.asarray(widths, dtype=float)
    per_depth = width_per_depth(
        plan.psi, scenario.tool, scenario.planner.width_model
    )
    inside = (per_depth > 0) & trusted_samples(reference)
    keep = inside & np.isfinite(widths)
    count = int(keep.sum())
    if count < MIN_SAMPLES or count < 0.5 * int(inside.sum()):
        return None
    seen = widths[keep] / per_depth[keep]
    offset = float(np.median(seen - np.asarray(plan.d, dtype=float)[keep]))
    return Correction(offset=offset, samples=count, applied=offset)


def trusted_width_error(widths, reference) -> float | None:
    """The mean absolute width error (m), measured less asked, over the
    samples ``trusted_samples`` keeps that have a width; None under the
    correction's own rule (fewer than ``MIN_SAMPLES`` of them, or widths
    at fewer than half the trusted samples).

    Args:
      widths: measured width (m) per reference sample, NaN where not found.
      reference: the path's reference stroke (its asked widths, m).
    """
    widths = np.asarray(widths, dtype=float)
    inside = trusted_samples(reference)
    keep = inside & np.isfinite(widths)
    count = int(keep.sum())
    if count < MIN_SAMPLES or count < 0.5 * int(inside.sum()):
        return None
    error = widths[keep] - np.asarray(reference.width, dtype=float)[keep]
    return float(np.mean(np.abs(error)))


def limited(correction: Correction, max_step: float | None) -> Correction:
    """``correction`` with ``applied`` limited to +-``max_step`` (m)."""
    if max_step is None:
        return correction
    applied = float(np.clip(correction.offset, -max_step, max_step))
    return dc.replace(correction, applied=applied)


@dc.dataclass
class WearFit:
    """K_d (1/N) fitted from corrected depths: sum of the camera's depth
    changes over the planned work between them (see the module).

    Attributes:
      K_d: the planning model's, until the fit has ``REFIT_MIN_WORK``.
      worn: summed depth change (m) between corrected estimates.
      work: the planned work (N m) over the same paths.
    """

    K_d: float
    worn: float = 0.0
    work: float = 0.0
    _pending: float = 0.0
    _since: float | None = None

    def __post_init__(self):
        self._model = self.K_d

    def sharpened(self) -> None:
        """A sharpening: no depth change spans it."""
        self._since, self._pending = None, 0.0

    def path(self, work: float, corrected: float | None) -> None:
        """One path's planned ``work`` (N m) and, when the camera corrected
        it, the corrected depth (m) after it."""
        self._pending += work
        if corrected is None:
            return
        if self._since is not None and self._pending > 0:
            self.worn += corrected - self._since
            self.work += self._pending
            if self.work >= REFIT_MIN_WORK:
                fitted = max(self.worn, 0.0) / self.work
                low = self._model / REFIT_FACTOR
                self.K_d = float(np.clip(fitted, low, REFIT_FACTOR**2 * low))
        self._since, self._pending = corrected, 0.0


def curvature(reference) -> np.ndarray:
    """|d heading / d arc| (1/m) of the reference at each sample."""
    heading = np.unwrap(reference.tangent_headings())
    return np.abs(np.gradient(heading, _arc(reference)))


def _arc(reference) -> np.ndarray:
    return np.concatenate(
        [[0.0], np.cumsum(np.hypot(np.diff(reference.x), np.diff(reference.y)))]
    )
