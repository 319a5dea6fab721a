"""The other lab's world: a Cartesian arm, the paper, the tip and a sensor.

Everything runs on a 2 ms grid (the sensor's 500 Hz) over the plan.

The arm (Cartesian, no joints), nominal figures:
- latency 2 ms: it acts on the command of 2 ms ago (linear interpolation
  between the plan's 8 ms samples, as its 500 Hz streamer does);
- a residual first-order lag of 4 ms on x, y, z and the wrist angle (no
  feedforward), so the tip trails its command by about 6 ms in all;
- compliance along the paper normal of 150 kN/m: the tip rides up by F / k,
  solved with the force law by fixed-point iteration;
- the lean is held exactly; the wrist angle (the major axis' heading in P)
  lags like x and y;
- measured TCP: the true tip plus white noise of 3 um in x and y and 2 um
  in z; measured psi: the plan's psi plus the wrist's lag behind its
  command, plus 0.1 mrad of noise.

The paper: a linear spring, F = theta (z_tip - z_surface) + theta0 = k_p p
with p = z_surface - z_tip the penetration, k_p = -theta = 2000 N/m and
theta0 = 0 (the planning model's figures), F >= 0.

The tip: true d0 equal to the stated d0; d grows by K_d F |dxy| with
K_d = 1e-3 1/N over each 2 ms step (the force at the step's start).

The force sensor (UR5e built-in figures, models/scenarios/sensors/
ur5e_builtin.yaml): 1.75 N white noise per 500 Hz sample, a 2 N bias
removed by a tare 1.5 s before the stroke (the mean of 100 samples, so a
residual of about 0.18 N stays), a drift random walk of 0.05 N/sqrt(s) from
the tare, a 2 ms delay. The log at the plan's 8 ms holds the mean of the
last four samples. "quiet": 0.03 N noise, 0.002 N/sqrt(s) drift.

Effects (the spec's "effects" mapping, each optional):
- surface_height: {slope: [sx, sy]} the sheet is a plane tilted by sx, sy
  (m/m) about its centre; {bump: {center, height, radius}} a raised-cosine
  bump h (1 + cos(pi r / R)) / 2 inside r < R.
- force_nonlinearity: {saturating: Fmax} F = Fmax tanh(k_p p / Fmax);
  {stiffening: p0} F = k_p p (1 + p / p0).
- wear_law: dd = K_d F_ref (F / F_ref)^n |dxy| (v / v_ref)^q with
  {force_exponent: n, reference_force: F_ref, speed_exponent: q,
  reference_speed: v_ref}.
- tracking_lag: {latency: extra s, time_constant: extra s of lag}.
- tip_offset: {offset: m} true d0 = stated d0 + offset.
- graphite_spread: {per_newton: m/N} added to both ellipse axes.
- paper_grain (uncatalogued): {amplitude: m, period: m} the laid paper's
  ribs add amplitude sin(2 pi x / period) to both axes (width ripples
  along x whatever the force).
- tip_chip (uncatalogued): {step: m} d jumps by step at a random moment in
  the middle fifth of the stroke.
- camera_bias is the camera's (camera.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter, lfilter_zi

from . import strokes, tip

STEP = 0.002
ARM = {"latency": 0.002, "time_constant": 0.004, "stiffness": 1.5e5}
POSE_NOISE = {"xy": 3e-6, "z": 2e-6, "psi": 1e-4}
PAPER_STIFFNESS = 2000.0
K_D_TRUE = 1.0e-3
SENSORS = {
    "ur5e": {
        "noise": 1.75,
        "bias": 2.0,
        "drift": 0.05,
        "delay": 0.002,
        "tare_samples": 100,
        "tare_lead": 1.5,
    },
    "quiet": {
        "noise": 0.03,
        "bias": 2.0,
        "drift": 0.002,
        "delay": 0.002,
        "tare_samples": 100,
        "tare_lead": 1.5,
    },
}


@dataclass
class Motion:
    """The world's truth on the 2 ms grid, and the log at the plan's rows."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    phi: np.ndarray
    force: np.ndarray
    d: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    measured: dict[str, np.ndarray] = field(default_factory=dict)


def surface_height(effects, x, y):
    eff = effects.get("surface_height") or {}
    z = np.zeros_like(x)
    if eff.get("slope") is not None:
        sx, sy = eff["slope"]
        z += sx * (x - strokes.SHEET[0] / 2) + sy * (y - strokes.SHEET[1] / 2)
    bump = eff.get("bump")
    if bump is not None:
        r = np.hypot(x - bump["center"][0], y - bump["center"][1])
        rad = bump["radius"]
        z += np.where(
            r < rad, bump["height"] * 0.5 * (1 + np.cos(np.pi * r / rad)), 0.0
        )
    return z


def force_law(effects, p):
    p = np.maximum(p, 0.0)
    lin = PAPER_STIFFNESS * p
    eff = effects.get("force_nonlinearity") or {}
    if eff.get("saturating") is not None:
        fmax = eff["saturating"]
        return fmax * np.tanh(lin / fmax)
    if eff.get("stiffening") is not None:
        return lin * (1.0 + p / eff["stiffening"])
    return lin


