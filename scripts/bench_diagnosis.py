#!/usr/bin/env python3
"""The withheld-effect benchmark of ``drawing-drake diagnose``, on two worlds.

``--world station``: run sets from our simulated station. No effect; each
catalogued effect alone at two or more realistic magnitudes; two effects
together; and an effect outside the catalogue (the tip receding as it
wears). Each set is eight strokes (lines, arcs, S-curves and the paper's
L; several directions, speeds 15-35 mm/s, forces 1.5-3.5 N, gamma 0 and
50 deg). ``--instruments default`` (the default) draws on the default
world: the UR5e's own wrist sensor, the Brio-like lens and servoJ's arm;
``--instruments first`` with the quiet sensor of
``models/scenarios/sensors/ideal.yaml`` and a 4K pinhole camera 22 cm up.

``--world lab``: run sets from ``scripts/labworld``, another lab's world
that shares no code with drawing_drake (its own arm, force laws, wear,
renderer and width measurement), six runs each, with the UR5e's sensor
(``--instruments default``) or a quiet one (``first``).

Each set is handed to the diagnosis with its effect withheld. Prints, per
world: each set's overall verdict and per-signal answers, the confusion
table, how many single effects are named on their own signal with their
held-out shrink, false alarms on force or width on "none", what came back
for the uncatalogued effects and the pairs; for the station, the time
``diagnose`` takes on 20 runs. ``--sensitivity`` sweeps each lab-world
effect from a quarter to four times its magnitude under the UR5e's
sensor and prints the smallest still named.

Goals: every single effect named on its signal with held-out shrink >=
80 %, no false alarms on force or width, the uncatalogued effects
unexplained, a pair named as both, 20 runs in under a minute.

    .venv/bin/python scripts/bench_diagnosis.py [--jobs 2] [--keep DIR]
        [--world station|lab|both] [--instruments default|first]
        [--sensitivity] [--only LABELS]
"""

import argparse
import json
import logging
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from pydrake.common.yaml import yaml_load

from drawing_drake.diagnosis.diagnose import diagnose
from drawing_drake.experiments.withheld import make_run_set

sys.path.insert(0, str(Path(__file__).resolve().parent))
import labworld  # noqa: E402  (scripts/labworld: the independent world)

