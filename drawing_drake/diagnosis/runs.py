"""Run logs in, from any source, checked and aligned for the diagnosis.

A ``DiagnosisRun`` holds one run's samples on one time base: the commanded
tip (``plan.csv``), the measured tip and force (``measured.csv``) and the
camera's widths (``widths.csv``, resampled onto the measured samples). The
tool (m, gamma, d0) is the one ``run.yaml`` states; ``truth.yaml`` is never
read.
"""

import dataclasses as dc
from pathlib import Path

import numpy as np

from drawing_drake.config import ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.learning.fits import CONTACT_FORCE
from drawing_drake.measurement.raster import excluded_near_features
from drawing_drake.planning.plan import Plan
from drawing_drake.runlog import read_run

#: Widths within this many reference widths of an end or corner are not
#: used.
END_SPAN_WIDTHS = 3.0
#: Nor where the lean turns faster than this (rad/s), and for this many
#: samples around: a turning ellipse paints a fan wider than its extent.
TURN_RATE = 0.5
TURN_MARGIN = 12


@dc.dataclass
class DiagnosisRun:
    """One run's aligned samples, all in the paper frame P (SI).

    Attributes:
      name: the run directory's name, unique in a set.
      path: the run directory.
      source: sim, hardware or external.
      tool: the tool as the log states it.
      plan: what was commanded.
      t: sample times (s), the plan's.
      commanded: (N, 3) commanded tip [x, y, z] (m).
      measured: (N, 3) measured tip [x, y, z] (m).
      psi: measured psi (rad).
      force: measured normal force (N), positive when pressing.
      width: the camera's width at each sample (m), NaN where none.
      pixel_size: the camera's pixel on the paper at the image centre (m),
        from ``camera.yaml``.
      info: the run's ``run.yaml`` (its station layout, when it has one,
        sets up the replay).
    """

    name: str
    path: Path
    source: str
    tool: ToolConfig
    plan: Plan
    t: np.ndarray
    commanded: np.ndarray
    measured: np.ndarray
    psi: np.ndarray
    force: np.ndarray
    width: np.ndarray
    pixel_size: float
    info: object = None

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def load_runs(directories, *, heldout: int = 1) -> list[DiagnosisRun]:
    """Read, check and align run directories for a diagnosis.

    Args:
      heldout: runs held out per fold; at least ``heldout + 2`` runs are
        needed so that every fit has two runs to learn from.

    Raises:
      InputError: naming the run and what is wrong with it (not a run log,
        misaligned files, no contact, tools mixed), or how many runs are
        needed.
    """
    directories = [Path(d) for d in directories]
    if not (isinstance(heldout, int) and heldout >= 1):
        raise InputError(f"--heldout {heldout!r}: must be an integer >= 1.")
    needed = heldout + 2
    if len(directories) < needed:
        raise InputError(
            f"diagnose: {len(directories)} run(s) given; holding out "
            f"{heldout} per fold needs at least {needed} (two to fit on, "
            f"{heldout} to test on)."
        )
    seen = {}
    for directory in directories:
        key = directory.resolve()
        if key in seen:
            raise InputError(
                f"diagnose: {directory} is given twice (as {seen[key]} "
                "too); each run counts once."
            )
        seen[key] = directory
    runs = [_load(directory) for directory in directories]
    names = [run.name for run in runs]
    for run in runs:
        if names.count(run.name) > 1:
            run.name = str(run.path)
    first = runs[0]
    for run in runs[1:]:
        if abs(run.tool.m - first.tool.m) > 1e-9 * first.tool.m:
            raise InputError(
                f"diagnose: runs with different pencils are mixed: "
                f"{first.path} states tool m = {first.tool.m!r} and "
                f"{run.path} m = {run.tool.m!r}; diagnose one pencil's "
                "runs at a time."
            )
    return runs


def _load(directory: Path) -> DiagnosisRun:
    log = read_run(directory)
    plan, measured = log.plan, log.measured
    if len(measured["t"]) != len(plan) or not np.allclose(
        measured["t"], plan.t, rtol=0, atol=1e-6 * log.info.dt
    ):
        raise InputError(
            f"{directory}: measured.csv has {len(measured['t'])} samples "
            f"from t = {measured['t'][0]!r} s and plan.csv {len(plan)} from "
            f"{plan.t[0]!r} s; the diagnosis needs one measured sample per "
            "commanded one, at the same times."
        )
    force = np.asarray(measured["force"], float)
    if not np.any(force > CONTACT_FORCE):
        raise InputError(
            f"{directory}: the measured force never exceeds {CONTACT_FORCE} "
            f"N (at most {np.max(force):.3f} N): the stroke never pressed, "
            "so it says nothing about the tool."
        )
    width = np.array(log.widths["width"], dtype=float)
    if len(width) == len(log.reference):
        # Ends and corners: the camera's cross-sections cut the caps.
        span = END_SPAN_WIDTHS * float(np.nanmax(log.reference.width))
        width[excluded_near_features(log.reference, span)] = np.nan
    width = _on_samples(plan.t, log.widths["t"], width)
    psi = np.asarray(measured["psi"], float)
    turning = np.abs(np.gradient(np.unwrap(psi), plan.t)) > TURN_RATE
    if np.any(turning):
        near = np.convolve(turning, np.ones(2 * TURN_MARGIN + 1), "same") > 0
        width[near] = np.nan
    usable = int(np.count_nonzero(np.isfinite(width)))
    if usable < 10:
        raise InputError(
            f"{directory}: widths.csv has {usable} measured widths away from "
            "the stroke's ends and corners; the diagnosis needs at least 10."
        )
    return DiagnosisRun(
        name=directory.name,
        path=directory,
        source=log.info.source,
        tool=log.info.tool,
        plan=plan,
        t=np.asarray(plan.t, float),
        commanded=plan.positions(),
        measured=np.column_stack([measured["x"], measured["y"], measured["z"]]),
        psi=psi,
        force=force,
        width=width,
        pixel_size=_pixel_size(log.H_paper_from_image, log.canvas.shape),
        info=log.info,
    )


def _pixel_size(H, shape) -> float:
    """Side (m) of the square with a pixel's area on the paper, at the
    image centre."""
    rows, cols = shape[:2]

    def paper(u, v):
        p = H @ np.array([u, v, 1.0])
        return p[:2] / p[2]

    u, v = cols / 2, rows / 2
    centre = paper(u, v)
    J = np.column_stack([paper(u + 1, v) - centre, paper(u, v + 1) - centre])
    return float(np.sqrt(abs(np.linalg.det(J))))


def _on_samples(t, t_width, width) -> np.ndarray:
    """Widths at times ``t``: the nearest width sample within half a step,
    NaN elsewhere."""
    t_width = np.asarray(t_width, float)
    width = np.asarray(width, float)
    order = np.argsort(t_width)
    t_width, width = t_width[order], width[order]
    index = np.clip(np.searchsorted(t_width, t), 1, len(t_width) - 1)
    left = t_width[index - 1]
    nearest = np.where(
        np.abs(t - left) <= np.abs(t_width[index] - t), index - 1, index
    )
    step = float(t[1] - t[0])
    ok = np.abs(t_width[nearest] - t) <= 0.5 * step
    return np.where(ok, width[nearest], np.nan)
