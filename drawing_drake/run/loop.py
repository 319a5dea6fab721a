"""The Simulator loop of a run, the same on both stations.

In simulation the loop runs as fast as it can (in real time with Meshcat);
on hardware it runs in real time, advancing one plan sample at a time, and
whatever ends it (the last sample, a safety stop, a lost connection, an
exception or Ctrl-C) stops the arm and keeps what was logged: a stopped
run's log holds the samples it reached, and its notes say why it stopped.

Ctrl-C on hardware is caught by the run's own SIGINT handler, which only
sets a flag that the loop reads at every plan sample. A KeyboardInterrupt
raised inside a library call could be lost to that library's error
handling; a flag cannot.
"""

import contextlib
import copy
import dataclasses as dc
import signal
import threading
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import Simulator

from drawing_drake import ports
from drawing_drake.errors import InputError
from drawing_drake.planning.motion import (
    arm_layout,
    plan_to_joint_trajectory,
)
from drawing_drake.planning.plan import Plan
from drawing_drake.planning.plan_check import (
    check_plan_meets_paper,
    check_plan_on_sheet,
)
from drawing_drake.run.camera import calibrate_camera
from drawing_drake.run.diagram import build_run_diagram, logged_samples
from drawing_drake.run.measured import measured_rows
from drawing_drake.run.result import Run, RunStopped
from drawing_drake.runlog import RunLog, run_info
from drawing_drake.scenario import Scenario, Ur5eRtdeDriver
from drawing_drake.servo import command_feedforward
from drawing_drake.station import MakeDrawingStation, start_arm_at
from drawing_drake.stroke import ReferenceStroke
from drawing_drake.systems.sensors import zero_wrist_force
from drawing_drake.systems.stroke_visualizer import STROKES_PATH
from drawing_drake.world import TipOffset


