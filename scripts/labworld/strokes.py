"""The lab's strokes and its plans (its own nominal planning model).

Each stroke is a turtle path: straight pieces and circular pieces joined
tangentially (a line; an arc of radius 20-40 mm sweeping 70-120 deg; an L or
a V corner (a turn of 90 or 120 deg) rounded by a 10 mm fillet, the arm
slowing to 30 % of its speed there, so that the wrist turns at most about
90 deg/s). The time law rises from rest over 0.3 s (a smoothstep), cruises at
15-35 mm/s and comes to rest at a constant deceleration over the last few
millimetres; the stroke starts and ends pressed (the plan's z presses from
its first sample). Every point stays 25 mm inside the A5 sheet and the
stroke's middle lies within 12 mm of the sheet's centre, so that strokes
cross the middle of the sheet.

The pressing force rises or falls smoothly between two values in
1.5-3.5 N along the stroke. At gamma = 50 deg psi ramps between two values
in 0.15-1.2 rad (the width changes along the stroke); at gamma = 0 psi = 0.

The plan is the lab's nominal model: z = (F - theta0) / theta on a flat
sheet, d grows by K_d F |dxy| (the force at a segment's start wears it), and
the width is the ellipse's swept width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import tip

SHEET = (0.2, 0.15)
MARGIN = 0.025
DT = 0.008
M_SLOPE = 5.45
GAMMA50 = np.deg2rad(50.0)
D0 = {0: 1.0e-3, 50: 1.9e-3}
THETA = -2000.0
THETA0 = 0.0
K_D = 1.0e-3
FILLET = 0.010


@dataclass
class Plan:
    kind: str
    gamma: float
    d0: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    psi: np.ndarray
    heading: np.ndarray
    force: np.ndarray
    d: np.ndarray
    width: np.ndarray
    speed: float

    def table(self) -> dict[str, np.ndarray]:
        def rate(a):
            r = np.zeros_like(a)
            r[:-1] = np.diff(a) / DT
            return r

        return {
            "t": self.t,
            "x": self.x,
            "y": self.y,
            "z": self.z,
            "psi": self.psi,
            "vx": rate(self.x),
            "vy": rate(self.y),
            "vz": rate(self.z),
            "omega_psi": rate(self.psi),
            "force": self.force,
            "d": self.d,
            "width": self.width,
        }


def _turtle(pieces, step=5e-5):
    """Dense points, headings and arc lengths of (length, curvature) pieces."""
    s_all, k_all = [0.0], [pieces[0][1]]
    s0 = 0.0
    for length, kappa in pieces:
        n = max(2, int(np.ceil(length / step)))
        s = s0 + np.linspace(0.0, length, n + 1)[1:]
        s_all.extend(s)
        k_all.extend([kappa] * n)
        s0 += length
    s = np.asarray(s_all)
    kappa = np.asarray(k_all)
    ds = np.diff(s)
    heading = np.concatenate([[0.0], np.cumsum(kappa[1:] * ds)])
    mid = heading[:-1] + 0.5 * np.diff(heading)
    x = np.concatenate([[0.0], np.cumsum(np.cos(mid) * ds)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(mid) * ds)])
    return s, x, y, heading


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _time_law(total, v0, dip_at=None, rise=0.3, fine=1e-3):
    """Arc length s(t) at the plan's samples: rise, cruise, dip, stop."""
    u_stop = v0 * 0.15 / 2.0
    s, t = 0.0, 0.0
    out = [0.0]
    ts = [0.0]
    while total - s > 1e-7 and t < 30.0:
        v = v0 * max(_smoothstep(t / rise), 0.02)
        if dip_at is not None:
            centre, half = dip_at
            v *= 1.0 - 0.7 * np.exp(-(((s - centre) / half) ** 4))
        v *= np.sqrt(min(1.0, (total - s) / u_stop))
        s = min(total, s + v * fine)
        t += fine
        out.append(s)
        ts.append(t)
    n = int(np.ceil(t / DT)) + 1
    tk = np.arange(n) * DT
    return tk, np.interp(tk, ts, out)


def _pieces(kind, rng, v0):
    if kind == "line":
        t_target = rng.uniform(2.6, 4.6)
        length = float(np.clip(v0 * (t_target - 0.3), 0.04, 0.11))
        return [(length, 0.0)], None
    if kind == "arc":
        radius = rng.uniform(0.02, 0.04)
        sweep = np.deg2rad(rng.uniform(70.0, 120.0))
        sign = rng.choice([-1.0, 1.0])
        return [(radius * sweep, sign / radius)], None
    turn = np.deg2rad(rng.choice([90.0, 120.0]))
    sign = rng.choice([-1.0, 1.0])
    leg1, leg2 = rng.uniform(0.025, 0.045, size=2)
    arc = FILLET * turn
    return [
        (leg1, 0.0),
        (arc, sign / FILLET),
        (leg2, 0.0),
    ], (leg1 + 0.5 * arc, 0.5 * arc + 0.004)


def make_plan(kind: str, gamma_deg: int, rng) -> Plan:
    """One stroke of the given kind, placed on the sheet, and its plan."""
    gamma = np.deg2rad(float(gamma_deg))
    d0 = D0[gamma_deg]
    for _ in range(200):
        v0 = rng.uniform(0.015, 0.035)
        pieces, dip = _pieces(kind, rng, v0)
        total = sum(p[0] for p in pieces)
        if kind != "line":
            v0 = float(np.clip(total / rng.uniform(2.2, 4.2), 0.015, 0.035))
        s, x, y, heading = _turtle(pieces)
        rot = rng.uniform(-np.pi, np.pi)
        c, sn = np.cos(rot), np.sin(rot)
        xr, yr = c * x - sn * y, sn * x + c * y
        im = np.searchsorted(s, 0.5 * total)
        target = np.array(SHEET) / 2 + rng.uniform(-0.012, 0.012, size=2)
        xr += target[0] - xr[im]
        yr += target[1] - yr[im]
        inside = (
            xr.min() >= MARGIN
            and yr.min() >= MARGIN
            and xr.max() <= SHEET[0] - MARGIN
            and yr.max() <= SHEET[1] - MARGIN
        )
        tk, sk = _time_law(total, v0, dip)
        if inside and 2.0 <= tk[-1] <= 5.0:
            break
    else:
        raise RuntimeError(f"could not place a {kind} stroke")
    xk = np.interp(sk, s, xr)
    yk = np.interp(sk, s, yr)
    hk = np.interp(sk, s, heading + rot)
    frac = sk / total
    f_a, f_b = rng.uniform(1.5, 3.5, size=2)
    force = f_a + (f_b - f_a) * _smoothstep(frac)
    if gamma_deg == 0:
        psi = np.zeros_like(sk)
    else:
        p_a, p_b = rng.uniform(0.15, 1.2, size=2)
        psi = p_a + (p_b - p_a) * frac
    z = (force - THETA0) / THETA
    alpha, beta = tip.axes(d0, M_SLOPE, gamma)
    step = np.hypot(np.diff(xk), np.diff(yk))
    d = d0 + np.concatenate([[0.0], np.cumsum(K_D * force[:-1] * step)])
    alpha, beta = tip.axes(d, M_SLOPE, gamma)
    width = tip.swept_width(alpha, beta, psi)
    return Plan(
        kind, gamma, d0, tk, xk, yk, z, psi, hk, force, d, width, float(v0)
    )
