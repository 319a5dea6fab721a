"""The arm's named figures in a diagnosis: the modelled arm the tracking
stage replays the commands through, servoJ's figures on a UR5e (the
``ur5e_servoj`` preset), and the lab's arm as a fitted ``tracking_lag``
makes it.

The figures are the simulated driver's (``drawing_drake.servo``): the
command ``latency`` (s), the tracking ``bandwidth`` (Hz, None for none)
and the ``tip_stiffness`` along the paper's normal (N/m). ``tracking_lag``
is fitted against the modelled arm, in either direction (``lab_figures``).
"""

import copy
from pathlib import Path

import numpy as np

from drawing_drake import servo

#: servoJ's figures on a UR5e, each with its source.
SERVOJ_PRESET = (
    Path(__file__).resolve().parents[2]
    / "models"
    / "scenarios"
    / "arms"
    / "ur5e_servoj.yaml"
)


def arm_figures(scenarios, tracking_lag=None) -> dict:
    """The report's ``arm``: ``modelled`` (the figures of the nominal
    ``scenarios``' driver, one scenario per run; the tip stiffness is their
    median, as it depends on each run's layout), ``servoj`` (the same with
    the preset's driver) and ``lab`` (``lab_figures``: the lab's arm
    against the modelled one; None when that is not known)."""
    from drawing_drake.scenario import LoadScenario

    preset = LoadScenario(filename=SERVOJ_PRESET).driver
    with_preset = []
    for scenario in scenarios:
        other = copy.deepcopy(scenario)
        other.driver = copy.deepcopy(preset)
        with_preset.append(other)
    modelled = _figures(scenarios)
    lab = None
    if tracking_lag is not None:
        lab = lab_figures(modelled, tracking_lag)
    return {
        "modelled": modelled,
        "servoj": _figures(with_preset),
        "lab": lab,
    }


def lab_figures(modelled: dict, tracking_lag: dict) -> dict:
    """The lab's arm read off a fitted ``tracking_lag``, to first order:
    the modelled arm's deviation from its commands scaled by
    ``deviation_scale`` (a), so its latency, its low-pass's time constant
    1 / (2 pi bandwidth) and its tip compliance scale by a, plus the fitted
    ``latency``, ``lag`` and ``compliance``. Bandwidth or stiffness None
    when that leaves none."""
    scale = tracking_lag.get("deviation_scale", 1.0)
    bandwidth = modelled["bandwidth"]
    constant = 0.0 if bandwidth is None else 1.0 / (2 * np.pi * bandwidth)
    constant = scale * constant + tracking_lag["lag"]
    stiffness = modelled["tip_stiffness"]
    lab_stiffness = None
    if stiffness is not None:
        compliance = scale / stiffness + tracking_lag["compliance"]
        lab_stiffness = 1.0 / compliance if compliance > 0 else None
    return {
        "latency": scale * modelled["latency"] + tracking_lag["latency"],
        "bandwidth": 1.0 / (2 * np.pi * constant) if constant > 0 else None,
        "tip_stiffness": lab_stiffness,
    }


def _figures(scenarios) -> dict:
    figures = [servo.driver_figures(s) for s in scenarios]
    stiffness = [
        f["tip_stiffness"] for f in figures if f["tip_stiffness"] is not None
    ]
    return {
        "latency": figures[0]["latency"],
        "bandwidth": figures[0]["bandwidth"],
        "tip_stiffness": float(np.median(stiffness)) if stiffness else None,
    }
