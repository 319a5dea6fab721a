"""A plain-language paragraph a lab engineer can act on, from a report."""

import math

from drawing_drake.diagnosis import catalog


def _mm(value: float) -> str:
    return f"{value * 1e3:.3g} mm"


def _um(value: float) -> str:
    return f"{value * 1e6:.0f} um"


def _gap_text(signal: str, value: float) -> str:
    if signal == "force":
        return f"{value:.3f} N"
    if signal == "pose":
        return _um(value)
    return _um(value)


def effect_sentence(effect: dict, arm: dict | None = None) -> str:
    """What a fitted effect means and what to do about it (``arm``: the
    report's arm figures, which ``tracking_lag`` names)."""
    name, p = effect["name"], effect["params"]
    if name == "surface_height":
        heights = catalog.surface_extremes(p)
        side = max(heights, key=lambda k: abs(heights[k]))
        h = heights[side]
        parts = []
        if abs(h) >= 5e-6:
            where = "higher" if h > 0 else "lower"
            parts.append(
                f"it is {_mm(abs(h))} {where} at the {side} edge than at its "
                f"centre (slope {p['slope'][0]:.2g}, {p['slope'][1]:.2g}; "
                f"curvature {p['curvature']:.2g} 1/m)"
            )
        for bump in p["bumps"]:
            kind = "bump" if bump["height"] > 0 else "dip"
            x, y = (1e3 * c for c in bump["center"])
            parts.append(
                f"a {_mm(abs(bump['height']))} {kind} of radius "
                f"{_mm(bump['radius'])} stands at ({x:.0f}, {y:.0f}) mm"
            )
        detail = "; ".join(parts) or "its height varies"
        return (
            f"The paper is not flat: {detail}. Probe the surface map "
            "(`drawing-drake calibrate surface`, on a finer grid for a "
            "bump) and plan with it."
        )
    if name == "force_nonlinearity":
        if p["law"] == "stiffening":
            return (
                "The force is not linear in penetration: it grows as depth "
                f"to the power {p['exponent']:.2f}. Calibrate the force over "
                "the depths the strokes use, or plan with a nonlinear map."
            )
        return (
            f"The force levels off towards {p['max_force']:.2f} N as the "
            "tip presses deeper (a saturating paper or holder). Keep the "
            "strokes below it, or plan with a saturating map."
        )
    if name == "wear_law":
        parts = []
        if abs(p["force_exponent"] - 1.0) > 0.05:
            parts.append(
                f"wear grows as force to the power {p['force_exponent']:.2f}"
            )
        if abs(p["speed_exponent"]) > 0.05:
            grows = "as" if parts else "wear grows as"
            parts.append(
                f"{grows} speed to the power {p['speed_exponent']:.2f} (K_d at "
                f"{catalog.REFERENCE_SPEED * 1e3:g} mm/s)"
            )
        detail = " and ".join(parts) or "the wear is not linear in force"
        return (
            f"The graphite does not wear as K_d F |dxy|: {detail}. Fit the "
            "wear law on strokes at several forces and speeds "
            "(`drawing-drake calibrate wear`)."
        )
    if name == "tracking_lag":
        return (
            "The arm does not follow its commands as the simulated arm "
            f"does: it answers {_signed_ms(p['latency'])} in latency and "
            f"{_signed_ms(p['lag'])} in lag, deviates "
            f"{p['deviation_scale']:.2f} times as much as it, and yields "
            f"{_signed_um_per_n(p['compliance'])} under the contact force. "
            "Set the simulated driver's figures to the lab's below, or "
            "check the servoJ lookahead time and gain, the control rate and "
            "the network." + _arm_comparison(arm)
        )
    if name == "tip_offset":
        deeper = "deeper" if p["offset"] > 0 else "shallower"
        return (
            f"The tip is sharpened {_mm(abs(p['offset']))} {deeper} than the "
            "logs' d0 says. Measure the sharpened tip and set tool.d0, or "
            "fit it (`drawing-drake calibrate wear --fit-d0`)."
        )
    if name == "camera_bias":
        return (
            f"The camera reads a 1 mm line {_signed_um(_camera_error(p))} "
            f"and a 0.5 mm one {_signed_um(_camera_error(p, 0.5e-3))}, "
            f"wherever they are drawn (it reads w as {1 + p['width_scale']:.3f}"
            f" w {_signed_um(p['width_bias'], spaced=True)}). "
            "Check focus, exposure and the threshold, and recalibrate the "
            "camera on the marker sheet."
        )
    if name == "graphite_spread":
        return (
            f"The line grows {_um(p['per_newton'])} wider per newton beyond "
            "the contact geometry: the graphite smears under pressure. "
            "Model the width as growing with force, or press lighter."
        )
    return f"{name}: {p}"


