"""The paper's stroke OCP, condensed: its data, guess and reachability.

The paper plans x̄ = [x, y, z, psi] as a single integrator to track
s = [x, y, W]. Here the path x, y is held to the reference (the x, y weight
of Q taken to its limit). The paper's metric V only concerns the width, and
a free path lets an optimiser zig-zag the pencil to lengthen its path and
wear the tip faster. With the path fixed, each step's length |dxy| is known,
so the paper's wear d(t+1) = d(t) + K_d F(t) |dxy| is *linear* in z (F is
linear in z), and the only nonlinearity left is the width

    W = alpha(d) cos psi            (the paper's max() law), or
    W = sqrt(alpha^2 cos^2 psi + beta^2 sin^2 psi)   (the swept law).

The max() law's kink is removed exactly, not smoothed: its branch switch
psi* = atan(alpha / beta) does not depend on d, and on psi in [0, psi*] the
law is alpha cos psi, which reaches every width the other branch can. psi is
kept there. At gamma = 0 the tip is round: psi is fixed at 0, where both
laws give W = alpha.

Decision variables (scaled for the solvers): z (mm), psi (rad), d (mm), one
each per sample. Cost, integrated over time (each term times dt):

    ((W - W_ref) / sigma_W)^2 + ((F - F_nom) / sigma_F)^2
    + (vz / sigma_vz)^2 + (omega_psi / sigma_omega)^2

subject to the wear dynamics, F_min <= F <= F_max (the rigid mount makes
excess force a hard limit), |vz| <= vz_max, |omega_psi| <= omega_max and
0 <= psi <= psi_max.
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake import tool
from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.planning.nominal import rate_limited
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.ranges import Range, check_ranges, table
from drawing_drake.stroke import ReferenceStroke

SOLVERS = ("ipm", "snopt", "ipopt")
#: Millimetres per metre: the solvers work in z and d in mm, so that the
#: numbers they see are near 1.
MM = 1000.0
#: Solvers the planner had and no longer has, and what replaced them.
REMOVED_SOLVERS = {
    "scp": "the Gauss-Newton SCP over Clarabel was removed; the banded "
    "interior-point method 'ipm', the default, plans to the same optimum "
    "or lower",
}
#: The most samples one problem may have. Time and memory grow linearly:
#: on 2 shared cores, 100k samples (13 min of drawing at dt = 8 ms) plan in
#: 3.5-3.7 s and 0.31-0.34 GB with the default solver (scripts/bench_ocp.py
#: --scale); beyond this limit a stroke is planned in pieces.
MAX_SAMPLES = 120_000
WIDTH_MODELS = ("paper", "swept")
#: A width beyond the tip's reach by no more than this (m) is reachable:
#: round-off, far below what a camera resolves.
REACH_SLACK = 1e-6


class PlanningError(InputError):
    """A plan that cannot be made: unreachable, infeasible, or unsolved."""


def time_limit_error(
    limit: float, solver: str, iterations: int | str, elapsed: float
) -> PlanningError:
    """The error of a solve stopped by ``planner.time_limit`` (s)."""
    return PlanningError(
        f"planner.time_limit = {limit:g} s reached after {iterations} "
        f"iterations of {solver} ({elapsed:.3g} s): no plan. Raise "
        "planner.time_limit (--time-limit), or null it for no limit."
    )


@dc.dataclass(kw_only=True)
class PlannerConfig:
    """The OCP's weights, bounds and solver."""

    # ipm (the banded interior-point method), snopt or ipopt.
    solver: str = "ipm"
    # "paper" (max law) or "swept" (the ellipse's exact extent).
    width_model: str = "paper"
    # Width tolerance sigma_W (m): the cost's unit of width error.
    width_tolerance: float = 1.0e-5
    # Pull towards the nominal force (N, and its tolerance sigma_F, N); it
    # settles the force where the width does not.
    nominal_force: float = 1.5
    force_tolerance: float = 2.0
    # Rate tolerances sigma_vz (m/s) and sigma_omega (rad/s).
    z_speed_tolerance: float = 1.0e-3
    psi_rate_tolerance: float = 0.5
    # Hard bounds: force (N), z speed (m/s), psi rate (rad/s).
    min_force: float = 0.3
    max_force: float = 4.0
    max_z_speed: float = 0.02
    max_psi_rate: float = 2.0
    # Iteration budget: the IPM stops after 50 times it; SNOPT and IPOPT
    # keep their own limits.
    max_iterations: int = 60
    # Wall-clock limit on the solve (s), for every solver; None: no limit.
    # Reaching it raises PlanningError.
    time_limit: float | None = None
    # "error" refuses a reference the tip cannot draw; "warn" plans the
    # best it can and logs why.
    on_unreachable: str = "error"


