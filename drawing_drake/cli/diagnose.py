"""``drawing-drake diagnose``: the sim-to-real gap of a set of runs."""

import time
from pathlib import Path

from drawing_drake.cli.options import add_out, add_parallel_options
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs

KIND = "diagnosis report"


def add_parser(commands) -> None:
    diagnose = commands.add_parser(
        "diagnose",
        help=(
            "where the sim-to-real gap lies, which unmodelled effect causes "
            "it, how far it shrinks on held-out runs"
        ),
    )
    diagnose.add_argument(
        "runs", nargs="+", type=Path, metavar="RUN_DIR", help="run logs"
    )
    add_out(diagnose, "report directory to write")
    diagnose.add_argument(
        "--heldout",
        type=int,
        default=None,
        metavar="K",
        help="runs held out per fold (default: a fifth of the runs, >= 1)",
    )
    diagnose.add_argument(
        "--effects",
        default=None,
        metavar="NAMES",
        help="comma-separated catalogue effects to try (default: all)",
    )
    diagnose.add_argument(
        "--tolerance",
        action="append",
        default=None,
        metavar="SIGNAL=VALUE",
        help=(
            "the gap a signal must exceed to matter, overriding the default "
            "(pose=1e-4 m, force=2%% of the nominal force, width=1%% of the "
            "reference width): a number in m or N, or a percentage; "
            "repeatable"
        ),
    )
    add_parallel_options(diagnose)
    diagnose.set_defaults(func=run)


SIGNALS = ("pose", "force", "width")


def parse_tolerances(values) -> dict | None:
    """``--tolerance SIGNAL=VALUE`` options as a dict (values checked by
    the diagnosis, which knows the nominal force and reference width)."""
    if not values:
        return None
    tolerances = {}
    for value in values:
        signal, sep, amount = value.partition("=")
        signal = signal.strip()
        if not sep or not amount.strip():
            raise InputError(
                f"--tolerance {value!r}: give SIGNAL=VALUE, e.g. pose=5e-5 "
                "or width=2%."
            )
        if signal not in SIGNALS:
            raise InputError(
                f"--tolerance {value!r}: {signal!r} is not a signal; the "
                f"signals are {list(SIGNALS)}."
            )
        if signal in tolerances:
            raise InputError(f"--tolerance {value!r}: {signal} is given twice.")
        tolerances[signal] = amount.strip()
    return tolerances


def run(args) -> int:
    from drawing_drake.diagnosis.diagnose import diagnose
    from drawing_drake.diagnosis.report import write_report
    from drawing_drake.experiments.runner import check_parallel

    check_parallel(args.jobs, args.scheduler)
    effects = None
    if args.effects is not None:
        effects = [n.strip() for n in args.effects.split(",") if n.strip()]
        if not effects:
            raise InputError(
                f"--effects {args.effects!r}: give one or more effect names, "
                "comma-separated."
            )
    tolerances = parse_tolerances(args.tolerance)
    start = time.perf_counter()
    with Outputs(inputs=args.runs, overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, KIND, "--out")
        diagnosis = diagnose(
            args.runs,
            heldout=args.heldout,
            effects=effects,
            tolerances=tolerances,
            jobs=args.jobs,
            scheduler=args.scheduler,
            progress=not args.quiet,
        )
        write_report(diagnosis, staged)
    verdict = diagnosis.report["verdict"]
    effect = verdict["effect"]
    if isinstance(effect, list):
        effect = " + ".join(effect)
    shrink = verdict["shrink"]
    print(
        f"{len(diagnosis.runs)} runs, {diagnosis.heldout} held out per fold: "
        f"{verdict['status']}"
        + (f", {effect}" if effect else "")
        + (f", held-out gap shrink {shrink:.0%}" if shrink is not None else "")
    )
    for signal, answer in verdict["per_signal"].items():
        names = " + ".join(answer["effects"])
        why = f" ({answer['reason']})" if answer["reason"] else ""
        print(
            f"  {signal}: {answer['status']}"
            + (f", {names}" if names else "")
            + why
        )
    print(verdict["advice"])
    print(f"took {time.perf_counter() - start:.1f} s")
    print(f"wrote {Path(args.out) / 'report.json'} and report.html")
    return 0