def draw_stroke(
    scenario: Scenario,
    plan: Plan,
    reference: ReferenceStroke,
    *,
    H_paper_from_image=None,
    lens=None,
    meshcat=None,
    stroke_path: str = STROKES_PATH,
    iteration: int = 0,
    notes: str = "",
    dry_run: bool = False,
    check_predictions: bool = False,
    keep_stopped: bool = False,
    closed_loop=None,
) -> Run:
    """Draw ``plan`` on the scenario's station and return its run.

    Args:
      scenario: the run's configuration; a ``!Ur5eRtdeDriver`` driver
        draws on the robot, any other on the simulated station.
      plan, reference: what to draw, and the widths it is measured
        against.
      H_paper_from_image, lens: the camera calibration (``camera.yaml``:
        the homography, and the lens or None); None calibrates first
        (``calibrate_camera``).
      meshcat: a Meshcat to show the simulated run in, or None.
      stroke_path: the Meshcat path the deposited stroke is drawn at
        (a drawing gives each path its own, so the finished ones stay).
      iteration, notes: for ``run.yaml``.
      dry_run: on hardware, check the plan and connect to nothing.
      check_predictions: on hardware, refuse a plan whose restated columns
        disagree with its positions and the scenario's model; on for a plan
        from a file, off for the experiments' own (which state none).
      keep_stopped: return a run the robot stopped early (its log holds
        the samples reached); else raise ``RunStopped``.
      closed_loop: a ``ClosedLoopConfig`` to re-plan the stroke while it
        is drawn (``systems.stroke_replanner``), or None to draw ``plan``
        open loop. The run log's plan is then the stroke as commanded, and
        ``Run.replans`` the re-plans.

    Raises:
      InputError: before anything runs, for a plan that never reaches the
        paper, draws off the sheet, or (on hardware) fails the driver's
        limits.
    """
    hardware = isinstance(scenario.driver, Ur5eRtdeDriver)
    check = None
    if hardware:
        from drawing_drake.hardware.safety import check_plan

        # The driver's limits first: the workspace, the sheet, the speeds
        # and the force, each judged from the plan's positions.
        check = check_plan(plan, scenario, check_predictions=check_predictions)
    else:
        check_plan_on_sheet(plan, scenario.paper.size, scenario.surface_map)
    check_plan_meets_paper(plan)
    if dry_run:
        if not hardware:
            raise InputError(
                "a dry run checks a plan against a robot's limits; the "
                "scenario has no !Ur5eRtdeDriver driver."
            )
        return Run(log=None, check=check)
    H = H_paper_from_image
    if H is None:
        H, lens = calibrate_camera(scenario)
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    replanner = None
    if closed_loop is not None:
        replanner = make_replanner(
            scenario, plan, reference, trajectory, closed_loop
        )
    run_diagram = build_run_diagram(
        MakeDrawingStation(scenario, meshcat, stroke_path=stroke_path),
        trajectory,
        reference,
        H,
        lens,
        method=scenario.measurement.method,
        feedforward=command_feedforward(scenario),
        replanner=replanner,
    )
    simulator = Simulator(run_diagram.diagram)
    context = simulator.get_mutable_context()
    session = None
    if hardware:
        arm = run_diagram.station.GetSubsystemByName("ur5e_rtde")
        session = arm.session
    else:
        _start_simulation(run_diagram, context, trajectory, scenario.seed)
    if hardware or meshcat is not None:
        simulator.set_target_realtime_rate(1.0)

    first = trajectory.draw_start
    last = first + len(plan) - 1
    epsilon = run_diagram.epsilon
    if hardware:
        checkpoints = trajectory.t + epsilon
    else:
        end = float(trajectory.t[-1]) + scenario.simulation.deposition_period
        checkpoints = [
            trajectory.t[first] + epsilon,
            trajectory.t[last] + epsilon,
            end,
        ]
    zero = None
    if scenario.motion.zero_force_sensor:
        # At the hover, just before the touch-down: on hardware the servo
        # loop's zero_ftsensor(), in simulation the same tare at the same
        # moment.
        if hardware:
            zero = session.zero_force_sensor
        else:
            checkpoints = sorted(
                [trajectory.touch_down_time + epsilon, *checkpoints]
            )

            def zero():
                station = run_diagram.station
                zero_wrist_force(station, context)

    start = time.perf_counter()
    marks = {}
    stopped = _advance(
        simulator,
        checkpoints,
        session,
        marks,
        trajectory,
        first,
        last,
        zero=zero,
    )
    wall_time = time.perf_counter() - start
    samples = logged_samples(
        run_diagram, context, trajectory.t[first : last + 1], trajectory.dt
    )
    reached = len(samples["pose"])
    if not hardware and reached < len(plan):
        raise RuntimeError(
            "the run's log lacks samples: the simulation ended before the "
            "plan's last sample was logged."
        )
    if reached < 2:
        run = Run(
            log=None, check=check, stopped=stopped or "no plan sample reached"
        )
        return _stopped(run, keep_stopped, notes)
    if hardware:
        # The arm has lifted off; let it and the camera settle.
        time.sleep(scenario.driver.camera_settle)
    station_context = run_diagram.station.GetMyContextFromRoot(context)
    image = run_diagram.station.GetOutputPort(ports.CAMERA_RGB_IMAGE).Eval(
        station_context
    )
    widths = run_diagram.measurement.GetOutputPort("widths").Eval(
        run_diagram.measurement.GetMyContextFromRoot(context)
    )
    replans, estimate = [], None
    end_position = trajectory.q[-1].copy()
    if replanner is not None:
        replanner_context = replanner.GetMyContextFromRoot(context)
        plan = replanner.commanded_plan(replanner_context)
        replans = replanner.replans(replanner_context)
        estimate = replanner.estimate(replanner_context)
        end_position = np.array(
            replanner.GetOutputPort("position_commanded").Eval(
                replanner_context
            )
        )
    done = _first(plan, reached)
    ref = _first(reference, reached)
    if stopped:
        notes = (
            f"{notes}; stopped: {stopped}" if notes else f"stopped: {stopped}"
        )
    log = RunLog(
        info=run_info(
            scenario,
            plan.dt,
            source="hardware" if hardware else "sim",
            iteration=iteration,
            notes=notes,
        ),
        reference=ref,
        plan=done,
        measured=measured_rows(
            scenario,
            done,
            samples["pose"],
            samples["wrench"],
            trajectory.lean_offset,
        ),
        canvas=image,
        H_paper_from_image=H,
        widths={"t": ref.t, "x": ref.x, "y": ref.y, "width": widths[:reached]},
        truth=None if hardware else yaml_dump_typed(scenario.world),
        lens=lens,
    )
    nan = np.full((reached, 3), np.nan)
    true_tip = samples.get("true_tip", nan)
    run = Run(
        log=log,
        check=check,
        stopped=stopped,
        true_force=samples.get("true_force", nan[:, :1])[:, 0],
        true_tip_state=true_tip,
        true_tip_position=samples.get("true_position", nan),
        estimated_tip_state=samples["estimated"],
        world_tip_depth=None if hardware else float(true_tip[-1, 0]),
        wall_time=wall_time,
        simulated_time=float(checkpoints[-1]),
        draw_wall_time=marks.get("last", wall_time) - marks.get("first", 0.0),
        replans=replans,
        surface_estimate=estimate,
        end_position=None if stopped else end_position,
    )
    return _stopped(run, keep_stopped, notes) if stopped else run


def make_replanner(scenario, plan, reference, trajectory, config):
    """The ``StrokeReplanner`` of a closed-loop run of ``plan`` (its
    ``trajectory``) on the scenario's station, planning as ``plan`` was:
    the scenario's tool, planning model, surface map and planner."""
    from drawing_drake.systems.stroke_replanner import StrokeReplanner

    layout = arm_layout(scenario)
    return StrokeReplanner(
        reference,
        plan,
        trajectory,
        layout,
        scenario.tool,
        scenario.planning_model,
        scenario.surface_map,
        scenario.planner,
        layout.X_BP,
        feedforward=command_feedforward(scenario),
        config=config,
    )


def _start_simulation(run_diagram, context, trajectory, seed: int) -> None:
    """The world's noise, and the arm at the trajectory's first joints.

    In that order: ``SetRandomContext`` sets every state that is not
    random to its default, the servo's latency and low-pass to zero
    joints, which flung the arm about for its first 0.5 s (its tip to
    0.75 m up) when they came after the arm was placed."""
    run_diagram.diagram.SetRandomContext(context, RandomGenerator(seed))
    start_arm_at(run_diagram.station, context, trajectory.q[0])


