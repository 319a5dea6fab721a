"""The diagnosis's model of the chain, stage by stage, and docs/design.md's
effect catalogue as augmentations of it.

The chain runs tracking -> force -> wear -> deposition -> measurement. Each
stage predicts its measured signal from the *measured* signals upstream of
it, so a gap shows at the stage that causes it and not downstream:

- tracking (signal ``pose``): the measured tip from the commands, through
  the nominal simulated arm (a replay of the commands on the station);
- force (``force``): the measured force from the measured tip, by the force
  map ``theta (z - z_surface) + theta0``;
- width (``width``; wear, deposition and measurement together, since no
  sensor sees the tip between them): the camera's width from the measured
  force, path and lean, through the wear law, the contact ellipse swept
  along the measured path and cut by the camera's cross-sections
  (``diagnosis.sections``), and a perfect camera.

The nominal parameters (theta, theta0, K_d) are fitted; the tool's d0 is the
one the log states. Each effect adds parameters to one stage, with the
world's own functions (``drawing_drake.world``, ``drawing_drake.tool``) so
the diagnosis and the simulated world share one model.
"""

import dataclasses as dc

import numpy as np

from drawing_drake import tool, world
from drawing_drake.diagnosis import sections

#: The stages in causal order, the signal each predicts, its unit.
STAGES = (
    ("tracking", "pose", "m"),
    ("force", "force", "N"),
    ("width", "width", "m"),
)
SIGNAL_OF = {stage: signal for stage, signal, _ in STAGES}
UNIT_OF = {signal: unit for _, signal, unit in STAGES}

#: Where surface polynomials are centred: the middle of the A5 sheet in P.
SURFACE_ORIGIN = (0.10, 0.075)


@dc.dataclass(frozen=True)
class Effect:
    """One catalogued effect: which stage it changes and its parameters.

    Attributes:
      name: docs/design.md's effect name.
      stage: the stage whose prediction it changes.
      params: parameter names, in the order of the fit vector.
      start: the fit's starting values (the effect off).
      lower, upper: bounds of each parameter.
      scale: typical size of each parameter, for the solver.
      variants: alternative laws the fit chooses between, or ().
    """

    name: str
    stage: str
    params: tuple
    start: tuple
    lower: tuple
    upper: tuple
    scale: tuple
    variants: tuple = ()

    def fixed(self, variant) -> tuple:
        """Parameters ``variant`` holds at their start (not fitted)."""
        return FIXED_IN_VARIANT.get((self.name, variant), ())

    def complexity(self, variant=None) -> int:
        """Fitted parameters, plus one for a choice of variant."""
        free = len(self.params) - len(self.fixed(variant))
        return free + (1 if self.variants else 0)


CATALOG = (
    Effect(
        "tracking_lag",
        "tracking",
        ("latency", "lag", "compliance", "deviation_scale"),
        (0.0, 0.0, 0.0, 1.0),
        (-0.02, -0.05, -2e-5, 0.0),
        (0.05, 0.2, 2e-4, 3.0),
        (1e-3, 1e-3, 1e-6, 0.1),
    ),
    Effect(
        "surface_height",
        "force",
        (
            "slope_x",
            "slope_y",
            "curvature",
            "bump_height",
            "bump_x",
            "bump_y",
            "bump_radius",
        ),
        (0.0, 0.0, 0.0, 0.0, 0.1, 0.075, 0.01),
        (-0.2, -0.2, -10.0, -3e-3, -0.05, -0.05, 3e-3),
        (0.2, 0.2, 10.0, 3e-3, 0.25, 0.2, 0.05),
        (1e-3, 1e-3, 0.1, 1e-4, 1e-2, 1e-2, 1e-3),
        variants=("smooth", "bump"),
    ),
    Effect(
        "force_nonlinearity",
        "force",
        ("shape",),
        (1.0,),
        (0.3,),
        (4.0,),
        (0.1,),
        variants=("stiffening", "saturating"),
    ),
    Effect(
        "wear_law",
        "width",
        ("force_exponent", "speed_exponent"),
        (1.0, 0.0),
        (0.2, -2.0),
        (6.0, 5.0),
        (0.1, 0.1),
        variants=("force_power", "speed_power"),
    ),
    Effect(
        "tip_offset",
        "width",
        ("offset",),
        (0.0,),
        (-1.0e-3,),
        (1.0e-3,),
        (1e-5,),
    ),
    Effect(
        "camera_bias",
        "width",
        ("width_bias", "width_scale"),
        (0.0, 0.0),
        (-0.5e-3, -0.3),
        (0.5e-3, 0.3),
        (1e-5, 1e-2),
    ),
    Effect(
        "graphite_spread",
        "width",
        ("per_newton",),
        (0.0,),
        (0.0,),
        (1.0e-3,),
        (1e-5,),
    ),
)
BY_NAME = {effect.name: effect for effect in CATALOG}
#: A smooth surface has no bump.
FIXED_IN_VARIANT = {
    ("surface_height", "smooth"): (
        "bump_height",
        "bump_x",
        "bump_y",
        "bump_radius",
    ),
    # A wear law in a power of the force or of the speed, not of both:
    # with both free, folds of five runs traded one exponent for the other
    # (on the lab world's F v set, F^1.3 v^1.1 without one run, F^0.85
    # v^0.83 without another), and the information criterion, blind to
    # how correlated a width residual is, chose both on most folds.
    ("wear_law", "force_power"): ("speed_exponent",),
    ("wear_law", "speed_power"): ("force_exponent",),
}
#: In the catalogue but acting on the planning model only: the world always
#: deposits the swept ellipse, so it is reported as the planning model's gap.
PLANNING_MODEL_EFFECTS = ("ellipse_projection",)


