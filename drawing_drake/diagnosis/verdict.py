"""The diagnosis's answer: one verdict per signal, the overall verdict that
summarises them, and report.json's content (docs/design.md)."""

import math

from drawing_drake.diagnosis import catalog, fitting, gap
from drawing_drake.diagnosis.arm import arm_figures
from drawing_drake.diagnosis.replay import nominal_scenario

FORMAT = "drawing-drake-diagnosis/1"


def build_report(
    runs, replays, stages, heldout, folds, notes, wear_force
) -> dict:
    """report.json's content (docs/design.md) from the stages' results."""
    from drawing_drake.diagnosis.advice import advice

    gaps = {}
    where_stages = []
    spans = []
    for stage, signal, _ in catalog.STAGES:
        s = stages[stage]
        gaps[signal] = {
            "stage": stage,
            "unit": s["unit"],
            "rms": s["before"]["rms"],
            "noise": s["before"]["noise"],
            "noise_white": bool(
                s["nominal"] is not None and s["nominal"].white
            ),
            "gap": s["before"]["gap"],
            "gap_interval": s["gap_interval"],
            "resolvable": s["before"]["resolvable"],
            "tolerance": s["tolerance"],
            "floor": s["floor"],
            "detectable": s["judged"]["detectable"],
            "material": s["judged"]["material"],
            "significant": s["significant"],
            "ripple": s["ripple"],
            "detected_by": s["detected_by"],
            "detected_z": s["detected_z"],
            "trend_slope": s.get("trend_slope"),
        }
        where_stages.append(
            {"stage": stage, "signal": signal, "significant": s["significant"]}
        )
        if s["significant"]:
            for run, r, st in zip(
                s["runs"],
                s["nominal"].residuals,
                s["nominal"].stats,
                strict=True,
            ):
                spans += gap.spans(
                    run, r, signal, math.sqrt(st.noise_variance), s["floor"]
                )
    spans.sort(key=lambda x: -x["peak_over_floor"])
    gaps["planning_model"] = _planning_model_gap(runs, stages)
    first = next((w["stage"] for w in where_stages if w["significant"]), None)
    effects = []
    for stage, _, _ in catalog.STAGES:
        s = stages[stage]
        for entry in s["ranking"]:
            effect = catalog.BY_NAME[entry["name"]]
            effects.append(
                {
                    "name": entry["name"],
                    "stage": stage,
                    "signal": s["signal"],
                    "params": entry["cv"].full.effect_params(effect),
                    "heldout_gap_before": s["before"]["gap"],
                    "heldout_gap_after": entry["after"]["gap"],
                    "shrink": entry["shrink"],
                    "shrink_interval": gap.bootstrap_shrink(
                        s["nominal"].stats, entry["cv"].stats
                    ),
                    "complexity": effect.complexity(
                        entry["cv"].full.variants.get(effect.name)
                    ),
                    "score": entry["score"],
                    "chosen": entry["name"] in s["chosen"],
                }
            )
    effects.sort(key=lambda e: (not e["chosen"], -e["score"]))
    verdict = _verdict(stages)
    nominal = {
        **stages["force"]["nominal"].full.nominal(),
        **stages["width"]["nominal"].full.nominal(),
    }
    report = {
        "format": FORMAT,
        "runs": [
            {
                "name": run.name,
                "path": str(run.path),
                "source": run.source,
                "gamma_deg": math.degrees(run.tool.gamma),
                "d0": run.tool.d0,
                "samples": len(run.t),
                "replayed": replay is not None,
                "force_zero": run.force_zero,
            }
            for run, replay in zip(runs, replays, strict=True)
        ],
        "heldout": heldout,
        "folds": len(folds),
        "nominal": {
            **nominal,
            "wear_force": wear_force,
        },
        "arm": arm_figures(
            [nominal_scenario(run, **nominal) for run in runs],
            lab_tracking_lag(stages["tracking"]),
        ),
        "gap": gaps,
        "where": {"stages": where_stages, "first": first, "spans": spans[:12]},
        "effects": effects,
        "verdict": verdict,
        "notes": list(notes),
    }
    report["verdict"]["advice"] = advice(report)
    return report


