#!/usr/bin/env python3
"""Realtime factor of the simulated station drawing the paper's 4 s stroke.

Plant, contact, wear and deposition (no camera): the paper's stroke drawn
open loop on the default scenario, timed over the drawing alone (first to
last plan sample) and over the whole run (approach, touch-down, drawing,
lift-off). For comparison, in the same run: the MultibodyPlant UR5e alone
under the same joint PD gains, with nothing else in the diagram, which is
the floor any station on this plant pays. Goal: 10x realtime.

    .venv/bin/python scripts/bench_sim.py [--repeat 5]
"""

import argparse
import os
import platform
import time

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drawing_drake.experiments.station_run import run_on_station
from drawing_drake.planning.nominal import nominal_plan
from drawing_drake.scenario import HOME, Scenario
from drawing_drake.station import add_ur5e_with_pencil, remove_proximity
from drawing_drake.stroke import paper_stroke


def plant_alone(scenario: Scenario, seconds: float) -> float:
    """Wall seconds per simulated second of the bare plant holding a move."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=scenario.simulation.time_step,
            discrete_contact_approximation="sap",
        ),
        builder,
    )
    instance, _ = add_ur5e_with_pencil(plant, scenario)
    for index, p, d in zip(
        plant.GetJointActuatorIndices(),
        scenario.driver.kp,
        scenario.driver.kd,
        strict=True,
    ):
        plant.get_mutable_joint_actuator(index).set_controller_gains(
            PdControllerGains(p=p, d=d)
        )
    plant.set_gravity_enabled(instance, False)
    plant.Finalize()
    remove_proximity(plant, scene_graph)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(context, HOME)
    target = np.array(HOME) + 0.2
    plant.get_desired_state_input_port(instance).FixValue(
        context, np.concatenate([target, np.zeros(6)])
    )
    plant.get_actuation_input_port(instance).FixValue(context, np.zeros(6))
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return (time.perf_counter() - start) / seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    scenario = Scenario()
    reference = paper_stroke()
    plan = nominal_plan(reference, scenario.tool, scenario.planning_model)
    stroke = reference.duration
    draws, totals = [], []
    for _ in range(args.repeat):
        run = run_on_station(scenario, plan, reference)
        draws.append(run.draw_wall_time)
        totals.append(run.wall_time)
    floors = [
        plant_alone(scenario, stroke) * stroke for _ in range(args.repeat)
    ]
    print(f"paper stroke: {stroke:.2f} s drawn, {run.simulated_time:.2f} s run")
    print(f"best of {args.repeat} (median, worst); this machine's wall times")
    print("scatter by about 10 % between runs of the same code")
    for label, walls, simulated in [
        ("station, drawing (goal 10x)", draws, stroke),
        ("station, whole run", totals, run.simulated_time),
        ("plant alone (peer floor)", floors, stroke),
    ]:
        best, median, worst = np.min(walls), np.median(walls), np.max(walls)
        print(
            f"{label:28s} {best:.3f} s wall -> {simulated / best:5.1f}x "
            f"realtime ({simulated / median:.1f}x, {simulated / worst:.1f}x)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