def _advance(
    simulator,
    checkpoints,
    session,
    marks,
    trajectory,
    first,
    last,
    *,
    zero=None,
):
    """Advance through ``checkpoints``; returns why the run stopped early
    ("" when it did not). ``zero``, when given, is called once, at the
    first checkpoint from the touch-down's start on (the sensor's tare).
    With a hardware ``session``: connect first, stop the arm whatever
    happens, and turn safety stops and Ctrl-C into a reason."""
    from_start = time.perf_counter()
    first_time = trajectory.t[first]
    last_time = trajectory.t[last]
    zero_time = trajectory.touch_down_time

    def advance():
        pending = zero
        for checkpoint in checkpoints:
            if interrupted.is_set():
                raise KeyboardInterrupt
            simulator.AdvanceTo(float(checkpoint))
            if pending is not None and checkpoint >= zero_time:
                pending()
                pending = None
            if "first" not in marks and checkpoint >= first_time:
                marks["first"] = time.perf_counter() - from_start
            if "last" not in marks and checkpoint >= last_time:
                marks["last"] = time.perf_counter() - from_start

    if session is None:
        interrupted = threading.Event()
        simulator.Initialize()
        advance()
        return ""
    from drawing_drake.hardware.safety import SafetyStop

    stopped = ""
    with _ctrl_c_flag() as interrupted:
        try:
            session.connect(start=trajectory.q[0])
            simulator.Initialize()
            advance()
        except SafetyStop as stop:
            stopped = stop.reason
        except KeyboardInterrupt:
            stopped = "interrupted (Ctrl-C)"
        finally:
            session.stop()
    if interrupted.is_set() and not stopped:
        # Ctrl-C while the arm stopped after the last sample: the stroke is
        # whole, but the run still ends whatever called it.
        stopped = "interrupted (Ctrl-C)"
    return stopped


def _stopped(run: Run, keep: bool, notes: str) -> Run:
    if keep:
        return run
    raise RunStopped(
        f"the robot stopped the run ({notes or 'stroke'}): {run.stopped}.", run
    )


@contextlib.contextmanager
def _ctrl_c_flag():
    """An Event that SIGINT sets while the block runs (from the main
    thread; elsewhere SIGINT keeps raising KeyboardInterrupt)."""
    interrupted = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield interrupted
        return
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set())
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


def _first(table, count: int):
    """A Plan or ReferenceStroke cut to its first ``count`` samples."""
    if count == len(table):
        return table
    return type(table)(
        *(getattr(table, f.name)[:count] for f in dc.fields(table))
    )


def replay_pose(scenario: Scenario, plan: Plan) -> np.ndarray:
    """(N, 3) the TCP in P (m) at each plan sample when the simulated
    station follows ``plan``'s commands; no photograph is taken."""
    check_plan_meets_paper(plan)
    trajectory = plan_to_joint_trajectory(plan, arm_layout(scenario))
    run_diagram = build_run_diagram(
        MakeDrawingStation(scenario),
        trajectory,
        feedforward=command_feedforward(scenario),
    )
    simulator = Simulator(run_diagram.diagram)
    context = simulator.get_mutable_context()
    _start_simulation(run_diagram, context, trajectory, scenario.seed)
    first = trajectory.draw_start
    last = first + len(plan) - 1
    simulator.Initialize()
    simulator.AdvanceTo(float(trajectory.t[last]) + trajectory.dt)
    samples = logged_samples(
        run_diagram, context, trajectory.t[first : last + 1], trajectory.dt
    )
    return measured_rows(
        scenario,
        plan,
        samples["pose"],
        samples["wrench"],
        trajectory.lean_offset,
    )


def carry_wear(scenario: Scenario, previous: Run) -> Scenario:
    """``scenario`` with the world's pencil where ``previous`` left it: a
    simulated tip starts at the depth the last run wore it to (whatever
    ``scenario.tool`` states); a real pencil carries its own wear, so a
    hardware scenario is returned as it is."""
    if previous.world_tip_depth is None:
        return scenario
    carried = copy.deepcopy(scenario)
    carried.world.effects.tip_offset = TipOffset(
        offset=previous.world_tip_depth - scenario.tool.d0
    )
    return carried


def world_sharpened_depth(scenario: Scenario) -> float:
    """The depth (m) the simulated world's pencil is sharpened to:
    ``tool.d0`` plus any ``tip_offset``."""
    offset = scenario.world.effects.tip_offset
    return scenario.tool.d0 + (0.0 if offset is None else offset.offset)


def sharpen_world(scenario: Scenario, depth: float) -> None:
    """Put ``scenario``'s simulated pencil at ``depth`` (m), whatever
    ``scenario.tool.d0`` states (a ``tip_offset``; none at d0)."""
    offset = depth - scenario.tool.d0
    scenario.world.effects.tip_offset = (
        TipOffset(offset=offset) if offset != 0 else None
    )