PLANNER_RANGES = table(
    PlannerConfig,
    {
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
    },
)


def validate_planner(config: PlannerConfig) -> None:
    """Raise InputError naming the first field out of range: the solver
    (a removed one says what replaced it), ``PLANNER_RANGES``, then the
    force bounds' order."""
    if config.solver in REMOVED_SOLVERS:
        raise InputError(
            f"planner.solver = {config.solver!r}: "
            f"{REMOVED_SOLVERS[config.solver]}. Valid solvers are "
            f"{list(SOLVERS)}; leave planner.solver out for 'ipm'."
        )
    if config.solver not in SOLVERS:
        raise InputError(
            f"planner.solver = {config.solver!r}: valid solvers are "
            f"{list(SOLVERS)}."
        )
    check_ranges(config, "planner")
    if not config.min_force < config.max_force:
        raise InputError(
            f"planner force bounds [{config.min_force!r}, "
            f"{config.max_force!r}] N are infeasible: need min_force < "
            "max_force."
        )


@dc.dataclass(frozen=True)
class StrokeProblem:
    """The condensed OCP's data for one reference (SI unless noted).

    Attributes:
      reference: the reference stroke (N + 1 samples).
      step: (N,) path length of each step |dxy| (m).
      z_ref: (N + 1,) surface height under the path (m).
      width_per_depth: (c_alpha, c_beta): ellipse axes per unit d.
      psi_max: upper bound on psi (rad); 0 fixes psi at gamma = 0.
      z_bounds: ((N + 1,), (N + 1,)) lower and upper z (m) from the force
        bounds.
    """

    reference: ReferenceStroke
    tool: ToolConfig
    model: PlanningModelConfig
    surface: SurfaceMap
    config: PlannerConfig
    step: np.ndarray
    z_ref: np.ndarray
    width_per_depth: tuple[float, float]
    psi_max: float
    z_bounds: tuple[np.ndarray, np.ndarray]
    # The pencil's heading is tangent + sign psi + pi/2 + k pi: the ellipse
    # is the same under psi -> -psi and a half turn. ``sign`` (N + 1,) and
    # ``turn`` (N,), the tangent's change plus the k pi, are chosen before
    # solving (``choose_heading_branches``) so that heading_rate is linear.
    sign: np.ndarray | None = None
    turn: np.ndarray | None = None
    # (N + 1,) F_nom per sample (N): config.nominal_force, or a caller's
    # own profile (the closed loop's window pulls to the held plan's).
    nominal: np.ndarray | None = None
    # (N + 1,) |psi| (rad) on the chosen branches, held fixed: psi is then
    # no decision variable (the closed loop's window when the lean is held).
    fixed_psi: np.ndarray | None = None
    # The height (m) sent just before the first sample, or None: its z
    # speed term ties the first sample to it (a window of a stroke being
    # drawn starts where the commands are).
    z_before: float | None = None

    @property
    def nominal_force(self) -> np.ndarray:
        """F_nom (N) per sample."""
        if self.nominal is None:
            return np.full(self.size, self.config.nominal_force)
        return self.nominal

    def _from_before(self, z):
        """z (m) with ``z_before`` ahead of it, when there is one."""
        if self.z_before is None:
            return np.asarray(z)
        return np.concatenate([[self.z_before], z])

    def heading_steps(self, psi):
        """Change of the pencil's heading per step (rad), (N,)."""
        sign = np.ones(self.size) if self.sign is None else self.sign
        turn = np.zeros(self.size - 1) if self.turn is None else self.turn
        return sign[1:] * psi[1:] - sign[:-1] * psi[:-1] + turn

    @property
    def dt(self) -> float:
        return self.reference.dt

    @property
    def size(self) -> int:
        return len(self.reference)

    def force(self, z):
        """F (N) at heights z (m), by the planning model."""
        return tool.contact_force(
            z, self.z_ref, self.model.theta, self.model.theta0
        )

    def depth(self, z) -> np.ndarray:
        """d (m) along the stroke for heights z (m): the linear wear."""
        wear = self.model.K_d * self.force(z)[:-1] * self.step
        return self.tool.d0 + np.concatenate([[0.0], np.cumsum(wear)])

    def width(self, d, psi):
        """The width law of the problem (m) for depth d (m), psi (rad)."""
        c_alpha, c_beta = self.width_per_depth
        if self.config.width_model == "swept":
            return tool.swept_width(c_alpha * d, c_beta * d, psi)
        return c_alpha * d * np.cos(psi)

    def cost(self, z, psi) -> float:
        """The objective at (z, psi); d follows from z."""
        c = self.config
        dt = self.dt
        width = self.width(self.depth(z), psi)
        terms = (
            np.sum(((width - self.reference.width) / c.width_tolerance) ** 2)
            + np.sum(
                ((self.force(z) - self.nominal_force) / c.force_tolerance) ** 2
            )
            + np.sum(
                (np.diff(self._from_before(z)) / dt / c.z_speed_tolerance) ** 2
            )
            + np.sum((self.heading_steps(psi) / dt / c.psi_rate_tolerance) ** 2)
            * (self.fixed_psi is None)
        )
        return float(dt * terms)


