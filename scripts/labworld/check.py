"""Sanity checks: python scripts/labworld/check.py [--cases a,b] [--keep DIR]

1. The width measurement against the true swept width on effect-free runs
   (quiet sensor), per run: mean error (middle 80 % of the stroke), scatter.
2. For every case: generate the set (ur5e sensor), time it, check each run
   directory with the project's run-log reader (a black-box subprocess,
   drawing_drake is not imported here), and print a one-line summary of the
   signals against the plan, beside the effect-free set's:
   dF = mean(measured - planned force), Fsd = rms of the same after its mean,
   dW = mean(measured - reference width), drift = dW over the last fifth
   minus the first fifth, lag = along-track pose error / speed (ms).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import labworld  # noqa: E402
from labworld import runs, tip  # noqa: E402

PYTHON = "/work/main/.venv/bin/python"
READER = (
    "import sys\n"
    "from drawing_drake.runlog import read_run\n"
    "for p in sys.argv[1:]:\n"
    "    read_run(p)\n"
    "print('read_run ok:', len(sys.argv) - 1)\n"
)


def _csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    data = np.array(
        [[float(c) if c else np.nan for c in r] for r in rows[1:]], float
    )
    return {h: data[:, i] for i, h in enumerate(head)}


def width_error():
    spec = labworld.case("none")[2]
    print("width measurement vs true swept width (none, quiet sensor):")
    for i in range(6):
        plan, motion, _, h, h_true, w = runs.simulate_run(
            spec, i, seed=0, sensor="quiet"
        )
        vx, vy = np.gradient(motion.x), np.gradient(motion.y)
        true = tip.extent(
            motion.alpha,
            motion.beta,
            motion.phi,
            np.arctan2(vy, vx) + np.pi / 2,
        )
        tree = cKDTree(np.column_stack([motion.x, motion.y]))
        j = tree.query(np.column_stack([plan.x, plan.y]))[1]
        true = true[j]
        k = len(w) // 10
        e = (w - true)[k:-k]
        rel = e / true[k:-k]
        c = np.array([1296.0, 972.0, 1.0])
        a, b = h @ c, h_true @ c
        herr = np.linalg.norm(a[:2] / a[2] - b[:2] / b[2])
        print(
            f"  {plan.kind:6s} gamma {np.rad2deg(plan.gamma):2.0f}: true "
            f"{np.mean(true) * 1e3:.3f} mm, error {np.nanmean(e) * 1e6:+.2f} um"
            f" ({np.nanmean(rel) * 100:+.2f} %), scatter "
            f"{np.nanstd(e) * 1e6:.1f} um, NaN {np.isnan(w).sum()}, "
            f"H error {herr * 1e6:.1f} um"
        )


def _signals(p):
    plan = _csv(p / "plan.csv")
    meas = _csv(p / "measured.csv")
    v = np.hypot(plan["vx"], plan["vy"])
    fast = v > 0.01
    along = (
        (plan["x"] - meas["x"]) * plan["vx"]
        + (plan["y"] - meas["y"]) * plan["vy"]
    ) / np.maximum(v, 1e-9)
    gamma = "g50" if p.name.endswith("g50") else "g0"
    return {
        "F": meas["force"] - plan["force"],
        "W": _csv(p / "widths.csv")["width"]
        - _csv(p / "reference.csv")["width"],
        "lag": np.mean(along[fast] / v[fast]),
        "gamma": gamma,
    }


def summary(paths, base):
    """The case's signals minus the effect-free set's, run by run.

    The same seed gives the same strokes and the same noise draws, so the
    paired difference shows the effect alone.
    """
    out = {"dF": [], "Frms": [], "dW_g0": [], "dW_g50": [], "drift": []}
    out.update({"ripple": [], "lag": [], "nan": 0})
    for p, q in zip(paths, base, strict=True):
        a, b = _signals(p), _signals(q)
        df = a["F"] - b["F"]
        out["dF"].append(np.mean(df))
        out["Frms"].append(np.sqrt(np.mean((df - df.mean()) ** 2)))
        dw = a["W"] - b["W"]
        out["nan"] += int(np.isnan(a["W"]).sum())
        out["dW_" + a["gamma"]].append(np.nanmean(dw))
        n = len(dw) // 5
        out["drift"].append(np.nanmean(dw[-n:]) - np.nanmean(dw[:n]))
        out["ripple"].append(np.nanstd(dw))
        out["lag"].append(a["lag"] - b["lag"])
    rms = {"drift", "ripple"}
    return {
        k: (np.sqrt(np.mean(np.square(v))) if k in rms else np.mean(v))
        if isinstance(v, list)
        else v
        for k, v in out.items()
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="")
    ap.add_argument("--keep", type=Path, default=None)
    ap.add_argument("--sensor", default="ur5e")
    ap.add_argument("--skip-width", action="store_true")
    args = ap.parse_args()
    if not args.skip_width:
        width_error()
    wanted = set(filter(None, args.cases.split(",")))
    root = args.keep or Path(tempfile.mkdtemp(prefix="labworld-check-"))
    print(
        "effect minus none, paired run by run: dF mean force, Frms its rms"
        " about the mean (N);\ndW width at gamma 0 / 50, drift (last fifth"
        " minus first, rms over runs),\nripple (sd along the stroke, rms) in"
        " um; lag in ms; absolute lag and NaN count of the case\n"
        "case              truth                       time    dF   Frms"
        "  dW_g0 dW_g50  drift ripple   dlag  lag NaN"
    )
    cases = [c for c in labworld.CASES if not wanted or c[0] in wanted]
    if not any(c[0] == "none" for c in cases):
        cases.insert(0, labworld.case("none"))
    base = None
    for label, truth, spec in cases:
        t0 = time.perf_counter()
        paths = labworld.make_set(root / label, spec, sensor=args.sensor)
        dt = time.perf_counter() - t0
        res = subprocess.run(
            [PYTHON, "-c", READER, *map(str, paths)],
            capture_output=True,
            text=True,
        )
        ok = "ok" if res.returncode == 0 else "READ FAILED " + res.stderr[-300:]
        if label == "none":
            base = paths
        same = spec.get("stroke_seed", 0) == 0
        s = summary(paths, base if same else paths)
        if not same:
            ok += " (other strokes: not paired)"
        lag = np.mean([_signals(p)["lag"] for p in paths]) * 1e3
        print(
            f"{label:17s} {truth:26s} {dt:5.1f}s"
            f" {s['dF']:+6.3f} {s['Frms']:5.3f}"
            f" {s['dW_g0'] * 1e6:+6.1f} {s['dW_g50'] * 1e6:+6.1f}"
            f" {s['drift'] * 1e6:6.1f} {s['ripple'] * 1e6:6.1f}"
            f" {s['lag'] * 1e3:+6.2f} {lag:4.1f} {s['nan']:3d} {ok}"
        )
    print(f"sets in {root}")


if __name__ == "__main__":
    main()