# --- Stage predictions ------------------------------------------------------


def predict_pose(
    run, replay, latency=0.0, lag=0.0, compliance=0.0, deviation_scale=1.0
) -> np.ndarray:
    """(N, 3) predicted tip in P (m), for an arm that differs from the
    nominal one either way: the commands ``latency`` (s) late, plus
    ``deviation_scale`` times the nominal arm's own deviation from them
    (``replay`` - commands; 1: the nominal arm, 0: an arm with none),
    ``lag`` (s) behind along the commands' velocity (a first-order lag),
    and raised along the paper's normal by ``compliance`` (m/N) times the
    measured force (0.2 s averaged, as the arm yields to it). Latency, lag
    and compliance may be negative: faster or stiffer than the nominal
    arm."""
    t = run.t
    late = t - latency

    def delayed(values):
        return np.column_stack(
            [np.interp(late, t, values[:, i]) for i in range(3)]
        )

    commanded = delayed(run.commanded)
    deviation = delayed(replay) - commanded
    velocity = delayed(np.gradient(run.commanded, run.dt, axis=0))
    predicted = commanded + deviation_scale * deviation - lag * velocity
    predicted[:, 2] += compliance * smoothed_force(run)
    return predicted


def smoothed_force(run) -> np.ndarray:
    """The measured force (N), less the run's ``force_zero``, averaged over
    0.2 s; 0 where not pressing."""
    window = max(1, int(round(0.2 / run.dt)))
    kernel = np.ones(window)
    valid = np.isfinite(run.force)
    total = np.convolve(
        np.where(valid, run.force - run.force_zero, 0.0), kernel, mode="same"
    )
    count = np.convolve(valid.astype(float), kernel, mode="same")
    return in_contact(run, total / np.maximum(count, 1.0))


def in_contact(run, force) -> np.ndarray:
    """``force`` (N) where ``run``'s tip presses, 0 elsewhere."""
    return np.where(sections.contact_mask(run.measured[:, 2]), force, 0.0)


def width_force(run) -> np.ndarray:
    """The force (N) the width stage wears and spreads the tip by: the
    run's ``wear_force`` (``fitting.choose_wear_force``), else
    ``smoothed_force``."""
    if run.wear_force is not None:
        return run.wear_force
    return smoothed_force(run)


def surface_of(
    slope_x=0.0,
    slope_y=0.0,
    curvature=0.0,
    bump_height=0.0,
    bump_x=0.1,
    bump_y=0.075,
    bump_radius=0.01,
) -> world.SurfaceHeight:
    """The world's ``surface_height`` with these parameters (a bump only
    when its height is not zero)."""
    bumps = []
    if bump_height != 0.0:
        bumps.append(
            world.Bump(
                center=[bump_x, bump_y], radius=bump_radius, height=bump_height
            )
        )
    return world.SurfaceHeight(
        slope=[slope_x, slope_y],
        origin=list(SURFACE_ORIGIN),
        curvature=curvature,
        bumps=bumps,
    )


def nonlinearity_of(variant, shape, theta, reference_depth):
    """The world's force law for ``variant``: stiffening with exponent
    ``shape``, or saturating at ``shape`` times the linear law's force at
    ``reference_depth``."""
    if variant == "stiffening":
        return world.Stiffening(exponent=shape, reference_depth=reference_depth)
    return world.Saturating(max_force=-theta * reference_depth * shape)


def predict_force(
    run, theta, theta0, *, surface=None, nonlinearity=None
) -> np.ndarray:
    """Predicted normal force (N) at the measured tip, by the world's law."""
    x, y, z = run.measured.T
    penetration = world.surface_height(x, y, surface) - z
    return world.normal_force(penetration, theta, theta0, nonlinearity)