def make_problem(
    reference: ReferenceStroke,
    tool_config: ToolConfig,
    model: PlanningModelConfig,
    surface: SurfaceMap,
    config: PlannerConfig,
    nominal_force=None,
) -> StrokeProblem:
    """The condensed OCP for ``reference``; validates the inputs.
    ``nominal_force``: F_nom per sample (N), or None for
    ``config.nominal_force`` everywhere."""
    validate_planner(config)
    nominal = None
    if nominal_force is not None:
        nominal = np.asarray(nominal_force, float)
        if nominal.shape != (len(reference),) or not np.all(
            np.isfinite(nominal)
        ):
            raise InputError(
                f"nominal_force: {nominal.shape} values for a reference of "
                f"{len(reference)} samples; give one finite force (N) per "
                "sample."
            )
    if len(reference) > MAX_SAMPLES:
        raise PlanningError(
            f"the reference has {len(reference)} samples ("
            f"{reference.duration:.0f} s at dt = {reference.dt:g} s); one "
            f"plan takes at most {MAX_SAMPLES} (time and memory grow with "
            "the samples; docs/performance.md): split the stroke into "
            f"pieces of at most {MAX_SAMPLES} samples."
        )
    if not (math.isfinite(model.theta) and model.theta < 0):
        raise PlanningError(
            f"planning_model.theta = {model.theta!r} N/m: the force map needs "
            "theta < 0 so that pressing in gives a positive force."
        )
    if not (math.isfinite(model.K_d) and model.K_d >= 0):
        raise PlanningError(
            f"planning_model.K_d = {model.K_d!r}: must be >= 0."
        )
    step = np.hypot(np.diff(reference.x), np.diff(reference.y))
    z_ref = surface.height(reference.x, reference.y)
    c_alpha, c_beta = tool.ellipse_axes(1.0, tool_config.m, tool_config.gamma)
    psi_max = psi_bound(tool_config, config.width_model)
    theta, theta0 = model.theta, model.theta0
    # theta < 0: more force is lower z.
    lower = z_ref + (config.max_force - theta0) / theta
    upper = z_ref + (config.min_force - theta0) / theta
    return StrokeProblem(
        reference=reference,
        tool=tool_config,
        model=model,
        surface=surface,
        config=config,
        step=step,
        z_ref=z_ref,
        width_per_depth=(float(c_alpha), float(c_beta)),
        psi_max=psi_max,
        z_bounds=(lower, upper),
        nominal=nominal,
    )


def psi_bound(tool_config: ToolConfig, width_model: str) -> float:
    """The largest psi (rad) the planner turns the pencil to: 0 at
    gamma = 0 (a round tip has no orientation), the max() law's switch
    angle with the paper's law, pi / 2 with the swept ellipse."""
    if tool_config.gamma == 0:
        return 0.0
    if width_model == "paper":
        return tool.max_law_switch_angle(tool_config.m, tool_config.gamma)
    return math.pi / 2


def width_range(d_narrow, d_wide, tool_config: ToolConfig, width_model):
    """(narrowest, widest) width (m) the tip draws: turned to its narrowest
    at depth ``d_narrow``, along its major axis at ``d_wide`` (m; scalars
    or arrays)."""
    c_alpha, c_beta = tool.ellipse_axes(1.0, tool_config.m, tool_config.gamma)
    psi_max = psi_bound(tool_config, width_model)
    if psi_max == 0:
        narrowest = c_alpha * d_narrow
    elif width_model == "paper":
        narrowest = c_alpha * d_narrow * math.cos(psi_max)
    else:
        narrowest = c_beta * d_narrow
    return narrowest, c_alpha * d_wide


