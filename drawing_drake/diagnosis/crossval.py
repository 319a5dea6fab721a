"""Cross-validation of one stage model: each run's residual held out of
the fit on the others (``cross_validate``), for many effect sets at once
on the machine's processes or a Dask cluster (``cross_validate_all``)."""

import dataclasses as dc
import math

from drawing_drake.diagnosis import fitting, gap
from drawing_drake.experiments.runner import run_all


def fold_indices(count: int, heldout: int) -> list[list[int]]:
    """Held-out run indices per fold: interleaved, each run held out once."""
    n = max(2, math.ceil(count / heldout))
    return [list(range(i, count, n)) for i in range(n) if i < count]


@dc.dataclass
class CrossValidation:
    """Held-out residuals of one stage model.

    Attributes:
      effects: the effects added (empty: nominal).
      stats: ResidualStats per run, each from the fold holding it out.
      residuals: the held-out residual per run.
      fits: the fit per fold.
      full: the fit on all runs (for the reported parameters).
      white: whether ``stats`` take the noise as white (the stage's
        nominal residuals passed ``gap.noise_is_white``).
    """

    effects: tuple
    stats: list
    residuals: list
    fits: list
    full: fitting.StageFit
    white: bool = False

    def pooled(self) -> dict:
        return gap.pooled(self.stats)


def cross_validate(
    stage, effects, runs, replays, folds, white=False
) -> CrossValidation:
    """Each run's residual held out of the fit of ``stage`` with
    ``effects``, summarised with its noise as white (``white``,
    ``gap.with_white_noise``) or estimated over blocks."""
    stats = [None] * len(runs)
    residuals = [None] * len(runs)
    fits = []
    for fold in folds:
        train = [k for k in range(len(runs)) if k not in fold]
        fit = fitting.fit_stage(
            stage,
            effects,
            [runs[k] for k in train],
            [replays[k] for k in train],
        )
        fits.append(fit)
        for k in fold:
            r = fitting.residual(fit, runs[k], replays[k])
            residuals[k] = r
            stats[k] = gap.summarise(r)
    full = fitting.fit_stage(stage, effects, runs, replays)
    if white:
        stats = gap.with_white_noise(stats)
    return CrossValidation(tuple(effects), stats, residuals, fits, full, white)


def _cross_validate_job(job) -> CrossValidation:
    stage, effects, data, white = job
    return cross_validate(stage, effects, *data, white=white)


def cross_validate_all(stage, effect_sets, data, white, parallel):
    """``cross_validate`` of ``stage`` with each of ``effect_sets`` on
    ``data`` (runs, replays, folds), in order; ``parallel`` is
    ``run_all``'s jobs and scheduler."""
    work = [(stage, list(effects), data, white) for effects in effect_sets]
    return run_all(
        _cross_validate_job,
        work,
        description=f"{stage} fits",
        progress=False,
        **parallel,
    )