#: What tells an effect from another that explains a gap as well.
TELLS_APART = {
    "tip_offset": "measure the sharpened tip's depth d0",
    "camera_bias": "photograph a printed line of known width",
    "graphite_spread": "draw one line at several forces",
    "wear_law": "draw lines at several forces and speeds",
}


def _rivals(report: dict, signal: str, detail: dict) -> list[str]:
    """A sentence for each effect not chosen on ``signal`` whose held-out
    shrink is at least the low end of the chosen one's interval: the runs
    cannot tell them apart (a tip offset and a camera's scale both widen
    every line)."""
    low = (detail.get("shrink_interval") or [math.inf])[0]
    sentences = []
    for effect in report["effects"]:
        if effect["signal"] != signal or effect["chosen"]:
            continue
        if not effect["shrink"] >= low:
            continue
        checks = [
            TELLS_APART[n]
            for n in (*detail["effects"], effect["name"])
            if n in TELLS_APART
        ]
        sentences.append(
            f"{effect['name']} explains it about as well "
            f"({effect['shrink']:.0%}, against {detail['shrink']:.0%}): "
            "these runs cannot tell them apart, and the simpler is named"
            + (f"; to tell, {' or '.join(checks)}." if checks else ".")
        )
    return sentences


def _camera_error(p, width=1e-3) -> float:
    """What a ``camera_bias`` fit adds to a ``width`` (m) line."""
    return p["width_scale"] * width + p["width_bias"]


def _signed_um(value: float, spaced=False) -> str:
    sign = ("+" if value >= 0 else "-") + (" " if spaced else "")
    return f"{sign}{abs(value) * 1e6:.0f} um"


def _signed_ms(seconds: float) -> str:
    word = "later" if seconds >= 0 else "sooner"
    return f"{abs(seconds) * 1e3:.1f} ms {word}"


def _signed_um_per_n(m_per_n: float) -> str:
    word = "more" if m_per_n >= 0 else "less"
    return f"{abs(m_per_n) * 1e6:.1f} um/N {word}"


def _arm_figures_text(figures: dict) -> str:
    bandwidth = figures["bandwidth"]
    stiffness = figures["tip_stiffness"]
    return (
        f"{figures['latency'] * 1e3:.0f} ms latency, "
        + ("no low-pass" if bandwidth is None else f"{bandwidth:.2g} Hz")
        + ("" if stiffness is None else f", {stiffness / 1e3:.0f} kN/m")
    )


def _arm_comparison(arm: dict | None) -> str:
    """The lab's arm against the modelled one and servoJ's, in words."""
    if arm is None or arm.get("lab") is None:
        return ""
    return (
        f" The lab's arm: {_arm_figures_text(arm['lab'])} at the tip; "
        f"the modelled arm: {_arm_figures_text(arm['modelled'])}; servoJ "
        f"at lookahead 0.1 s, gain 300: {_arm_figures_text(arm['servoj'])} "
        "(models/scenarios/arms/ur5e_servoj.yaml)."
    )


def _why_within(signal: str, g: dict) -> str:
    """Why a gap is within noise: what it fails of detectable (the runs'
    own scatter resolves) and material (the tolerance)."""
    parts = []
    if not g.get("detectable", False):
        parts.append(
            f"not detectable: these runs resolve "
            f"{_gap_text(signal, g['resolvable'])}"
        )
    if not g.get("material", False):
        parts.append(
            f"not material: tolerance {_gap_text(signal, g['tolerance'])}"
        )
    return "; ".join(parts) or "significant"


def _detection(g) -> list[str]:
    """How a gap its own scatter could not detect was detected."""
    if not g.get("detected_by"):
        return []
    if g["detected_by"] == "stroke_trend":
        per_100_mm = 0.1 * g["trend_slope"]
        return [
            f"The sensor's noise hides the gap in its own scatter; held out, "
            f"the force {'rises' if per_100_mm > 0 else 'falls'} along "
            f"every stroke by {abs(per_100_mm):.2f} N per 100 mm drawn "
            f"({abs(g['detected_z']):.1f} standard errors), which no "
            "catalogued effect does: look for something that changes as a "
            "stroke goes on (the tip's face receding as it wears, the "
            "sensor warming, the paper compressing)."
        ]
    if g.get("detected_z") is not None:
        return [
            f"The sensor's noise hides the gap in its own scatter; held out, "
            f"the residual follows {g['detected_by']}'s prediction by "
            f"{g['detected_z']:.1f} standard errors, which noise does not."
        ]
    return [
        "The gap varies too much from stroke to stroke for its own scatter "
        "to tell it from noise; that the effect shrinks it on held-out runs "
        "does."
    ]