#: The speed the wear law's speed term is relative to (m/s): the paper's
#: 25 mm/s, so K_d keeps its meaning at the paper's speed.
REFERENCE_SPEED = 0.025
#: Slower steps count as this fraction of it (a stop would wear nothing,
#: or, with a negative exponent, without bound).
MIN_SPEED_FRACTION = 0.05


def wear_increments(run, *, force_exponent=1.0, speed_exponent=0.0):
    """Depth gained per unit K_d over each sample step (m N): K_d F^n
    (v / ``REFERENCE_SPEED``)^q |dxy| at the measured path and
    ``width_force`` (a law in a power of the raw force, on a sensor's
    noise, would wear by the noise's own mean power: a UR5e's 1.8 N on
    2.5 N). Not the world's own speed term (1 + c v), which cannot wear in
    proportion to the speed: the power law covers both, to first order
    about the reference."""
    step = np.linalg.norm(np.diff(run.measured[:, :2], axis=0), axis=1)
    force = np.maximum(width_force(run)[:-1], 0.0)
    increment = tool.wear_step(
        0.0, force, step, 1.0, force_exponent=force_exponent
    )
    if speed_exponent != 0.0:
        speed = np.maximum(step / run.dt / REFERENCE_SPEED, MIN_SPEED_FRACTION)
        increment = increment * speed**speed_exponent
    return np.concatenate([[0.0], np.cumsum(increment)])


def predict_width(
    run,
    K_d,
    *,
    offset=0.0,
    force_exponent=1.0,
    speed_exponent=0.0,
    width_bias=0.0,
    width_scale=0.0,
    per_newton=0.0,
    law="section",
) -> np.ndarray:
    """Predicted camera width (m) at each sample.

    d = d0 + ``offset`` + K_d times the wear so far; the contact ellipse's
    axes grown by ``per_newton`` F; its extent in the camera's
    cross-sections as the measured tip swept it (``law`` "section", the
    world's: ``diagnosis.sections``), across the path at psi ("swept"), or
    by the paper's max() law ("paper"); as the camera reads it: scaled by
    1 + ``width_scale`` (a pixel-size error, or blur and threshold that
    widen narrow lines more) plus ``width_bias``.
    """
    d = (
        run.tool.d0
        + offset
        + K_d
        * wear_increments(
            run,
            force_exponent=force_exponent,
            speed_exponent=speed_exponent,
        )
    )
    d = np.maximum(d, 1e-6)
    alpha, beta = tool.ellipse_axes(d, run.tool.m, run.tool.gamma)
    grow = per_newton * np.maximum(width_force(run), 0.0)
    alpha, beta = alpha + grow, beta + grow
    if law == "section":
        per_section = sections.section_widths(
            run.sections, alpha, beta, sections.contact_mask(run.measured[:, 2])
        )
        width = run.sections.on_samples(per_section)
    else:
        psi = tool.fold_psi(run.psi) if run.tool.gamma != 0 else 0.0 * run.psi
        if law == "paper":
            width = tool.deposition_width(alpha, beta, psi)
        else:
            width = tool.swept_width(alpha, beta, psi)
    return width * (1.0 + width_scale) + width_bias


def effect_world_params(effect: Effect, values, variant, nominal) -> dict:
    """The fitted parameters as a report shows them: the world's fields
    where the effect is one of the world's (SI)."""
    p = dict(zip(effect.params, (float(v) for v in values), strict=True))
    if effect.name == "force_nonlinearity":
        theta = nominal["theta"]
        depth = nominal["reference_depth"]
        if variant == "stiffening":
            return {
                "law": "stiffening",
                "exponent": p["shape"],
                "reference_depth": depth,
            }
        return {"law": "saturating", "max_force": -theta * depth * p["shape"]}
    if effect.name == "surface_height":
        bumps = []
        if variant == "bump":
            bumps.append(
                {
                    "center": [p["bump_x"], p["bump_y"]],
                    "radius": p["bump_radius"],
                    "height": p["bump_height"],
                }
            )
        return {
            "slope": [p["slope_x"], p["slope_y"]],
            "origin": list(SURFACE_ORIGIN),
            "curvature": p["curvature"],
            "bumps": bumps,
        }
    if effect.name == "wear_law":
        return {"law": variant, **p}
    return p


def surface_extremes(params, extent=(0.0, 0.0, 0.2, 0.15)):
    """Height (m) of a fitted surface at the sheet's four edge midpoints."""
    surface = world.SurfaceHeight(
        slope=list(params["slope"]),
        origin=list(params["origin"]),
        curvature=params["curvature"],
    )
    x0, y0, x1, y1 = extent
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    points = {"right": (x1, cy), "left": (x0, cy), "top": (cx, y1)}
    points["bottom"] = (cx, y0)
    return {
        name: float(world.surface_height(x, y, surface))
        for name, (x, y) in points.items()
    }
