"""``Run``: what a stroke on either station returns."""

import dataclasses as dc

import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.runlog import RunLog


@dc.dataclass
class Run:
    """A run: its log, the plan check, why it stopped, and the world's truth.

    Attributes:
      log: the run log (what any station writes); None for a dry run, or a
        run stopped before its second plan sample.
      check: the hardware plan check (``safety.PlanCheck``), or None in
        simulation.
      stopped: why the run ended early ("" when it ran to the end).
      true_force: the world's normal force at each plan sample (N); NaN
        where the world is not simulated.
      true_tip_state: (N, 3) the world's [d, alpha, beta] at each sample.
      true_tip_position: (N, 3) the world's TCP in P at each sample (m).
      estimated_tip_state: (N, 3) ``tool.tip_state_estimated``.
      world_tip_depth: the world's tip depth d at the end (m), None where
        the pencil is real and carries its own wear.
      wall_time: seconds the run took.
      simulated_time: seconds of the run's diagram time.
      draw_wall_time: seconds the drawing (first to last plan sample) took.
      replans: a closed-loop run's ``stroke_replanner.Replan`` records
        (empty open loop).
      surface_estimate: a closed-loop run's estimate of the plane at its
        end (``surface_estimate.SurfaceEstimate``), None open loop.
      end_position: the arm's last joint command (rad, 6), where the next
        run may start; None for a run that did not end.
    """

    log: RunLog | None
    check: object = None
    stopped: str = ""
    true_force: np.ndarray = dc.field(default_factory=lambda: np.zeros(0))
    true_tip_state: np.ndarray = dc.field(
        default_factory=lambda: np.zeros((0, 3))
    )
    true_tip_position: np.ndarray = dc.field(
        default_factory=lambda: np.zeros((0, 3))
    )
    estimated_tip_state: np.ndarray = dc.field(
        default_factory=lambda: np.zeros((0, 3))
    )
    world_tip_depth: float | None = None
    wall_time: float = 0.0
    simulated_time: float = 0.0
    draw_wall_time: float = 0.0
    replans: list = dc.field(default_factory=list)
    surface_estimate: object = None
    end_position: np.ndarray | None = None


class RunStopped(InputError):
    """The robot stopped a run that its caller needed whole; ``run`` holds
    what was logged."""

    #: The command line's exit code for it.
    exit_code = 3

    def __init__(self, message: str, run: Run):
        super().__init__(message)
        self.run = run