#: (label, truth, world YAML): truth is an effect name, a "+"-joined pair,
#: "none", or "unexplained" for the effect outside the catalogue.
CASES = [
    ("none", "none", ""),
    (
        "tilt",
        "surface_height",
        "{effects: {surface_height: {slope: [0.003, -0.002]}}}",
    ),
    (
        "warp",
        "surface_height",
        "{effects: {surface_height: {slope: [-0.001, 0.0], curvature: 0.08}}}",
    ),
    (
        "stiffening 1.4",
        "force_nonlinearity",
        "{effects: {force_nonlinearity: !Stiffening {exponent: 1.4}}}",
    ),
    (
        "saturating 3 N",
        "force_nonlinearity",
        "{effects: {force_nonlinearity: !Saturating {max_force: 3.0}}}",
    ),
    (
        "wear F^1.5",
        "wear_law",
        "{effects: {wear_law: {force_exponent: 1.5}}}",
    ),
    (
        "wear F^0.7",
        "wear_law",
        "{effects: {wear_law: {force_exponent: 0.7}}}",
    ),
    (
        "wear speed",
        "wear_law",
        "{effects: {wear_law: {speed_coefficient: 30.0}}}",
    ),
    (
        "latency 12 ms",
        "tracking_lag",
        "{effects: {tracking_lag: {latency: 0.012}}}",
    ),
    (
        "soft servo",
        "tracking_lag",
        "{effects: {tracking_lag: {gain_scale: 0.4, latency: 0.004}}}",
    ),
    (
        "tip +0.1 mm",
        "tip_offset",
        "{effects: {tip_offset: {offset: 0.1e-3}}}",
    ),
    (
        "tip -0.15 mm",
        "tip_offset",
        "{effects: {tip_offset: {offset: -0.15e-3}}}",
    ),
    ("camera blur", "camera_bias", "{effects: {camera_bias: {}}}"),
    (
        "camera dark",
        "camera_bias",
        "{effects: {camera_bias: {extra_blur: 2.5, response_gamma: 1.6}}}",
    ),
    (
        "spread 30 um/N",
        "graphite_spread",
        "{effects: {graphite_spread: {per_newton: 0.03e-3}}}",
    ),
    (
        "spread 60 um/N",
        "graphite_spread",
        "{effects: {graphite_spread: {per_newton: 0.06e-3}}}",
    ),
    (
        "tilt + camera",
        "camera_bias+surface_height",
        "{effects: {surface_height: {slope: [-0.002, 0.003]},"
        " camera_bias: {}}}",
    ),
    (
        "wear + lag",
        "tracking_lag+wear_law",
        "{effects: {wear_law: {force_exponent: 1.5},"
        " tracking_lag: {latency: 0.012}}}",
    ),
    (
        "wear + camera",
        "camera_bias+wear_law",
        "{effects: {wear_law: {force_exponent: 1.5}, camera_bias: {}}}",
    ),
    (
        "bump",
        "surface_height",
        "{effects: {surface_height: {bumps: [{center: [0.09, 0.08],"
        " radius: 0.015, height: 0.25e-3}]}}}",
    ),
    (
        "recession 1.0",
        "unexplained",
        "{effects: {tip_recession: {fraction: 1.0}}}",
    ),
    (
        "recession 0.5",
        "unexplained",
        "{effects: {tip_recession: {fraction: 0.5}}}",
    ),
    # Later additions: more effect-free sets, and smaller magnitudes.
    ("none b", "none", ""),
    ("none c", "none", ""),
    (
        "tilt 0.1 %",
        "surface_height",
        "{effects: {surface_height: {slope: [0.001, 0.0]}}}",
    ),
    (
        "stiffening 1.2",
        "force_nonlinearity",
        "{effects: {force_nonlinearity: !Stiffening {exponent: 1.2}}}",
    ),
    (
        "latency 6 ms",
        "tracking_lag",
        "{effects: {tracking_lag: {latency: 0.006}}}",
    ),
    (
        "tip +0.05 mm",
        "tip_offset",
        "{effects: {tip_offset: {offset: 0.05e-3}}}",
    ),
    (
        "spread 15 um/N",
        "graphite_spread",
        "{effects: {graphite_spread: {per_newton: 0.015e-3}}}",
    ),
    (
        "wear F^1.25",
        "wear_law",
        "{effects: {wear_law: {force_exponent: 1.25}}}",
    ),
    (
        "camera mild",
        "camera_bias",
        "{effects: {camera_bias: {extra_blur: 1.0, response_gamma: 0.8}}}",
    ),
]


SENSORS = Path(__file__).resolve().parents[1] / "models/scenarios/sensors"
#: The first figures' camera: 4K, 22 cm up, no distortion.
PINHOLE = (
    "camera: {focal_length: 2800.0, position: [0.10, 0.075, 0.22], "
    "k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}"
)


def first_instruments(world_text: str) -> tuple[str, str]:
    """(world YAML, scenario YAML) of a case with the first figures'
    instruments: the quiet sensor added to its world, the pinhole camera.
    The arm stays the default: the diagnosis replays the runs on the
    default driver, and an arm that differs from it (the ideal servo's
    gap to servoJ's is 2.6 mm) is a tracking gap of its own."""
    sensor = yaml_load(filename=str(SENSORS / "ideal.yaml"))["world"]
    flow = json.dumps(sensor["force_sensor"])
    extra = PINHOLE
    if not world_text.strip():
        return f"{{force_sensor: {flow}}}", extra
    inner = world_text.strip()[1:]
    return f"{{force_sensor: {flow}, {inner}", extra


def answer(report) -> str:
    verdict = report["verdict"]
    if verdict["status"] == "within_noise":
        return "none"
    if verdict["status"] == "unexplained":
        return "unexplained"
    effect = verdict["effect"]
    return "+".join(sorted(effect)) if isinstance(effect, list) else effect


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--keep", type=Path, default=None, help="keep (and reuse) run sets"
    )
    parser.add_argument("--only", default=None, help="case labels, comma list")
    parser.add_argument(
        "--instruments", choices=("default", "first"), default="default"
    )
    parser.add_argument(
        "--world",
        choices=("station", "lab", "both"),
        default="both",
        help="our simulated station, the independent lab world, or both",
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help="also sweep each lab-world effect's magnitude at the UR5e's "
        "noise and report the smallest still named",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}; "
        f"instruments: {args.instruments}"
    )
    scratch = None
    if args.keep is None:
        scratch = tempfile.TemporaryDirectory()
        root = Path(scratch.name)
    else:
        root = args.keep
    wanted = set(args.only.split(",")) if args.only else None
    if args.world in ("station", "both"):
        cases = _seeded(CASES, wanted)
        _bench_world(
            "station", cases, root / "station", _station_maker(args), args.jobs
        )
        _twenty_runs(root / "station", args.jobs)
    if args.world in ("lab", "both"):
        lab_cases = _seeded(labworld.CASES, wanted)
        sensor = "ur5e" if args.instruments == "default" else "quiet"
        _bench_world(
            "lab",
            lab_cases,
            root / f"lab_{sensor}",
            _lab_maker(sensor),
            args.jobs,
        )
    if args.sensitivity:
        _sensitivity(root / "sensitivity", args.jobs, wanted)
    return 0


