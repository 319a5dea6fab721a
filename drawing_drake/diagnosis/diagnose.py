"""The diagnosis: where the gap lies, which effect causes it, how far it
shrinks, on runs held out from every fit.

1. Each run's commands are replayed through the nominal simulated world
   (the station with no effects, its force map and wear fitted on all runs:
   the arm's response barely depends on them).
2. Each stage (``catalog.STAGES``) is fitted nominally on the training runs
   of every fold and its residual taken on the held-out runs: the held-out
   gap per signal, against the noise floor (``gap``).
3. For every stage with a significant gap, every catalogued effect of that
   stage is added and fitted the same way; effects are ranked by held-out
   gap shrink less a complexity penalty. The best is taken. When what it
   leaves is material (``MATERIAL`` of the gap), pairs of the leading
   effects are tried, and the best pair is taken if it removes at least
   half of what the single effect left. The choice must remove
   ``EXPLAINED_SHRINK`` of the gap, or leave less than the floor having
   removed ``RESOLVED_SHRINK`` of it (the rest is the camera's or the
   arm's own error, which no effect removes), or, being the effect whose
   held-out prediction detected the gap under noise, leave nothing the
   runs can detect with ``EXPLAINED_SHRINK`` inside the shrink's interval
   (a noisy sensor's runs cannot tell the shrink), or the stage's gap is
   unexplained. A force gap no effect's prediction detects may be
   detected by a trend along the strokes (``trend``), which no effect
   makes.
4. Intervals come from resampling the held-out runs.
"""

import dataclasses as dc
import math

from drawing_drake.diagnosis import catalog, fitting, gap, trend
from drawing_drake.diagnosis.crossval import (
    cross_validate,
    cross_validate_all,
    fold_indices,
)
from drawing_drake.diagnosis.replay import replay_runs
from drawing_drake.diagnosis.runs import load_runs
from drawing_drake.diagnosis.verdict import build_report
from drawing_drake.errors import InputError

#: The shrink the best effect must reach for a gap to count as explained;
#: or this smaller one, when what it leaves is under the floor.
EXPLAINED_SHRINK = 0.7
RESOLVED_SHRINK = 0.5
#: Pairs of effects are tried when the best single one leaves more than
#: this fraction of the gap, among this many leading candidates, and taken
#: when the best pair cuts what it left by ``FURTHER_SHRINK``.
MATERIAL = 0.2
PAIR_CANDIDATES = 4
FURTHER_SHRINK = 0.5
#: Shrink given up per parameter beyond the first, in the ranking.
COMPLEXITY_PENALTY = 0.02
#: A material gap the block scatter cannot detect (one that varies a lot
#: from run to run) is detected by an effect whose held-out shrink has
#: this as its 95 % interval's low end: noise does not shrink on held-out
#: runs.
DETECTED_SHRINK = EXPLAINED_SHRINK


def check_effect_names(names) -> list[str]:
    """The catalogued effects to try: ``names`` checked, or all."""
    if names is None:
        return [e.name for e in catalog.CATALOG]
    valid = [e.name for e in catalog.CATALOG]
    known = valid + list(catalog.PLANNING_MODEL_EFFECTS)
    for name in names:
        if name not in known:
            raise InputError(
                f"--effects {name!r}: not a catalogued effect; the catalogue "
                f"has {known}."
            )
    return [name for name in names if name in valid]


