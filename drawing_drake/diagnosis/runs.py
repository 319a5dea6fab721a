"""Run logs in, from any source, checked and aligned for the diagnosis.

A ``DiagnosisRun`` holds one run's samples on one time base: the commanded
tip (``plan.csv``), the measured tip and force (``measured.csv``) and the
camera's widths (``widths.csv``). The tool (m, gamma, d0) is the one
``run.yaml`` states; ``truth.yaml`` is never read.

Two things are read where the tip really went, not where it was sent, so
that an arm that lags or strays is not mistaken for a wear or camera gap:

- the width at a sample is the camera's in the cross-section nearest the
  measured tip (the graphite there was laid when the tip was there),
  interpolated along the reference (``sections``);
- psi is taken against the measured path's direction: ``measured.csv``'s
  psi is the plan's corrected by the measured lean, so it is corrected
  again by how far the measured path turned from the commanded one.
"""

import dataclasses as dc
from pathlib import Path

import numpy as np

from drawing_drake.config import ToolConfig
from drawing_drake.diagnosis import sections
from drawing_drake.errors import InputError
from drawing_drake.measurement.raster import excluded_near_features
from drawing_drake.planning.motion import plan_headings
from drawing_drake.planning.plan import Plan
from drawing_drake.runlog import read_run
from drawing_drake.tool import ellipse_axes

#: Widths within this many reference widths of an end or corner are not
#: used.
END_SPAN_WIDTHS = 3.0
#: Moves and samples are looked for this many of the stroke's widest widths
#: from a cross-section.
REACH_WIDTHS = 1.0
#: A path's direction is read over this many samples either side.
TANGENT_SPAN = 3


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
      psi: psi across the measured path (rad): the measured lean against
        the measured path's direction.
      heading: the measured lean's heading in P (rad), along which the
        contact ellipse's major axis lies.
      force: measured normal force (N), positive when pressing.
      width: the camera's width in the cross-section nearest each measured
        tip (m), NaN where none.
      sections: the camera's cross-sections, for predicting widths there.
      pixel_size: the camera's pixel on the paper at the image centre (m),
        from ``camera.yaml``.
      reference_width: the wanted width at each reference sample (m).
      force_zero: the run's sensor zero (N) under the force stage's fit,
        or the zero the width stage takes off the measured force
        (``fitting.choose_wear_force``; 0 until then).
      wear_force: the force (N) the width stage wears by, per sample, or
        None for the measured one (``fitting.choose_wear_force``).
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
    heading: np.ndarray
    force: np.ndarray
    width: np.ndarray
    sections: sections.Sections
    pixel_size: float
    reference_width: np.ndarray = dc.field(default_factory=lambda: np.zeros(0))
    force_zero: float = 0.0
    wear_force: np.ndarray | None = None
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
    # Every path first: a typo is news before how many runs there are.
    missing = [str(d) for d in directories if not d.exists()]
    if missing:
        raise InputError(
            f"diagnose: no such run directory: {', '.join(missing)} (of "
            f"{len(directories)} given)."
        )
    files = [str(d) for d in directories if not d.is_dir()]
    if files:
        raise InputError(
            f"diagnose: {', '.join(files)}: not a directory; each run is a "
            "run-log directory."
        )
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
            f"from t = {float(measured['t'][0])!r} s and plan.csv "
            f"{len(plan)} from {float(plan.t[0])!r} s; the diagnosis needs "
            "one measured sample per commanded one, at the same times."
        )
    z = np.asarray(measured["z"], float)
    if not np.any(sections.contact_mask(z)):
        raise InputError(
            f"{directory}: the measured tip never goes below the paper (z "
            f"at least {np.min(z) * 1e3:.3f} mm in P, z < 0 presses): the "
            "stroke never pressed, so it says nothing about the tool."
        )
    width = np.array(log.widths["width"], dtype=float)
    if len(width) == len(log.reference):
        # Ends and corners: the camera's cross-sections cut the caps.
        span = END_SPAN_WIDTHS * float(np.nanmax(log.reference.width))
        width[excluded_near_features(log.reference, span)] = np.nan
    xyz = np.column_stack([measured["x"], measured["y"], measured["z"]])
    tool = log.info.tool
    lean = np.asarray(measured["psi"], float) - plan.psi
    heading = plan_headings(plan, tool.gamma) + lean
    psi = plan.psi + lean - _path_turn(plan.positions()[:, :2], xyz[:, :2])
    widest = max(np.nanmax(width, initial=0.0), np.max(log.reference.width))
    alpha, beta = ellipse_axes(1.0, tool.m, tool.gamma)
    order = np.argsort(log.widths["t"], kind="stable")
    cuts = sections.build(
        plan.t,
        xyz[:, :2],
        heading,
        np.asarray(log.widths["t"], float)[order],
        np.column_stack([log.widths["x"], log.widths["y"]])[order],
        REACH_WIDTHS * widest,
        roundness=float(beta / alpha),
    )
    width = cuts.on_samples(width[order])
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
        measured=xyz,
        psi=psi,
        heading=heading,
        force=np.asarray(measured["force"], float),
        width=width,
        sections=cuts,
        pixel_size=_pixel_size(log.H_paper_from_image, log.canvas.shape),
        reference_width=np.asarray(log.reference.width, float),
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


def _chord_headings(xy) -> np.ndarray:
    """Heading (rad) of a sampled path, over ``TANGENT_SPAN`` samples either
    side (clipped at the ends); NaN where the chord is under 1 um."""
    n = len(xy)
    index = np.arange(n)
    ahead = xy[np.minimum(index + TANGENT_SPAN, n - 1)]
    behind = xy[np.maximum(index - TANGENT_SPAN, 0)]
    chord = ahead - behind
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    return np.where(np.hypot(*chord.T) > 1e-6, heading, np.nan)


def _path_turn(commanded_xy, measured_xy) -> np.ndarray:
    """How far (rad) the measured path's direction is turned from the
    commanded path's, per sample; 0 where either barely moves."""
    turn = _chord_headings(measured_xy) - _chord_headings(commanded_xy)
    turn = np.remainder(turn + np.pi, 2 * np.pi) - np.pi
    return np.nan_to_num(turn, nan=0.0)
