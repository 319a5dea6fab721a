"""The cases: each an effect of the lab's world (or none), with its truth.

A spec is a plain dict: {"effects": {name: params, ...}, "stroke_seed": k}.
The effects' shapes are documented in world.py (the world's) and camera.py
(camera_bias). The truth is the catalogue name the diagnosis should report:
the sorted names joined by "+", "none", or "unexplained" when an effect is
outside the catalogue (paper_grain, tip_chip).
"""

from __future__ import annotations

import copy
import math

UNCATALOGUED = {"paper_grain", "tip_chip"}
CATALOGUE = {
    "surface_height",
    "force_nonlinearity",
    "wear_law",
    "tracking_lag",
    "tip_offset",
    "camera_bias",
    "graphite_spread",
}

TILT = {"slope": [0.003, -0.002]}
BUMP = {"bump": {"center": [0.1, 0.075], "height": 2.5e-4, "radius": 0.015}}
CAMERA_BIAS = {"tone_exponent": 1.6, "extra_blur": 0.5}


def _spec(effects=None, stroke_seed=0):
    return {"effects": effects or {}, "stroke_seed": stroke_seed}


def truth(spec) -> str:
    names = sorted(spec["effects"])
    if not names:
        return "none"
    if any(n in UNCATALOGUED for n in names):
        return "unexplained"
    unknown = [n for n in names if n not in CATALOGUE]
    if unknown:
        raise ValueError(f"unknown effect {unknown[0]!r}")
    return "+".join(names)


def _cases():
    rows = [
        ("none", _spec()),
        ("none_b", _spec(stroke_seed=101)),
        ("surface_tilt", _spec({"surface_height": TILT})),
        ("surface_bump", _spec({"surface_height": BUMP})),
        (
            "force_saturating",
            _spec({"force_nonlinearity": {"saturating": 5.0}}),
        ),
        (
            "force_stiffening",
            _spec({"force_nonlinearity": {"stiffening": 8e-3}}),
        ),
        (
            "wear_force_power",
            _spec(
                {
                    "wear_law": {
                        "force_exponent": 2.0,
                        "reference_force": 2.5,
                    }
                }
            ),
        ),
        (
            "wear_speed",
            _spec(
                {
                    "wear_law": {
                        "speed_exponent": 1.0,
                        "reference_speed": 0.025,
                    }
                }
            ),
        ),
        ("tracking_latency", _spec({"tracking_lag": {"latency": 0.010}})),
        (
            "tracking_soft",
            _spec({"tracking_lag": {"latency": 0.002, "time_constant": 0.012}}),
        ),
        ("tip_offset", _spec({"tip_offset": {"offset": 1e-4}})),
        ("camera_bias", _spec({"camera_bias": dict(CAMERA_BIAS)})),
        ("graphite_spread", _spec({"graphite_spread": {"per_newton": 2.5e-5}})),
        (
            "paper_grain",
            _spec({"paper_grain": {"amplitude": 3e-5, "period": 0.006}}),
        ),
        ("tip_chip", _spec({"tip_chip": {"step": 1.5e-4}})),
        (
            "tilt_camera",
            _spec({"surface_height": TILT, "camera_bias": dict(CAMERA_BIAS)}),
        ),
    ]
    return [(label, truth(spec), spec) for label, spec in rows]


CASES = _cases()


def case(label: str):
    for row in CASES:
        if row[0] == label:
            return row
    raise KeyError(
        f"no case {label!r}; cases: {', '.join(r[0] for r in CASES)}"
    )


def _scale_effect(name, params, f):
    p = copy.deepcopy(params)
    if name == "surface_height":
        if p.get("slope") is not None:
            p["slope"] = [f * s for s in p["slope"]]
        if p.get("bump") is not None:
            p["bump"]["height"] *= f
    elif name == "force_nonlinearity":
        # the curvature is 1 / Fmax or 1 / p0: scale it, None is linear
        for key in ("saturating", "stiffening"):
            if p.get(key) is not None:
                p[key] = p[key] / f if f > 0 else None
    elif name == "wear_law":
        if "force_exponent" in p:
            p["force_exponent"] = 1.0 + f * (p["force_exponent"] - 1.0)
        if "speed_exponent" in p:
            p["speed_exponent"] = f * p["speed_exponent"]
    elif name == "tracking_lag":
        for key in ("latency", "time_constant"):
            if key in p:
                p[key] = f * p[key]
    elif name == "tip_offset":
        p["offset"] *= f
    elif name == "camera_bias":
        p["tone_exponent"] = 1.0 + f * (p.get("tone_exponent", 1.0) - 1.0)
        p["extra_blur"] = f * p.get("extra_blur", 0.0)
    elif name == "graphite_spread":
        p["per_newton"] *= f
    elif name == "paper_grain":
        p["amplitude"] *= f
    elif name == "tip_chip":
        p["step"] *= f
    else:
        raise ValueError(f"unknown effect {name!r}")
    return p


def scaled(spec, factor: float):
    """The same effect(s) at factor times their magnitude; none stays none."""
    factor = float(factor)
    if not math.isfinite(factor) or factor < 0:
        raise ValueError(f"factor must be finite and >= 0, not {factor}")
    out = copy.deepcopy(spec)
    out["effects"] = {
        name: _scale_effect(name, params, factor)
        for name, params in spec["effects"].items()
    }
    return out
