"""The ``drawing-drake`` command: one module per command.

Each command module has ``add_parser(commands)``, which adds its
subparser and sets ``func`` to the function that runs it. ``main`` turns
bad input (``InputError``), a missing optional extra and Ctrl-C into one
line on stderr and an exit code, never a traceback.
"""

import argparse
import logging
import sys

from drawing_drake import __version__
from drawing_drake.cli import (
    calibrate,
    camera,
    demo,
    diagnose,
    draw,
    emulator,
    experiment,
    hardware,
    measure,
    plan,
    simulate,
    stroke,
)
from drawing_drake.errors import InputError

COMMANDS = (
    stroke,
    plan,
    simulate,
    draw,
    measure,
    camera,
    calibrate,
    experiment,
    diagnose,
    hardware,
    emulator,
    demo,
)

# The optional extras (pyproject.toml) and the modules each brings.
EXTRAS = {
    "rtde_receive": "hardware",
    "rtde_control": "hardware",
    "rtde_io": "hardware",
    "dashboard_client": "hardware",
    "dask": "cluster",
    "distributed": "cluster",
    "casadi": "bench",
}

EXIT_INPUT = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drawing-drake",
        description=(
            "Robotic pencil drawing with a wearing tip, on Drake. Files are "
            "SI (m, N, rad, s) in the paper frame P."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="log debug detail"
    )
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="log warnings only"
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(commands)
    return parser


def _error(message: str, code: int) -> int:
    print(f"drawing-drake: error: {message}", file=sys.stderr)
    return code


def main(argv=None) -> int:
    """Run the command line; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        level = logging.DEBUG if args.verbose else logging.INFO
        if args.quiet:
            level = logging.WARNING
        logging.basicConfig(level=level, format="%(name)s: %(message)s")
        return args.func(args)
    except InputError as error:
        notes = getattr(error, "__notes__", [])
        # RunStopped (the robot stopped a run) exits 3.
        code = getattr(error, "exit_code", EXIT_INPUT)
        return _error(" ".join([str(error), *notes]), code)
    except KeyboardInterrupt:
        return _error("interrupted (Ctrl-C).", EXIT_INTERRUPTED)
    except ModuleNotFoundError as error:
        top = (error.name or "").split(".")[0]
        if top not in EXTRAS:
            raise
        extra = EXTRAS[top]
        return _error(
            f"this needs the {extra} extra ({top} is not installed): "
            f"run .venv/bin/pip install -e '.[{extra}]'.",
            EXIT_INPUT,
        )