def lab_tracking_lag(tracking) -> dict | None:
    """The lab's arm against the modelled one, as ``tracking_lag``'s
    parameters: the fitted ones when ``tracking_lag`` explains the tracking
    gap, or when the gap is detectable but not material (the lab may still
    want its simulator's arm set right); none beyond the modelled arm when
    the gap is not detectable; unknown (None) when the gap is unexplained
    or the stage was not judged."""
    if tracking["status"] == "not_judged":
        return None
    effect = catalog.BY_NAME["tracking_lag"]
    if "tracking_lag" in tracking["chosen"]:
        (entry,) = [
            e for e in tracking["ranking"] if e["name"] == "tracking_lag"
        ]
        return entry["cv"].full.effect_params(effect)
    if tracking["significant"]:
        return None
    if tracking["judged"]["detectable"] and tracking["runs"]:
        replays = tracking["replays"]
        fit = fitting.fit_stage(
            "tracking", ["tracking_lag"], tracking["runs"], replays
        )
        return fit.effect_params(effect)
    return {
        "latency": 0.0,
        "lag": 0.0,
        "compliance": 0.0,
        "deviation_scale": 1.0,
    }


def _signal_verdict(s) -> dict:
    """One signal's answer: its stage, status (``within_noise``,
    ``explained``, ``unexplained`` or ``not_judged``), why a gap that is not
    significant is within noise, the effects, and the held-out gap before
    and after them."""
    before = s["before"]["gap"]
    left = s["before"] if s["final"] is None else s["final"].pooled()
    after = left["gap"]
    interval = None
    if s["significant"]:
        interval = gap.bootstrap_shrink(s["nominal"].stats, s["final"].stats)
    return {
        "stage": s["stage"],
        "status": s["status"],
        "reason": s["reason"],
        "effects": list(s["chosen"]),
        "heldout_gap_before": before,
        "heldout_gap_after": after,
        "after_reason": gap.judge(left, s["tolerance"])["reason"]
        if s["significant"] and s["status"] == "explained"
        else None,
        "shrink": gap.shrink(before, after) if s["significant"] else None,
        "shrink_interval": interval,
    }


def _verdict(stages) -> dict:
    """The overall verdict, summarising the per-signal ones: unexplained
    when any significant gap is, explained when every one is, within noise
    when none is significant."""
    per_signal = {s["signal"]: _signal_verdict(s) for s in stages.values()}
    significant = [s for s in stages.values() if s["significant"]]
    if not significant:
        return {
            "status": "within_noise",
            "effect": None,
            "shrink": None,
            "shrink_interval": None,
            "per_signal": per_signal,
        }
    names = []
    weights_before = weights_after = 0.0
    for s in significant:
        after = s["final"].pooled()["gap"]
        names += s["chosen"]
        weights_before += (s["before"]["gap"] / s["floor"]) ** 2
        weights_after += (after / s["floor"]) ** 2
    unexplained = any(s["status"] == "unexplained" for s in significant)
    effect = None
    if names:
        effect = names[0] if len(names) == 1 else names
    total = gap.shrink(math.sqrt(weights_before), math.sqrt(weights_after))
    intervals = [
        per_signal[s["signal"]]["shrink_interval"] for s in significant
    ]
    return {
        "status": "unexplained" if unexplained else "explained",
        "effect": None if unexplained and not names else effect,
        "shrink": total,
        "shrink_interval": [
            min(i[0] for i in intervals),
            max(i[1] for i in intervals),
        ],
        "per_signal": per_signal,
    }


def _planning_model_gap(runs, stages) -> dict:
    """The paper's max() width law against the world's swept ellipse, at
    the nominal wear fitted on all runs (docs/design.md's
    ``ellipse_projection``)."""
    K_d = stages["width"]["nominal"].full.values["K_d"]
    law_vs_world, law_vs_measured = [], []
    for run in runs:
        swept = catalog.predict_width(run, K_d)
        paper = catalog.predict_width(run, K_d, law="paper")
        law_vs_world.append(gap.summarise(paper - swept))
        law_vs_measured.append(gap.summarise(run.width - paper))
    return {
        "effect": "ellipse_projection",
        "width_law": "max(alpha cos psi, beta sin psi)",
        "rms_against_world": gap.pooled(law_vs_world)["rms"],
        "rms_against_measured": gap.pooled(law_vs_measured)["rms"],
        "unit": "m",
    }
