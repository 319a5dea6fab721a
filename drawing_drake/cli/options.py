"""Options and readers shared by the commands."""

import argparse
import math
import time
from pathlib import Path

import numpy as np

from drawing_drake.errors import InputError


def finite(text: str) -> float:
    """An argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


metres = finite


def add_scenario_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenario", type=Path, default=None, help="scenario YAML file"
    )
    parser.add_argument(
        "--scenario-text",
        default=None,
        help="YAML that overrides the scenario file, e.g. '{seed: 3}'",
    )


def add_parallel_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="independent runs in parallel processes (default 1)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://host:8786) to run them on instead; "
        "needs the cluster extra",
    )


def add_out(parser: argparse.ArgumentParser, help: str, **kwargs) -> None:
    """``--out`` and ``--overwrite``."""
    kwargs.setdefault("required", "default" not in kwargs)
    parser.add_argument("--out", type=Path, help=help, **kwargs)
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier result of this command at the output "
        "paths (never anything else)",
    )


def describe(reference) -> str:
    """One line about a reference stroke."""
    return (
        f"{len(reference)} samples, dt {reference.dt:g} s, "
        f"{reference.duration:.3f} s, {reference.length() * 1e3:.2f} mm long, "
        f"widths {reference.width.min() * 1e3:.3f}-"
        f"{reference.width.max() * 1e3:.3f} mm"
    )


def read_image(path: Path) -> np.ndarray:
    """An RGB image file, or InputError naming it."""
    import cv2

    from drawing_drake.files import read_input_bytes

    data = np.frombuffer(read_input_bytes(path, InputError, "image"), np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None or image.size == 0:
        raise InputError(f"{path}: is not an image OpenCV can read.")
    return image[:, :, ::-1].copy()


def require_extra(module: str, extra: str, what: str) -> None:
    """InputError unless ``module``, from the optional ``extra``, is
    installed."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise InputError(
            f"{what} needs the {extra} extra ({module} is not installed): "
            f"run .venv/bin/pip install -e '.[{extra}]'."
        )


def width_summary(metric: dict) -> str:
    """The width error of ``raster.error_metric`` in words: the mean
    absolute error and V, or that V was not measured."""
    from drawing_drake.measurement.raster import describe_V

    if not metric["measured"]:
        return describe_V(metric)
    return (
        f"width MAE {metric['mae_m'] * 1e3:.4f} mm over "
        f"{metric['samples_measured']} of {metric['samples']} samples, "
        f"{describe_V(metric)}"
    )


def add_meshcat_options(
    parser: argparse.ArgumentParser, shows: str, after: str
):
    """``--meshcat`` (help: what it ``shows``) and ``--hold`` (keep serving
    ``after`` the run)."""
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help=f"show {shows} in Meshcat (prints the URL; runs in real time)",
    )
    parser.add_argument(
        "--hold",
        action="store_true",
        help=f"with --meshcat, keep serving after {after} until Ctrl-C",
    )


def start_meshcat(args):
    """A Meshcat when ``--meshcat`` was given (its URL printed), else None."""
    if not args.meshcat:
        return None
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def hold_meshcat(args) -> None:
    """With ``--hold``, serve until Ctrl-C."""
    if not args.hold:
        return
    print("serving Meshcat until Ctrl-C", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
