"""``ClosedLoopConfig``: how ``StrokeReplanner`` re-plans a stroke while
it is drawn, and its validation. The figures in the comments are the
paper's stroke at gamma = 50 deg, iteration 1, the UR5e's own sensor
(docs/planning.md#closed-loop).
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake.errors import InputError


@dc.dataclass(kw_only=True)
class ClosedLoopConfig:
    """How the stroke is re-planned while it is drawn."""

    # Re-plan every this many plan samples (k, >= 1).
    replan_every: int = 5
    # Samples re-planned each time (H, >= 2, > replan_every); 0 re-plans
    # the rest of the stroke. Pulled to the plan's force (force_tolerance)
    # a 10-sample window draws what the rest of the stroke does (V 2.34
    # mm over 4 seeds either way) and re-plans in 3.3-5.6 ms median, 10-16
    # ms worst, against 4.6-6.7 and 20-69 ms for the rest. The plan's own
    # pull, cut at a window, is not the plan's cost: it flattened the
    # force into a staircase.
    horizon: int = 10
    # planner.max_iterations per re-plan (warm-started): the IPM stops
    # after 50 times it.
    iterations: int = 1
    # Wall time (s) a re-plan's IPM may run from the re-plan's start; at
    # it the IPM's iterate is sent (strictly within the bounds). None: no
    # budget. Where the plan's force sits on planner.min_force the IPM
    # needs 22 iterations (8 ms) to reach the bound; the budget keeps the
    # re-plan inside the 8 ms sample period.
    budget: float | None = 0.005
    # sigma_F (N) of a re-plan's pull to the open-loop plan's force,
    # sample by sample; None: the rest of the stroke is pulled as the plan
    # was (planner.nominal_force, planner.force_tolerance), a window to the
    # plan's force with planner.force_tolerance. With the lean held the
    # width moves only with the wear, and the plan chose its force for the
    # wear ahead: tracking it drew a truer line (0.55 mm of drawn width
    # error over 4 seeds, against 0.74 mm re-optimising the wear from the
    # estimated tip, which chases the sensor's noise in it, and 0.65 mm
    # open loop).
    force_tolerance: float | None = 0.03
    # White noise SD of one normal-force sample (N); the UR5e's own: 1.75.
    force_noise: float = 1.75
    # Period of the surface estimate's updates (s): the force sensor's.
    estimate_period: float = 0.002
    # The estimate starts this long (s) after the stroke's first sample,
    # past the touch-down's transient (it reads 0.5-1 mm high for 40 ms).
    settle_time: float = 0.08
    # Prior SDs of the correction's offset (m) and slopes (dimensionless).
    offset_prior: float = 0.5e-3
    slope_prior: float = 0.01
    # The prior itself, a ``SurfaceEstimate`` (a stroke before's, about
    # this stroke's first point), instead of zero and the SDs above.
    prior: object = None
    # Random walk of the offset (m / sqrt(s)): the sensor's drift, read as
    # height (0.05 N/sqrt(s) over 2000 N/m).
    offset_drift: float = 2.5e-5
    # Largest correction (m) anywhere on the stroke; beyond it, clipped.
    max_correction: float = 1.0e-3
    # The tip is lifted above the open-loop plan only while it stays below
    # the estimated paper less this many of the estimate's SDs (kappa, >=
    # 0): early in a stroke under the UR5e's sensor the estimate is known
    # to 0.1-0.2 mm: departing in 40 um steps (z_rate 5 mm/s) it lifted
    # the tip off the paper in 2 of 4 seeds at kappa = 0 (V 4.1 mm). At
    # 0.5 mm/s the least world force is 0.03 N without it, 0.03-0.06 N
    # with it.
    contact_confidence: float = 2.0
    # Fastest change (m/s, rad/s) of the commanded z's and lean heading's
    # departure from the open-loop plan. A departure that moves in steps
    # shakes the tip: at 5 mm/s (40 um a sample) the drawn width rippled
    # by 2.6-3.0 um RMS sample to sample, against 0.4 um open loop, and V
    # was 2.62 mm; at 0.5 mm/s 0.6-0.7 um and 2.34 mm (4 seeds). A larger
    # error is taken up more slowly: 0.3 mm takes 0.6 s. heading_rate 0
    # (default) holds the plan's lean: a re-planned psi turned it fast
    # enough to throw the tip 0.5 mm sideways.
    z_rate: float = 0.5e-3
    heading_rate: float = 0.0


def validate_closed_loop(config: ClosedLoopConfig) -> None:
    """Raise InputError naming the first field out of range."""
    checks = (
        ("replan_every", config.replan_every, "an integer >= 1", None),
        ("horizon", config.horizon, "0 or an integer > replan_every", None),
        ("iterations", config.iterations, "an integer >= 1", None),
        ("force_noise", config.force_noise, "> 0", "N"),
        ("estimate_period", config.estimate_period, "> 0", "s"),
        ("settle_time", config.settle_time, ">= 0", "s"),
        ("offset_prior", config.offset_prior, "> 0", "m"),
        ("slope_prior", config.slope_prior, "> 0", ""),
        ("offset_drift", config.offset_drift, ">= 0", "m/sqrt(s)"),
        ("max_correction", config.max_correction, "> 0", "m"),
        ("contact_confidence", config.contact_confidence, ">= 0", ""),
        ("z_rate", config.z_rate, "> 0", "m/s"),
        ("heading_rate", config.heading_rate, ">= 0", "rad/s"),
    )
    if config.force_tolerance is not None:
        checks += (("force_tolerance", config.force_tolerance, "> 0", "N"),)
    if config.budget is not None:
        checks += (("budget", config.budget, "> 0", "s"),)
    for name, value, valid, unit in checks:
        if unit is None:
            ok = isinstance(value, int) and not isinstance(value, bool)
            if name == "horizon":
                ok = ok and (value == 0 or value > config.replan_every)
                ok = ok and value != 1
            else:
                ok = ok and value >= 1
        else:
            ok = isinstance(value, int | float) and math.isfinite(value)
            ok = ok and (value >= 0 if valid == ">= 0" else value > 0)
        if not ok:
            unit_text = f" {unit}" if unit else ""
            raise InputError(
                f"closed_loop.{name} = {value!r}{unit_text}: must be {valid}."
            )
    if config.prior is not None:
        _check_prior(config.prior)


def _check_prior(prior) -> None:
    """A prior's mean is 3 finite values, its covariance 3 x 3 symmetric
    with no negative variance."""
    try:
        mean = np.asarray(prior.mean, float)
        covariance = np.asarray(prior.covariance, float)
    except (AttributeError, TypeError, ValueError):
        mean = covariance = np.zeros(0)
    ok = mean.shape == (3,) and covariance.shape == (3, 3)
    ok = ok and bool(np.all(np.isfinite(mean)))
    ok = ok and bool(np.all(np.isfinite(covariance)))
    ok = ok and np.allclose(covariance, covariance.T)
    ok = ok and bool(np.all(np.diag(covariance) >= 0))
    if not ok:
        raise InputError(
            f"closed_loop.prior = {prior!r}: must be a SurfaceEstimate, a "
            "mean of 3 finite values and a symmetric 3 x 3 covariance."
        )