def _lag(u, tau):
    if tau <= 0:
        return u.copy()
    a = np.exp(-STEP / tau)
    zi = lfilter_zi([1 - a], [1, -a]) * u[0]
    return lfilter([1 - a], [1, -a], u, zi=zi)[0]


def simulate(plan, effects, sensor: str, rng) -> Motion:
    """The stroke in the lab's world: truth at 2 ms, and the 8 ms log."""
    lag = effects.get("tracking_lag") or {}
    latency = ARM["latency"] + lag.get("latency", 0.0)
    tau = ARM["time_constant"] + lag.get("time_constant", 0.0)
    sub = round(strokes.DT / STEP)
    t = np.arange((len(plan.t) - 1) * sub + 1) * STEP
    phi_cmd = np.unwrap(plan.heading + plan.psi + np.pi / 2)
    arm = {}
    for name, series in (
        ("x", plan.x),
        ("y", plan.y),
        ("z", plan.z),
        ("phi", phi_cmd),
    ):
        # the filter below lags a ramp by tau - STEP / 2: sample the command
        # half a step earlier so that the lag is tau
        u = np.interp(
            t - latency - (STEP / 2 if tau > 0 else 0), plan.t, series
        )
        arm[name] = _lag(u, tau)
    x, y, z_servo = arm["x"], arm["y"], arm["z"]
    z_surf = surface_height(effects, x, y)
    force = force_law(effects, z_surf - z_servo)
    for _ in range(8):
        force = force_law(effects, z_surf - z_servo - force / ARM["stiffness"])
    z = z_servo + force / ARM["stiffness"]

    # wear
    offset = (effects.get("tip_offset") or {}).get("offset", 0.0)
    step = np.hypot(np.diff(x), np.diff(y))
    wl = effects.get("wear_law") or {}
    n = wl.get("force_exponent", 1.0)
    f_ref = wl.get("reference_force", 2.5)
    q = wl.get("speed_exponent", 0.0)
    v_ref = wl.get("reference_speed", 0.025)
    f0 = force[:-1]
    rate = K_D_TRUE * f_ref * (f0 / f_ref) ** n
    if q != 0.0:
        rate = rate * (step / STEP / v_ref) ** q
    d = plan.d0 + offset + np.concatenate([[0.0], np.cumsum(rate * step)])
    chip = effects.get("tip_chip")
    t_chip = rng.uniform(0.4, 0.6) * t[-1]  # drawn always: same noise after
    if chip is not None:
        d = d + np.where(t >= t_chip, chip["step"], 0.0)
    alpha, beta = tip.axes(d, strokes.M_SLOPE, plan.gamma)
    spread = (effects.get("graphite_spread") or {}).get("per_newton", 0.0)
    alpha = alpha + spread * force
    beta = beta + spread * force
    grain = effects.get("paper_grain")
    if grain is not None:
        ripple = grain["amplitude"] * np.sin(2 * np.pi * x / grain["period"])
        alpha = alpha + ripple
        beta = beta + ripple
    motion = Motion(t, x, y, z, arm["phi"], force, d, alpha, beta)

    # the log at the plan's rows
    rows = np.arange(len(plan.t)) * sub
    nrow = len(rows)
    meas = {"t": plan.t.copy()}
    meas["x"] = x[rows] + rng.normal(0, POSE_NOISE["xy"], nrow)
    meas["y"] = y[rows] + rng.normal(0, POSE_NOISE["xy"], nrow)
    meas["z"] = z[rows] + rng.normal(0, POSE_NOISE["z"], nrow)
    meas["psi"] = (
        plan.psi
        + (arm["phi"][rows] - phi_cmd)
        + rng.normal(0, POSE_NOISE["psi"], nrow)
    )
    meas["force"] = _sensor(force, rows, SENSORS[sensor], rng)
    motion.measured = meas
    return motion


def _sensor(force, rows, fig, rng):
    """The tared wrist sensor's normal force, logged at the plan's rows."""
    delay = round(fig["delay"] / STEP)
    pre = 3 + delay
    lead = round(fig["tare_lead"] / STEP)
    # the force at each sample instant, a steady press before the plan
    seen = np.concatenate([np.full(pre + delay, force[0]), force])
    seen = seen[: len(seen) - delay]
    walk = np.cumsum(
        rng.normal(0, fig["drift"] * np.sqrt(STEP), lead + len(seen))
    )
    drift = walk[lead:] - walk[0]
    tare_noise = rng.normal(0, fig["noise"], fig["tare_samples"]).mean()
    raw = seen + fig["bias"] + drift + rng.normal(0, fig["noise"], len(seen))
    reading = raw - (fig["bias"] + tare_noise)
    idx = rows + pre
    return np.mean([reading[idx - k] for k in range(4)], axis=0)
