"""Each run's commands replayed through the nominal simulated station: the
tracking stage's prediction of where the tip goes."""

import copy

import numpy as np

from drawing_drake.diagnosis import fitting
from drawing_drake.errors import InputError


def _replay_job(job):
    from drawing_drake.run import replay_pose
    from drawing_drake.scenario import LoadScenario

    scenario_yaml, plan = job
    try:
        measured = replay_pose(LoadScenario(scenario_text=scenario_yaml), plan)
    except InputError as error:
        return str(error)
    return np.column_stack([measured["x"], measured["y"], measured["z"]])


def nominal_scenario(run, theta: float, theta0: float, K_d: float):
    """The nominal simulated world for ``run``'s tool and station layout
    (the default one when the log records none): no effects, no sensor
    noise, the fitted force map and wear."""
    from drawing_drake.runlog import apply_layout
    from drawing_drake.scenario import Scenario

    scenario = Scenario()
    if run.info is not None:
        apply_layout(scenario, run.info)
    scenario.tool = copy.deepcopy(run.tool)
    scenario.world.theta = theta
    scenario.world.theta0 = theta0
    scenario.world.K_d = K_d
    scenario.world.force_sensor.force_noise = 0.0
    scenario.world.force_sensor.torque_noise = 0.0
    return scenario


def replay_runs(runs, **parallel):
    """Each run's commands through the nominal station: the (N, 3) tip,
    or None where the station cannot replay them (joint speed or range),
    with a note naming the run and why."""
    from drawing_drake.experiments.runner import run_all
    from drawing_drake.scenario import dump_scenario

    force = fitting.fit_stage("force", [], runs).values
    wear = fitting.fit_stage("width", [], runs).values
    work = [
        (
            dump_scenario(
                nominal_scenario(
                    run, force["theta"], force["theta0"], wear["K_d"]
                )
            ),
            run.plan,
        )
        for run in runs
    ]
    results = run_all(_replay_job, work, description="replays", **parallel)
    replays, notes = [], []
    for run, result in zip(runs, results, strict=True):
        if isinstance(result, str):
            replays.append(None)
            notes.append(
                f"{run.name}: not replayed, so left out of the tracking "
                f"stage ({result})"
            )
        else:
            replays.append(result)
    return replays, notes