def reach(problem: StrokeProblem):
    """(d_low, d_high, narrowest, widest), each (N,) (m): at each sample
    the depth of the least worn tip (always at the force floor) and its
    narrowest width, the depth of the most worn one (always at the force
    limit) and its widest."""
    d_low = problem.depth(problem.z_bounds[1])
    d_high = problem.depth(problem.z_bounds[0])
    narrowest, widest = width_range(
        d_low, d_high, problem.tool, problem.config.width_model
    )
    return d_low, d_high, narrowest, widest


def width_shortfall(problem: StrokeProblem) -> tuple[float, float]:
    """(too narrow, too wide) (m, each >= 0): the most a reference width
    lies below the narrowest the tip draws there, and above the widest
    (``reach``); (0, 0) for a reachable reference."""
    _, _, narrowest, widest = reach(problem)
    width = problem.reference.width
    return (
        max(float(np.max(narrowest - width)), 0.0),
        max(float(np.max(width - widest)), 0.0),
    )


def reachability_problems(problem: StrokeProblem) -> list[str]:
    """Why the reference cannot be drawn, in numbers; empty if it can.

    At each sample the tip can draw from the narrowest width of the least
    worn tip (always at the force floor) to the widest of the most worn one
    (always at the force limit); a width beyond either by more than
    ``REACH_SLACK`` is a problem.
    """
    reference = problem.reference
    c_alpha, _ = problem.width_per_depth
    d_low, d_high, narrowest, widest = reach(problem)
    gamma = math.degrees(problem.tool.gamma)
    found = []
    over = reference.width - widest
    wide = np.flatnonzero(over > REACH_SLACK)
    if wide.size:
        k = int(wide[0])
        need = reference.width[k] / c_alpha
        found.append(
            f"{reference.width[k] * 1e3:.3f} mm (sample {k}, t = "
            f"{reference.t[k]:.3f} s) needs d >= {need * 1e3:.3f} mm at gamma"
            f" = {gamma:.1f} deg; d0 = {problem.tool.d0 * 1e3:.3f} mm and at "
            f"most {(d_high[k] - problem.tool.d0) * 1e3:.3f} mm of wear by "
            f"then at the {problem.config.max_force:g} N force limit "
            f"({wide.size} of {len(reference)} samples too wide, by up to "
            f"{np.max(over) * 1e6:.1f} um)"
        )
    under = narrowest - reference.width
    narrow = np.flatnonzero(under > REACH_SLACK)
    if narrow.size:
        k = int(narrow[0])
        found.append(
            f"{reference.width[k] * 1e3:.3f} mm (sample {k}, t = "
            f"{reference.t[k]:.3f} s) is {under[k] * 1e6:.1f} um narrower "
            f"than the {narrowest[k] * 1e3:.3f} mm the tip draws at its "
            f"narrowest there (d = {d_low[k] * 1e3:.3f} mm, gamma = "
            f"{gamma:.1f} deg) ({narrow.size} of {len(reference)} samples "
            f"too narrow, by up to {np.max(under) * 1e6:.1f} um)"
        )
    return found


def initial_guess(problem: StrokeProblem):
    """(z, psi): the path at the nominal force, psi drawing the width.

    z gives the nominal force (within bounds); d follows it; psi inverts
    the width law at that d, turning no faster than allowed.
    """
    c = problem.config
    force = np.clip(problem.nominal_force, c.min_force, c.max_force)
    z = problem.z_ref + (force - problem.model.theta0) / problem.model.theta
    if problem.psi_max == 0:
        return z, np.zeros(problem.size)
    d = problem.depth(z)
    c_alpha, c_beta = problem.width_per_depth
    if c.width_model == "paper":
        ratio = problem.reference.width / (c_alpha * d)
        psi = np.arccos(np.clip(ratio, math.cos(problem.psi_max), 1.0))
    else:
        # W^2 = d^2 (ca^2 - (ca^2 - cb^2) sin^2 psi).
        target = (problem.reference.width / d) ** 2
        s2 = (c_alpha**2 - target) / (c_alpha**2 - c_beta**2)
        psi = np.arcsin(np.sqrt(np.clip(s2, 0.0, 1.0)))
    psi = rate_limited(psi, 0.9 * c.max_psi_rate, problem.dt)
    return z, np.clip(psi, 0.0, problem.psi_max)