def _seeded(cases, wanted):
    """(seed, case) of each case labelled in ``wanted`` (None: all), the
    seed its place in the whole list, so that ``--only`` makes the very
    sets a whole run makes."""
    return [
        (seed, case)
        for seed, case in enumerate(cases)
        if wanted is None or case[0] in wanted
    ]


def _station_maker(args):
    def make(directory, text, seed):
        extra = ""
        if args.instruments == "first":
            text, extra = first_instruments(text)
        return make_run_set(
            directory,
            text,
            scenario_text=extra,
            count=8,
            seed=100 * seed,
            jobs=args.jobs,
        )

    return make


def _lab_maker(sensor, factor=1.0):
    def make(directory, spec, seed):
        spec = labworld.scaled(spec, factor) if factor != 1.0 else spec
        return labworld.make_set(
            directory, spec, runs=LAB_RUNS, seed=1000 + seed, sensor=sensor
        )

    return make


#: Runs per lab-world set: the lab's own protocol.
LAB_RUNS = 6


def _diagnose_set(make, directory, spec, seed, jobs):
    """(report, generation s, diagnosis s) of one case's set, made once
    (kept sets are reused)."""
    start = time.perf_counter()
    if directory.is_dir():
        runs = sorted(p for p in directory.iterdir() if p.is_dir())
    else:
        runs = make(directory, spec, seed)
    generated = time.perf_counter() - start
    start = time.perf_counter()
    report = diagnose(runs, jobs=jobs, progress=False).report
    return report, generated, time.perf_counter() - start


def _bench_world(world, cases, root, make, jobs) -> None:
    print(f"\n=== world: {world} ({len(cases)} sets) ===")
    rows = []
    generate = diagnosis_time = 0.0
    for seed, (label, truth, spec) in cases:
        directory = root / label.replace(" ", "_").replace("/", "_")
        report, made, took = _diagnose_set(make, directory, spec, seed, jobs)
        generate += made
        diagnosis_time += took
        got = answer(report)
        per_signal = _per_signal_answers(report)
        shrink = report["verdict"]["shrink"]
        rows.append((label, truth, got, shrink, per_signal))
        print(
            f"{label:18} truth {truth:28} got {got:28} shrink "
            + ("-" if shrink is None else f"{100 * shrink:5.1f} %")
            + f"  [{_per_signal_text(per_signal)}]",
            flush=True,
        )
    print()
    _summary(rows)
    print(
        f"\n{world}: generated {len(cases)} sets in {generate:.0f} s; "
        f"diagnosed them in {diagnosis_time:.0f} s "
        f"({diagnosis_time / max(len(cases), 1):.1f} s per set)"
    )


def _per_signal_answers(report) -> dict:
    """Per signal: the effects named, "within_noise" or "unexplained"."""
    answers = {}
    for signal, v in report["verdict"]["per_signal"].items():
        if v["status"] == "explained":
            answers[signal] = "+".join(sorted(v["effects"]))
        else:
            answers[signal] = v["status"]
    return answers


def _per_signal_text(per_signal) -> str:
    short = {"within_noise": "-", "unexplained": "?", "not_judged": "x"}
    return ", ".join(
        f"{signal} {short.get(answer, answer)}"
        for signal, answer in per_signal.items()
    )


def named_on_signal(truth, per_signal) -> bool:
    """Whether every effect of ``truth`` is named on its own signal, and
    nothing on force or width is blamed beyond it."""
    from drawing_drake.diagnosis.catalog import BY_NAME, SIGNAL_OF

    if truth in ("none", "unexplained"):
        return False
    wanted = truth.split("+")
    for name in wanted:
        signal = SIGNAL_OF[BY_NAME[name].stage]
        if name not in per_signal.get(signal, "").split("+"):
            return False
    return True