def default_heldout(count: int) -> int:
    """Runs held out per fold when not given: about a fifth."""
    return max(1, count // 5)


def diagnose(
    directories,
    *,
    heldout: int | None = None,
    effects=None,
    tolerances=None,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
) -> "Diagnosis":
    """Diagnose the run directories; returns the report and what its plots
    need. See the module docstring.

    Args:
      tolerances: per signal (``pose``, ``force``, ``width``), the material
        tolerance overriding ``gap.default_tolerances``: a number (SI), or
        a string ``"P%"`` (force and width: of the nominal force or the
        reference width).
    """
    directories = list(directories)
    if heldout is None:
        heldout = default_heldout(len(directories))
    names = check_effect_names(effects)
    runs = load_runs(directories, heldout=heldout)
    tolerance = resolve_tolerances(runs, tolerances)
    replays, notes = replay_runs(
        runs, jobs=jobs, scheduler=scheduler, progress=progress
    )
    folds = fold_indices(len(runs), heldout)
    parallel = {"jobs": jobs, "scheduler": scheduler}
    stages = {}
    wear_force = None
    for stage, signal, unit in catalog.STAGES:
        candidates = [n for n in names if catalog.BY_NAME[n].stage == stage]
        data = (runs, replays, folds)
        if stage == "tracking":
            data = _replayed_only(runs, replays, heldout)
        if stage == "width":
            stages[stage], wear_force = _diagnose_width(
                candidates, data, tolerance[signal], stages["force"], parallel
            )
            continue
        stages[stage] = _diagnose_stage(
            stage, signal, unit, candidates, data, tolerance[signal], parallel
        )
    return Diagnosis(
        runs=runs,
        replays=replays,
        stages=stages,
        heldout=heldout,
        folds=folds,
        report=build_report(
            runs, replays, stages, heldout, folds, notes, wear_force
        ),
    )


def _diagnose_width(candidates, data, tolerance, force_stage, parallel):
    """The width stage and the force it wears by (``choose_wear_force``):
    the force map's prediction when the force stage holds. When that
    leaves the width gap unexplained it is diagnosed again by the measured
    force, which is kept if it explains the gap: a steep wear law (F^3)
    cubes the map's error on each run, and on the lab world's F^3 set the
    held-out shrink was 45 % by the map against 71 % by the sensor."""
    runs = data[0]
    wear_force = fitting.choose_wear_force(runs, force_stage)
    args = ("width", "width", "m", candidates, data, tolerance, parallel)
    result = _diagnose_stage(*args)
    if wear_force != "modelled" or result["status"] != "unexplained":
        return result, wear_force
    kept = [(run.force_zero, run.wear_force) for run in runs]
    measured = fitting.choose_wear_force(runs)
    other = _diagnose_stage(*args)
    if other["status"] == "explained":
        return other, measured
    for run, (zero, force) in zip(runs, kept, strict=True):
        run.force_zero, run.wear_force = zero, force
    return result, wear_force


def resolve_tolerances(runs, overrides=None) -> dict:
    """The material tolerance per signal (SI): ``gap.default_tolerances``
    with ``overrides`` (see ``diagnose``) applied."""
    tolerance = gap.default_tolerances(runs)
    relative_to = {
        "force": tolerance["force"] / gap.FORCE_TOLERANCE_FRACTION,
        "width": tolerance["width"] / gap.WIDTH_TOLERANCE_FRACTION,
    }
    for signal, value in (overrides or {}).items():
        if signal not in tolerance:
            raise InputError(
                f"--tolerance {signal}: not a signal; the signals are "
                f"{list(tolerance)}."
            )
        if isinstance(value, str) and value.strip().endswith("%"):
            if signal == "pose":
                raise InputError(
                    f"--tolerance pose={value}: a pose tolerance is a "
                    "length in m, not a percentage."
                )
            fraction = _number(signal, value.strip()[:-1]) / 100.0
            tolerance[signal] = fraction * relative_to[signal]
        else:
            tolerance[signal] = _number(signal, value)
    return tolerance


def _number(signal, text) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(
            f"--tolerance {signal}={text}: must be a positive number (m for "
            "pose and width, N for force) or a percentage such as 2%."
        )
    return value


def _replayed_only(runs, replays, heldout):
    """The tracking stage's data: the runs whose replay succeeded, and
    their folds; None when too few to cross-validate."""
    kept = [k for k, replay in enumerate(replays) if replay is not None]
    if len(kept) < heldout + 2:
        return None
    return (
        [runs[k] for k in kept],
        [replays[k] for k in kept],
        fold_indices(len(kept), heldout),
    )


@dc.dataclass
class Diagnosis:
    """A diagnosis: ``report`` is report.json's content; the rest feeds the
    plots."""

    runs: list
    replays: list
    stages: dict
    heldout: int
    folds: list
    report: dict


def explains(before: float, after: dict, tolerance: float, stats=None):
    """Whether shrinking a gap from ``before`` to ``after`` (pooled)
    explains it: by ``EXPLAINED_SHRINK``; or by ``RESOLVED_SHRINK`` to a
    gap that is no longer significant (``gap.judge``); or, when what is
    left is not detectable, with ``EXPLAINED_SHRINK`` inside the shrink's
    95 % interval from resampling ``stats`` (the nominal and the effect's
    held-out ResidualStats), given only for the effect whose held-out
    prediction detected the gap (``_paired_detection``). Under a noisy
    sensor the noise's own scatter in a window's mean square is as big as
    a small gap: a tilt detected by pairing on 20 UR5e runs (0.15 N) left
    0.12 N that the runs could not resolve (0.19 N), a shrink of 17 % in
    [-3, 100] %. The runs then cannot tell the shrink, only that nothing
    they can see is left."""
    shrink = gap.shrink(before, after["gap"])
    judged = gap.judge(after, tolerance)
    if shrink >= EXPLAINED_SHRINK:
        return True
    if not judged["significant"] and shrink >= RESOLVED_SHRINK:
        return True
    if stats is None or judged["detectable"]:
        return False
    return gap.bootstrap_shrink(*stats)[1] >= EXPLAINED_SHRINK


def _complexity(effect, cv) -> int:
    return effect.complexity(cv.full.variants.get(effect.name))


def _simplest_first(ranking, nominal, before, tolerance):
    """``ranking`` with the leader replaced by a simpler effect that
    explains the gap (``explains``) with a shrink within the leader's 95 %
    interval, when there is one: the runs cannot prefer the leader, so
    the fewer parameters win (a tip offset against a camera's bias and
    scale, which both widen every line)."""
    if len(ranking) < 2:
        return ranking
    leader = ranking[0]
    low = gap.bootstrap_shrink(nominal.stats, leader["cv"].stats)[0]

    def size(entry):
        return _complexity(catalog.BY_NAME[entry["name"]], entry["cv"])

    simpler = [
        entry
        for entry in ranking[1:]
        if size(entry) < size(leader)
        and entry["shrink"] >= low
        and explains(before["gap"], entry["after"], tolerance)
    ]
    if not simpler:
        return ranking
    first = simpler[0]
    return [first] + [entry for entry in ranking if entry is not first]


def _ranking(stage, candidates, data, nominal, tolerance, parallel) -> list:
    """Each candidate effect cross-validated on ``data`` (runs, replays,
    folds), best first (``_rank``)."""
    cvs = cross_validate_all(
        stage, [[name] for name in candidates], data, nominal.white, parallel
    )
    return _rank(list(zip(candidates, cvs, strict=True)), nominal, tolerance)


def _rank(cvs, nominal, tolerance) -> list:
    """(name, CrossValidation) pairs scored against ``nominal``'s held-out
    gap, best first (``_simplest_first``)."""
    before = nominal.pooled()
    ranking = []
    for name, cv in cvs:
        after = cv.pooled()
        value = gap.shrink(before["gap"], after["gap"])
        effect = catalog.BY_NAME[name]
        ranking.append(
            {
                "name": name,
                "cv": cv,
                "after": after,
                "shrink": value,
                "score": value
                - COMPLEXITY_PENALTY * (_complexity(effect, cv) - 1),
            }
        )
    ranking.sort(key=lambda e: -e["score"])
    return _simplest_first(ranking, nominal, before, tolerance)


def _pairs(nominal, cv) -> list:
    """``gap.pair`` of each run's held-out residual, nominal and ``cv``'s."""
    return [
        gap.pair(before, after, stats.noise_variance)
        for before, after, stats in zip(
            nominal.residuals, cv.residuals, cv.stats, strict=True
        )
    ]


def _paired_detection(ranking, nominal, tolerance):
    """A gap the window's block scatter cannot detect under a noisy sensor,
    detected by an effect's held-out prediction (``gap.pair``): the
    candidate whose prediction the held-out nominal residual follows by
    the most standard errors, when that is over ``gap.DETECT_Z`` and the
    mean square it removes is material. The gap is then what that effect
    removes plus what it leaves, and every effect is measured against it
    on the same samples, the noise cancelled (``gap.paired_after``).

    Returns (its name, its pooled pairing, the nominal CrossValidation with
    that gap, a function giving any effect's CrossValidation against it),
    or None."""
    pairs = {entry["name"]: _pairs(nominal, entry["cv"]) for entry in ranking}
    figures = {name: gap.paired_pooled(p) for name, p in pairs.items()}
    name = max(figures, key=lambda n: figures[n]["z"])
    best = figures[name]
    if not (
        best["z"] > gap.DETECT_Z
        and best["removed"] > 0
        and math.sqrt(best["removed"]) > tolerance
    ):
        return None
    return (name, best, *_rebased(nominal, pairs[name]))


def _rebased(nominal, pairs):
    """The nominal CrossValidation whose gap is what a detector's ``pairs``
    removed plus what they left, and a function giving any effect's
    CrossValidation against it (``gap.paired_after``)."""
    before = dc.replace(nominal, stats=gap.paired_before(nominal.stats, pairs))

    def against(cv):
        stats = gap.paired_after(before.stats, cv.stats, _pairs(nominal, cv))
        return cv if stats is None else dc.replace(cv, stats=stats)

    return before, against


def _trend_detection(stage, data, nominal, tolerance):
    """A force gap no catalogued effect's prediction detects, detected by
    a trend along the strokes (``trend``): as ``_paired_detection``, with
    the trend's name and slope."""
    if stage != "force":
        return None
    runs, _, folds = data
    found = trend.fit_trend(runs, nominal, folds)
    if not trend.detects(found, tolerance):
        return None
    figures = dict(found.figures, slope=found.slope, z=abs(found.z))
    return (trend.NAME, figures, *_rebased(nominal, found.pairs))


def _diagnose_stage(
    stage, signal, unit, candidates, data, tolerance, parallel=None
):
    """One stage's nominal gap, its significance and, when significant,
    the ranked effects and the choice; ``data`` is (runs, replays, folds),
    or None when the stage cannot be judged (no run replayed);
    ``parallel``: ``run_all``'s jobs and scheduler for the effects' fits."""
    parallel = parallel or {}
    result = {
        "stage": stage,
        "signal": signal,
        "unit": unit,
        "tolerance": tolerance,
        "ranking": [],
        "chosen": [],
        "status": "within_noise",
        "reason": None,
        "detected_by": None,
        "detected_z": None,
        "trend_slope": None,
    }
    if data is None:
        nan = math.nan
        result.update(
            runs=[],
            replays=[],
            nominal=None,
            final=None,
            before=gap.pooled([]),
            floor=tolerance,
            gap_interval=[nan, nan],
            significant=False,
            judged={"detectable": False, "material": False},
            status="not_judged",
            reason="too few runs replayed",
            ripple={"ratio": nan, "rms": nan, "counts": False},
        )
        return result
    runs, replays, folds = data
    nominal = cross_validate(stage, [], runs, replays, folds)
    ripple = gap.ripple(nominal.stats, tolerance)
    if gap.noise_is_white(nominal.stats):
        nominal = dc.replace(
            nominal, stats=gap.with_white_noise(nominal.stats), white=True
        )
    before = nominal.pooled()
    judged = gap.judge(before, tolerance)
    result.update(
        ripple=ripple,
        runs=runs,
        replays=replays,
        nominal=nominal,
        final=nominal,
        before=before,
        floor=max(before["resolvable"], tolerance),
        gap_interval=gap.bootstrap_gap(nominal.stats),
        significant=judged["significant"],
        judged=judged,
        reason=judged["reason"],
    )
    ranking = None
    against = None
    if not judged["significant"]:
        if ripple["counts"]:
            # No catalogued effect acts finer than the window.
            result.update(
                significant=True, status="unexplained", reason="ripple"
            )
            return result
        if not candidates:
            return result
        ranking = _ranking(
            stage, candidates, data, nominal, tolerance, parallel
        )
        low = gap.bootstrap_shrink(nominal.stats, ranking[0]["cv"].stats)[0]
        if judged["material"] and low >= DETECTED_SHRINK:
            result.update(
                significant=True, reason=None, detected_by=ranking[0]["name"]
            )
        else:
            paired = _paired_detection(
                ranking, nominal, tolerance
            ) or _trend_detection(stage, data, nominal, tolerance)
            if paired is None:
                return result
            name, figures, nominal, against = paired
            before = nominal.pooled()
            ranking = _rank(
                [(entry["name"], against(entry["cv"])) for entry in ranking],
                nominal,
                tolerance,
            )
            result.update(
                nominal=nominal,
                final=nominal,
                before=before,
                floor=max(before["resolvable"], tolerance),
                gap_interval=gap.bootstrap_gap(nominal.stats),
                significant=True,
                judged={
                    "detectable": True,
                    "material": True,
                    "significant": True,
                    "reason": None,
                },
                reason=None,
                detected_by=name,
                detected_z=figures["z"],
                trend_slope=figures.get("slope"),
            )
    if not candidates:
        result["status"] = "unexplained"
        return result
    if ranking is None:
        ranking = _ranking(
            stage, candidates, data, nominal, tolerance, parallel
        )
    result["ranking"] = ranking
    best = ranking[0]
    chosen, final = [best["name"]], best["cv"]
    left = final.pooled()
    still = gap.judge(left, tolerance)["significant"]
    if still and left["gap"] > MATERIAL * before["gap"]:
        # What the best single effect leaves is material: another effect
        # may act too. Try every pair of the leading candidates, since
        # the best pair need not contain the best single effect.
        leaders = [entry["name"] for entry in ranking[:PAIR_CANDIDATES]]
        named = [
            [first, second]
            for i, first in enumerate(leaders)
            for second in leaders[i + 1 :]
        ]
        pairs = []
        for names, cv in zip(
            named,
            cross_validate_all(stage, named, data, nominal.white, parallel),
            strict=True,
        ):
            if against is not None:
                cv = against(cv)
            pairs.append((cv.pooled()["gap"], names, cv))
        if pairs:
            value, names, cv = min(pairs, key=lambda p: p[0])
            if value <= (1.0 - FURTHER_SHRINK) * left["gap"]:
                chosen, final = names, cv
    # Only the effect whose prediction detected the gap held out may
    # explain it without a measured shrink.
    detector = chosen == [result["detected_by"]] and result["detected_z"]
    if not explains(
        before["gap"],
        final.pooled(),
        tolerance,
        (nominal.stats, final.stats) if detector else None,
    ):
        result["status"] = "unexplained"
        return result
    result["chosen"] = chosen
    result["final"] = final
    result["status"] = "explained"
    return result