#: A shrink interval wider than this says the runs cannot tell the shrink.
UNTOLD_SHRINK_WIDTH = 0.5


def _untold_shrink(detail) -> list[str]:
    """What a wide shrink interval says, when what is left is not
    detectable."""
    low, high = detail["shrink_interval"]
    if "not detectable" not in detail["after_reason"] or (
        high - low <= UNTOLD_SHRINK_WIDTH
    ):
        return []
    return [
        f"These runs cannot tell how much of the gap it is (95 % interval "
        f"{low:.0%} to {high:.0%}): what it leaves is within their noise. "
        "More runs, strokes that cross the effect more, or a quieter "
        "sensor would measure it."
    ]


def advice(report: dict) -> str:
    """The report's plain-language paragraph."""
    verdict = report["verdict"]
    gaps = report["gap"]
    if verdict["status"] == "within_noise":
        floors = ", ".join(
            f"{signal} {_gap_text(signal, g['gap'])} ("
            + _why_within(signal, g)
            + ")"
            for signal, g in gaps.items()
            if "floor" in g
        )
        return (
            "The model predicts these runs within noise: "
            f"{floors}. Nothing to fix."
        )
    sentences = []
    chosen = {e["name"]: e for e in report["effects"] if e["chosen"]}
    for signal, detail in verdict["per_signal"].items():
        size = _gap_text(signal, detail["heldout_gap_before"])
        if detail["status"] == "within_noise":
            continue
        if detail["status"] == "not_judged":
            sentences.append(
                f"The {signal} signal is not judged: {detail['reason']} "
                "(the report's notes say why)."
            )
            continue
        if detail["status"] == "explained":
            names = " and ".join(detail["effects"])
            sentences.append(
                f"The {signal} gap ({size} systematic, at the "
                f"{detail['stage']} stage) is explained by {names}: adding "
                f"it shrinks the held-out gap by {detail['shrink']:.0%}."
            )
            sentences += _detection(report["gap"][signal])
            left = detail["heldout_gap_after"]
            if detail.get("after_reason"):
                tolerance = report["gap"][signal]["tolerance"]
                sentences.append(
                    f"What it leaves ({_gap_text(signal, left)}) no longer "
                    f"counts ({detail['after_reason']}; tolerance "
                    f"{_gap_text(signal, tolerance)}): the instruments' own "
                    "error, or too small to matter."
                )
                sentences += _untold_shrink(detail)
            sentences += [
                effect_sentence(chosen[n], report.get("arm"))
                for n in detail["effects"]
            ]
            sentences += _rivals(report, signal, detail)
        elif detail["reason"] == "ripple":
            ripple = report["gap"][signal]["ripple"]
            sentences.append(
                f"The {signal} signal ripples finer than the gap's window: "
                f"{_gap_text(signal, ripple['rms'])} RMS that its noise at "
                f"the finest scale does not account for (the noise over a "
                f"few millimetres reads {ripple['ratio']:.0f} times the "
                "noise over less than one). No catalogued effect acts at "
                "that scale: look for something periodic along the paper "
                "or the path (the paper's grain, a vibration, the camera's "
                "pixel grid)."
            )
        else:
            ranked = [e for e in report["effects"] if e["signal"] == signal]
            best = ""
            if ranked and ranked[0]["shrink"] < 0.005:
                best = f"; the best candidate, {ranked[0]['name']}, does not "
                best += "shrink it"
            elif ranked:
                best = (
                    f"; the best candidate, {ranked[0]['name']}, shrinks it "
                    f"by only {ranked[0]['shrink']:.0%}"
                )
            g = report["gap"][signal]
            detector = [e for e in ranked if e["name"] == g.get("detected_by")]
            if (
                g.get("detected_z") is not None
                and detector
                and detector[0]["heldout_gap_after"] < g["floor"]
            ):
                # The effect that detected the gap under the noise leaves
                # less than these runs resolve.
                sentences.append(
                    f"The {signal} gap ({size} systematic, at the "
                    f"{detail['stage']} stage) is not explained{best}."
                )
                sentences += _detection(g)
                sentences.append(
                    f"What {g['detected_by']} leaves is within these runs' "
                    "noise, so they cannot tell whether it is all of the "
                    "gap: more runs, strokes that cross the effect more, or "
                    "a quieter sensor would."
                )
                continue
            sentences.append(
                f"The {signal} gap ({size} systematic, at the "
                f"{detail['stage']} stage) is not explained by any "
                f"catalogued effect{best}. Look for a cause outside the "
                "catalogue: compare where it lies along the strokes (the "
                "spans above) with what changes there."
            )
            sentences += _detection(g)
    return " ".join(sentences)
