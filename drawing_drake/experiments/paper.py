"""The paper's experiment: gamma = 0 against gamma = 50 deg, iteration by
iteration, on the paper's stroke (1.0 mm right, then 0.7 mm down).

Each configuration learns iteratively (``learning.iterate``) on the
simulated station, under one or more protocols (``protocols``: how strokes
are measured and planned, the tip and the sensor); the configurations are
independent and may run in parallel processes (``jobs``). Writes, as one
directory that appears whole: ``errors.csv`` (protocol, gamma_deg,
iteration, V, mae_mm), ``parameters.csv``, the comparison plot
``comparison.png``, the strokes at iterations 1, 2, 5 and 10
(``strokes_gamma0.png``, ...; ``strokes_<protocol>_gamma0.png`` with
several protocols), each iteration's run log under ``runs/gamma0/``, ...
(``runs/<protocol>/gamma0/`` with several), and ``summary.md``. An
experiment that fails part-way (the robot stopped a run) keeps its finished
iterations, and the stopped run's log, in ``<out>.incomplete``.
"""

import math
from pathlib import Path

from drawing_drake.errors import InputError
from drawing_drake.experiments.paper_results import write_results
from drawing_drake.experiments.protocols import IMPROVED, Protocol, protocols
from drawing_drake.experiments.runner import run_all
from drawing_drake.files import AtomicDirectory
from drawing_drake.learning.iterate import learn_iteratively
from drawing_drake.run import calibrate_camera
from drawing_drake.scenario import LoadScenario, Ur5eRtdeDriver
from drawing_drake.stroke import paper_stroke

SCENARIOS = Path(__file__).resolve().parent.parent.parent / "models/scenarios"
CONFIGURATIONS = (("0", "paper_gamma0.yaml"), ("50", "paper_gamma50.yaml"))
PHOTO_ITERATIONS = (1, 2, 5, 10)


def configuration_scenario(
    filename,
    scenario_file=None,
    scenario_text=None,
    protocol: Protocol = IMPROVED,
    gamma_deg: str | None = None,
):
    """A configuration's scenario: its file, the protocol's fragments, then
    the user's scenario file and text over them, with the configuration's
    gamma kept (the experiment's variable)."""
    scenario = LoadScenario(filename=SCENARIOS / filename)
    gamma = scenario.tool.gamma
    if gamma_deg is None:
        gamma_deg = f"{math.degrees(gamma):.0f}"
    for _, text in protocol.fragments(gamma_deg):
        scenario = LoadScenario(scenario_text=text, defaults=scenario)
    scenario = LoadScenario(
        filename=scenario_file, scenario_text=scenario_text, defaults=scenario
    )
    scenario.tool.gamma = gamma
    return scenario


def _run_configuration(job):
    protocol, gamma_deg, filename, iterations, scenario, run_dir, bar = job
    scenario_file, scenario_text = scenario
    label = f"{protocol.name} gamma {gamma_deg:>2} deg"
    records = learn_iteratively(
        configuration_scenario(
            filename, scenario_file, scenario_text, protocol, gamma_deg
        ),
        paper_stroke(),
        iterations,
        out_dir=run_dir,
        keep_photos=[i for i in PHOTO_ITERATIONS if i <= iterations],
        progress=label if bar is not None else None,
        progress_position=bar or 0,
    )
    return (protocol.name, gamma_deg), records


def run_paper_experiment(
    out_dir,
    *,
    iterations: int = 10,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    scenario_text=None,
    scenario_file=None,
    gammas=("0", "50"),
    protocol: str = "improved",
) -> dict:
    """Run the configurations and write the results; returns V per
    iteration (m) by (protocol name, gamma in deg as text).

    ``protocol`` names a set of ``protocols.PROTOCOL_SETS`` ("improved",
    "paper", "both", "study"). ``jobs`` processes here, or the Dask
    ``scheduler``, run the configurations (see ``experiments.runner``).
    ``scenario_file`` and ``scenario_text`` go over each configuration's
    scenario; a hardware scenario (``!Ur5eRtdeDriver``) runs one gamma at a
    time, in this process, since its holder must be re-mounted between the
    two.
    """
    chosen = protocols(protocol)
    configurations = [(g, f) for g, f in CONFIGURATIONS if g in gammas]
    if not configurations:
        raise InputError(
            f"gammas {list(gammas)}: the experiment has gamma = 0 and 50 deg."
        )
    _check_hardware(
        configurations, scenario_file, scenario_text, jobs, scheduler, chosen
    )
    several = len(chosen) > 1
    if jobs != 1 and scheduler is None:
        # The workers fork from here: the simulated camera's lens is
        # calibrated once for all (the configurations share the camera).
        first = configuration_scenario(
            configurations[0][1], scenario_file, scenario_text, chosen[0]
        )
        if not isinstance(first.driver, Ur5eRtdeDriver):
            calibrate_camera(first)
    with AtomicDirectory(
        out_dir, "paper experiment", keep_incomplete=True
    ) as staging:
        cases = [(p, g, f) for p in chosen for g, f in configurations]
        work = [
            (
                p,
                g,
                f,
                iterations,
                (scenario_file, scenario_text),
                _run_dir(staging, p, g, several),
                k if progress and scheduler is None else None,
            )
            for k, (p, g, f) in enumerate(cases)
        ]
        results = dict(
            run_all(
                _run_configuration,
                work,
                jobs=jobs,
                scheduler=scheduler,
                progress=False,
            )
        )
        write_results(staging, results, chosen)
    return {key: [r.V for r in records] for key, records in results.items()}


def _run_dir(staging, protocol, gamma_deg, several) -> str:
    """runs/gamma0, or runs/<protocol>/gamma0 with several protocols."""
    runs = staging / "runs"
    if several:
        runs = runs / protocol.name
    return str(runs / f"gamma{gamma_deg}")


def _check_hardware(
    configurations, scenario_file, scenario_text, jobs, scheduler, chosen
):
    from drawing_drake.scenario import Ur5eRtdeDriver

    scenario = configuration_scenario(
        configurations[0][1], scenario_file, scenario_text, chosen[0]
    )
    if not isinstance(scenario.driver, Ur5eRtdeDriver):
        return
    if len(chosen) > 1:
        raise InputError(
            f"{len(chosen)} protocols on a robot: run one --protocol at a "
            "time with a !Ur5eRtdeDriver scenario."
        )
    if jobs != 1 or scheduler is not None:
        raise InputError(
            "one robot draws one stroke at a time: give --jobs 1 and no "
            "--scheduler with a !Ur5eRtdeDriver scenario."
        )
    if len(configurations) > 1:
        raise InputError(
            "a robot holds one pencil holder at a time: give --gamma 0 or "
            "--gamma 50 with a !Ur5eRtdeDriver scenario, and re-mount the "
            "holder between the two runs."
        )
