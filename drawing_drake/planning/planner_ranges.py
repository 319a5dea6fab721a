"""PlannerConfig's valid values, as a ``drawing_drake.ranges`` table.

Not registered yet: ``validate_planner`` in ``ocp_problem.py`` still checks
by hand, and a test holds this table to the same verdicts. To adopt it,
move the table beside PlannerConfig, register it (``ranges.table``), and
keep in ``validate_planner`` only what relates two fields: min_force <
max_force.
"""

from drawing_drake.planning.ocp_problem import SOLVERS, WIDTH_MODELS
from drawing_drake.ranges import Range

PLANNER_RANGES = {
    "solver": Range(choices=SOLVERS),
    "width_model": Range(choices=WIDTH_MODELS),
    "width_tolerance": Range(gt=0, unit="m"),
    "nominal_force": Range(gt=0, unit="N"),
    "force_tolerance": Range(gt=0, unit="N"),
    "z_speed_tolerance": Range(gt=0, unit="m/s"),
    "psi_rate_tolerance": Range(gt=0, unit="rad/s"),
    "min_force": Range(gt=0, unit="N", note="and < max_force"),
    "max_force": Range(gt=0, unit="N"),
    "max_z_speed": Range(gt=0, unit="m/s"),
    "max_psi_rate": Range(gt=0, unit="rad/s"),
    "max_iterations": Range(integer=True, ge=1, le=100000),
    "time_limit": Range(gt=0, optional=True, unit="s"),
    "on_unreachable": Range(choices=("error", "warn")),
}