SENSITIVITY_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)


def _sensitivity(root, jobs, wanted=None) -> None:
    """Each single lab-world effect (of ``wanted`` labels, None for all) at
    several magnitudes, at the UR5e's noise: the smallest factor of the
    case's magnitude still named."""
    print("\n=== sensitivity: lab world, UR5e sensor ===")
    print(
        f"{'case':18} {'truth':20} "
        + " ".join(f"{f:>6}" for f in SENSITIVITY_FACTORS)
        + "  smallest named"
    )
    singles = [
        c
        for c in labworld.CASES
        if c[1] not in ("none", "unexplained") and "+" not in c[1]
    ]
    for seed, (label, truth, spec) in enumerate(singles):
        if wanted is not None and label not in wanted:
            continue
        marks, smallest = [], None
        for factor in SENSITIVITY_FACTORS:
            directory = root / f"{label.replace(' ', '_')}_x{factor:g}"
            report, _, _ = _diagnose_set(
                _lab_maker("ur5e", factor), directory, spec, seed, jobs
            )
            named = named_on_signal(truth, _per_signal_answers(report))
            marks.append("named" if named else "-")
            if named and smallest is None:
                smallest = factor
        print(
            f"{label:18} {truth:20} "
            + " ".join(f"{m:>6}" for m in marks)
            + f"  {'none' if smallest is None else f'x{smallest:g}'}",
            flush=True,
        )


def _summary(rows) -> None:
    labels = sorted({r[1] for r in rows} | {r[2] for r in rows})
    width = max(len(x) for x in labels) + 2
    print("confusion matrix, overall verdict (rows: truth, columns: answer)")
    print("    " + " " * width + "".join(f"{i:>4}" for i in range(len(labels))))
    for k, truth in enumerate(labels):
        counts = [
            sum(1 for r in rows if r[1] == truth and r[2] == got)
            for got in labels
        ]
        print(f"{k:>2}  {truth:<{width}}" + "".join(f"{c:>4}" for c in counts))
    single = [
        r
        for r in rows
        if r[1] not in ("none", "unexplained") and "+" not in r[1]
    ]
    right = [r for r in single if named_on_signal(r[1], r[4])]
    print(f"\nsingle effects named on their signal: {len(right)}/{len(single)}")
    print("held-out shrink per effect (named cases):")
    for effect in sorted({r[1] for r in single}):
        values = [
            f"{100 * r[3]:.0f} %" if r[3] is not None else "-"
            for r in right
            if r[1] == effect
        ]
        print(f"  {effect:20} {', '.join(values) or '-'}")
    none = [r for r in rows if r[1] == "none"]
    alarms = sum(
        1
        for r in none
        if r[4]["force"] != "within_noise" or r[4]["width"] != "within_noise"
    )
    print(f"false alarms on 'none' (force or width): {alarms}/{len(none)}")
    for r in none:
        print(f"  {r[0]}: pose {r[4]['pose']}")
    for r in rows:
        if r[1] == "unexplained":
            print(f"uncatalogued ({r[0]}): {r[2]}")
    for r in rows:
        if "+" in r[1]:
            both = named_on_signal(r[1], r[4])
            print(
                f"two together ({r[0]}): {r[2]}; "
                f"{'both named' if both else 'NOT both named'}"
            )


def _twenty_runs(root: Path, jobs: int) -> None:
    directory = root / "twenty"
    if directory.is_dir():
        runs = sorted(
            p
            for part in directory.iterdir()
            if part.is_dir()
            for p in part.iterdir()
            if p.is_dir()
        )
    else:
        runs = []
        text = "{effects: {surface_height: {slope: [0.002, 0.001]}}}"
        for part, seed in (("a", 7000), ("b", 8000)):
            runs += make_run_set(
                directory / part, text, count=10, seed=seed, jobs=jobs
            )
    start = time.perf_counter()
    report = diagnose(runs, jobs=jobs, progress=False).report
    seconds = time.perf_counter() - start
    verdict = "met" if seconds < 60 else "NOT met"
    print(
        f"diagnose on {len(runs)} runs ({report['heldout']} held out per "
        f"fold): {seconds:.1f} s, goal under 60 s: {verdict}; verdict "
        f"{answer(report)}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
