"""A primal-dual interior-point method for the stroke OCP, one banded
Newton step per iteration.

The condensed OCP (``ocp_problem``) has, per sample t, the variables z_t
(mm), psi_t (rad) and d_t (mm); a sum-of-squares cost whose terms touch one
sample (width, force) or two neighbours (z speed, heading rate); the linear
wear d_{t+1} = d_t + K_d L_t F(z_t) as equality rows; and box bounds on z,
psi, z's steps and the heading's steps. Ordered per sample as
(lambda_t, z_t, d_t, psi_t), lambda_t the multiplier of the wear row
that ends at sample t, the Newton system is banded with 4 diagonals each
side, so one LAPACK banded factor-solve (``dgbtrf``, ``dgbtrs``) costs
O(N).

Every iterate keeps the wear rows (to round-off) and stays strictly inside
every bound, so a plan never breaks one. The width law's Hessian is exact
where it is convex and its negative curvature is clipped per sample where
it is not (the model stays convex and each step a descent); the step is
cut to the fraction-to-boundary rule and backtracked on the barrier
function. The barrier parameter falls superlinearly (mu <- mu^1.5) once
each barrier problem is solved, until the duality gap is 1e-10 of the
cost (far inside the planner's 1e-8 relative accuracy) and the last
Newton decrement 1e-13, so that the point is accurate too.
"""

import math
import time

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs

from drawing_drake.planning.ocp_problem import (
    MM,
    PlanningError,
    StrokeProblem,
    time_limit_error,
)

#: Half-bandwidth of the Newton system in the (lambda, z, d, psi) order.
BAND = 4


def width_derivatives(problem, d_mm, psi):
    """W (m) and dW/dd, dW/dpsi, d2W/dd dpsi, d2W/dpsi2 (per mm, rad)."""
    c_alpha, c_beta = problem.width_per_depth
    d = d_mm / MM
    cos, sin = np.cos(psi), np.sin(psi)
    if problem.config.width_model == "swept":
        root = np.sqrt((c_alpha * cos) ** 2 + (c_beta * sin) ** 2)
        k = c_beta**2 - c_alpha**2
        slope = k * sin * cos / root
        curve = k * (cos * cos - sin * sin - sin * cos * slope / root) / root
        return d * root, root / MM, d * slope, slope / MM, d * curve
    return (
        c_alpha * d * cos,
        c_alpha * cos / MM,
        -c_alpha * d * sin,
        -c_alpha * sin / MM,
        -c_alpha * d * cos,
    )


def _clip_2x2(p, q, s):
    """Entries (p, q, s) of symmetric 2x2 blocks with negative
    eigenvalues clipped to zero."""
    mean = 0.5 * (p + s)
    radius = np.sqrt((0.5 * (p - s)) ** 2 + q * q)
    high = np.maximum(mean + radius, 0.0)
    bad = mean - radius < 0
    if not np.any(bad):
        return p, q, s
    # The eigenvector of the high eigenvalue: (q, high - p), or an axis.
    tiny = np.abs(q) <= 1e-300
    vx = np.where(tiny, np.where(p >= s, 1.0, 0.0), q)
    vy = np.where(tiny, np.where(p >= s, 0.0, 1.0), mean + radius - p)
    norm2 = vx * vx + vy * vy
    return (
        np.where(bad, high * vx * vx / norm2, p),
        np.where(bad, high * vx * vy / norm2, q),
        np.where(bad, high * vy * vy / norm2, s),
    )


class _Stroke:
    """The OCP's data in the solver's units and its cost, gradient and
    convexified Hessian at (z mm, psi rad)."""

    def __init__(self, problem: StrokeProblem):
        c, model = problem.config, problem.model
        self.problem = problem
        self.n, self.dt = problem.size, problem.dt
        self.free_psi = problem.psi_max > 0 and problem.fixed_psi is None
        n = self.n
        # F = k_force z + offset (N, z in mm).
        self.k_force = model.theta / MM
        self.offset = model.theta0 - model.theta * problem.z_ref
        self.nominal = problem.nominal_force
        # d = d0 + cumsum(gain F) (mm).
        self.gain = MM * model.K_d * problem.step
        self.d0 = MM * problem.tool.d0
        self.sign = np.ones(n) if problem.sign is None else problem.sign
        self.turn = np.zeros(n - 1) if problem.turn is None else problem.turn
        self.w_force = self.dt / c.force_tolerance**2
        self.w_rate = 1.0 / (self.dt * (MM * c.z_speed_tolerance) ** 2)
        # The z speed term from the height sent before the first sample.
        self.z_before = (
            None if problem.z_before is None else MM * problem.z_before
        )
        self.w_psi = 1.0 / (self.dt * c.psi_rate_tolerance**2)
        self.w_width = self.dt / c.width_tolerance**2
        low, high = problem.z_bounds
        z_step = MM * c.max_z_speed * self.dt
        psi_step = c.max_psi_rate * self.dt
        # Inequality rows, stacked: z, z's steps, psi, the heading's
        # steps (without ``turn``); ``blocks`` their slices.
        lower = [MM * low, np.full(n - 1, -z_step)]
        upper = [MM * high, np.full(n - 1, z_step)]
        if self.free_psi:
            lower += [np.zeros(n), -psi_step - self.turn]
            upper += [np.full(n, problem.psi_max), psi_step - self.turn]
        ends = np.cumsum([0] + [len(v) for v in lower])
        self.blocks = [
            slice(i, j) for i, j in zip(ends[:-1], ends[1:], strict=True)
        ]
        self.lower, self.upper = np.concatenate(lower), np.concatenate(upper)
        # The Newton matrix's constant part, the wear rows: row t ties d_t
        # to d_{t-1} and z_{t-1}; row 0 fixes d_0.
        self.wear_rows = np.zeros((3 * BAND + 1, 4 * n))
        _put(self.wear_rows, 2, 0, 0, np.ones(n))
        _put(self.wear_rows, 0, 2, 1, -np.ones(n - 1))
        _put(self.wear_rows, 0, 1, 1, -self.gain * self.k_force)

    def _before(self, z) -> float:
        """The first step from ``z_before`` (mm), 0 without one."""
        return 0.0 if self.z_before is None else z[0] - self.z_before

    def depth(self, z):
        force = self.k_force * z[:-1] + self.offset[:-1]
        return self.d0 + np.concatenate([[0.0], np.cumsum(self.gain * force)])

    def rows(self, z, psi):
        """The inequality rows' values at (z, psi), stacked."""
        if not self.free_psi:
            return np.concatenate([z, np.diff(z)])
        heading = self.sign[1:] * psi[1:] - self.sign[:-1] * psi[:-1]
        return np.concatenate([z, np.diff(z), psi, heading])

    def pull(self, rows):
        """The rows' transpose applied to ``rows`` (stacked): (z, psi)."""
        z_box, z_step = rows[self.blocks[0]], rows[self.blocks[1]]
        g_z = z_box.copy()
        g_z[:-1] -= z_step
        g_z[1:] += z_step
        if not self.free_psi:
            return g_z, np.zeros(self.n)
        psi_box, heading = rows[self.blocks[2]], rows[self.blocks[3]]
        g_psi = psi_box.copy()
        g_psi[:-1] -= self.sign[:-1] * heading
        g_psi[1:] += self.sign[1:] * heading
        return g_z, g_psi

    def cost(self, z, psi):
        ref = self.problem.reference.width
        width = width_derivatives(self.problem, self.depth(z), psi)[0]
        force = self.k_force * z + self.offset - self.nominal
        heading = (
            self.sign[1:] * psi[1:] - self.sign[:-1] * psi[:-1] + self.turn
        )
        return (
            self.w_width * np.sum((width - ref) ** 2)
            + self.w_force * np.sum(force**2)
            + self.w_rate * np.sum(np.diff(z) ** 2)
            + self.w_rate * self._before(z) ** 2
            + self.w_psi * np.sum(heading**2) * self.free_psi
        )

    def model(self, z, psi):
        """Gradient in (z, psi, d) and the convexified Hessian's entries:
        (g_z, g_psi, g_d, h_zz, h_pp, h_dd, h_dp), the width's part per
        sample and the fixed quadratic terms' diagonals (their neighbour
        couplings are constant: ``w_rate``, ``w_psi``)."""
        problem = self.problem
        d = self.depth(z)
        W, Wd, Wp, Wdp, Wpp = width_derivatives(problem, d, psi)
        r = W - problem.reference.width
        w = 2 * self.w_width
        h_dd, h_dp, h_pp = w * Wd * Wd, w * (Wd * Wp + r * Wdp), w * (Wp * Wp)
        h_pp = h_pp + w * r * Wpp
        g_d, g_psi = w * r * Wd, w * r * Wp
        force = self.k_force * z + self.offset - self.nominal
        dz = np.diff(z)
        g_z = 2 * self.w_force * self.k_force * force
        g_z[:-1] -= 2 * self.w_rate * dz
        g_z[1:] += 2 * self.w_rate * dz
        h_zz = np.full(self.n, 2 * self.w_force * self.k_force**2)
        h_zz[:-1] += 2 * self.w_rate
        h_zz[1:] += 2 * self.w_rate
        if self.z_before is not None:
            g_z[0] += 2 * self.w_rate * self._before(z)
            h_zz[0] += 2 * self.w_rate
        if not self.free_psi:
            return g_z, 0 * z, g_d, h_zz, np.ones(self.n), h_dd, 0 * z
        h_dd, h_dp, h_pp = _clip_2x2(h_dd, h_dp, h_pp)
        heading = (
            self.sign[1:] * psi[1:] - self.sign[:-1] * psi[:-1] + self.turn
        )
        g_psi = g_psi.copy()
        g_psi[:-1] -= 2 * self.w_psi * self.sign[:-1] * heading
        g_psi[1:] += 2 * self.w_psi * self.sign[1:] * heading
        h_pp = h_pp.copy()
        h_pp[:-1] += 2 * self.w_psi
        h_pp[1:] += 2 * self.w_psi
        return g_z, g_psi, g_d, h_zz, h_pp, h_dd, h_dp


def _put(ab, a, b, shift, values):
    """Add ``values`` (length m) at A[4 (t + shift) + a, 4 t + b] and its
    mirror, t < m, in LAPACK's banded storage ``ab`` (diagonal row 2
    BAND; the top BAND rows are the factor's fill-in)."""
    m = len(values)
    k = 4 * shift + a - b
    ab[2 * BAND + k, b : b + 4 * m : 4] += values
    if k:
        i = 4 * shift + a
        ab[2 * BAND - k, i : i + 4 * m : 4] += values


def _newton_system(stroke, parts, sigma, scale):
    """The banded KKT matrix, factored: a function of the barrier
    function's gradient (z, psi) that returns the step (dz, dpsi) with the
    wear rows' step zero. ``sigma`` is the barrier's curvature per
    inequality row, the cost divided by ``scale``. Per sample the unknowns
    are (lambda, z, d, psi): indices 0-3."""
    n = stroke.n
    g_z, g_psi, g_d, h_zz, h_pp, h_dd, h_dp = parts
    ab = stroke.wear_rows.copy()
    blocks = stroke.blocks
    # The diagonals of C' diag(sigma) C, C the inequality rows.
    diag_z = h_zz + sigma[blocks[0]]
    diag_z[:-1] += sigma[blocks[1]]
    diag_z[1:] += sigma[blocks[1]]
    _put(ab, 1, 1, 0, diag_z)
    _put(ab, 1, 1, 1, -2 * stroke.w_rate / scale - sigma[blocks[1]])
    if stroke.free_psi:
        s = stroke.sign
        diag_p = h_pp + sigma[blocks[2]]
        diag_p[:-1] += sigma[blocks[3]]
        diag_p[1:] += sigma[blocks[3]]
        _put(ab, 3, 3, 0, diag_p)
        coupling = (
            -s[:-1] * s[1:] * (2 * stroke.w_psi / scale + sigma[blocks[3]])
        )
        _put(ab, 3, 3, 1, coupling)
    else:
        _put(ab, 3, 3, 0, h_pp)
    _put(ab, 2, 2, 0, h_dd)
    _put(ab, 3, 2, 0, h_dp)
    lu, pivots, info = dgbtrf(ab, BAND, BAND, overwrite_ab=1)
    if info != 0:
        raise PlanningError(
            f"the interior-point solver's Newton system is singular (LAPACK "
            f"dgbtrf info {info}), {n} samples."
        )

    def solve(g_z, g_psi):
        rhs = np.zeros(4 * n)
        rhs[1::4], rhs[2::4], rhs[3::4] = -g_z, -g_d, -g_psi
        step, _ = dgbtrs(lu, BAND, BAND, rhs, pivots, overwrite_b=1)
        return step[1::4], step[3::4] if stroke.free_psi else np.zeros(n)

    return solve


def _interior_point(stroke, z, psi):
    """(z, psi) strictly inside every bound, from a guess that keeps them
    (the heading guess turns at most 0.9 of the allowed rate): psi is
    pulled in from its bounds by a fortieth of a step's turn, z a hundredth
    of the way to the middle of its force bounds."""
    c = stroke.problem.config
    middle = (
        0.5 * (c.min_force + c.max_force) - stroke.offset
    ) / stroke.k_force
    z = z + 0.01 * (middle - z)
    if stroke.free_psi:
        inset = min(
            0.025 * c.max_psi_rate * stroke.dt, 0.1 * stroke.problem.psi_max
        )
        psi = np.clip(psi, inset, stroke.problem.psi_max - inset)
    names = (
        "z (the force bounds)",
        "z's steps (planner.max_z_speed)",
        "psi (its bounds)",
        "the heading's steps (planner.max_psi_rate)",
    )
    value = stroke.rows(z, psi)
    inside = (value > stroke.lower) & (value < stroke.upper)
    for name, block in zip(names, stroke.blocks, strict=False):
        bad = np.flatnonzero(~inside[block])
        if bad.size:
            raise PlanningError(
                f"no start strictly inside the bounds on {name}: sample "
                f"{bad[0]} of {stroke.n} is at or past them in the initial "
                "guess. The bounds leave no room; widen them."
            )
    return z, psi


def solve_banded_ipm(problem: StrokeProblem, z0, psi0, deadline=None):
    """The stroke OCP from (z0 m, psi0 rad); returns (z m, psi,
    iterations, status). ``problem.config.time_limit`` (s) is checked every
    iteration; reaching it raises PlanningError. ``deadline``, a
    ``time.perf_counter()`` instant, ends the solve there instead: the
    iterate then is returned, status "deadline" (strictly within every
    bound, the wear its own: a plan, not yet the optimum)."""
    start = time.perf_counter()
    limit = problem.config.time_limit
    stroke = _Stroke(problem)
    z, psi = _interior_point(
        stroke, MM * np.asarray(z0, float), np.asarray(psi0, float)
    )
    scale = max(stroke.cost(z, psi), 1e-300)
    m = 2 * len(stroke.lower)
    mu = 0.1 / m
    mu_final = 1e-10 / m

    def slacks(z, psi):
        value = stroke.rows(z, psi)
        return value - stroke.lower, stroke.upper - value

    def barrier(z, psi):
        """The barrier function's two parts, (cost / scale, sum log s):
        its value is the first minus mu times the second."""
        low, high = slacks(z, psi)
        if low.min() <= 0 or high.min() <= 0:
            return math.inf, 0.0
        logs = np.sum(np.log(low)) + np.sum(np.log(high))
        return stroke.cost(z, psi) / scale, logs

    def largest_step(value, change, tau):
        """The largest alpha <= 1 keeping value + alpha change >= (1 - tau)
        value (value > 0)."""
        falling = change < 0
        if not np.any(falling):
            return 1.0
        return min(1.0, float(np.min(tau * value[falling] / -change[falling])))

    sl, su = slacks(z, psi)
    yl, yu = mu / sl, mu / su
    here = barrier(z, psi)
    status = "iteration limit"
    max_iterations = 50 * problem.config.max_iterations
    for iteration in range(1, max_iterations + 1):  # noqa: B007
        now = time.perf_counter()
        if deadline is not None and now > deadline:
            status, iteration = "deadline", iteration - 1
            break
        elapsed = now - start
        if limit is not None and elapsed > limit:
            raise time_limit_error(limit, "ipm", iteration - 1, elapsed)
        parts = [p / scale for p in stroke.model(z, psi)]
        solve = _newton_system(stroke, parts, yl / sl + yu / su, scale)
        while True:
            # The barrier terms' gradient, d(-mu log s) / d row, pulled back.
            push_z, push_psi = stroke.pull(mu / su - mu / sl)
            g_z, g_psi = parts[0] + push_z, parts[1] + push_psi
            dz, dpsi = solve(g_z, g_psi)
            # The wear rows' multiplier terms vanish on the step (it keeps
            # them), so the barrier function's slope along it is this.
            # Sums of products, not BLAS dots: OpenBLAS threads a dot
            # over 10,000 entries, which cost 10-20 ms a call on 2 shared
            # cores (10k samples planned in 2 s instead of 0.6 s).
            slope = np.sum(
                g_z * dz + g_psi * dpsi + parts[2] * _depth_step(stroke, dz)
            )
            if -slope > 0.1 * m * mu or mu <= mu_final:
                break
            # This barrier problem is solved: on to the next, on the same
            # matrix (mu only moves the gradient).
            mu = max(mu_final, min(0.2 * mu, mu**1.5))
        if -slope <= 1e-13:
            # The last barrier problem solved to round-off: its point is
            # then accurate too, not only its cost.
            status = "converged"
            break
        dv = stroke.rows(dz, dpsi)
        # The dual step that goes with it (complementarity linearised).
        dyl = mu / sl - yl - yl / sl * dv
        dyu = mu / su - yu + yu / su * dv
        tau = max(0.99, 1 - mu)
        alpha = min(largest_step(sl, dv, tau), largest_step(su, -dv, tau))
        before = here[0] - mu * here[1]
        while alpha > 1e-12:
            trial = barrier(z + alpha * dz, psi + alpha * dpsi)
            if trial[0] - mu * trial[1] <= before + 1e-4 * alpha * slope:
                break
            alpha *= 0.5
        else:
            if m * mu <= 1e-8:
                status = "converged (no descent left)"
                break
            raise PlanningError(
                f"the interior-point solver found no descent at iteration "
                f"{iteration} (mu = {mu:.1e}), {stroke.n} samples; try "
                "planner.solver = snopt."
            )
        z, psi, here = z + alpha * dz, psi + alpha * dpsi, trial
        sl, su = slacks(z, psi)
        alpha_dual = min(largest_step(yl, dyl, tau), largest_step(yu, dyu, tau))
        # Kept within a factor 1e10 of the central path (mu / s).
        yl = np.clip(yl + alpha_dual * dyl, mu / (1e10 * sl), 1e10 * mu / sl)
        yu = np.clip(yu + alpha_dual * dyu, mu / (1e10 * su), 1e10 * mu / su)
    return z / MM, psi, iteration, status


def _depth_step(stroke, dz):
    """d's step for z's (the wear rows kept)."""
    return np.concatenate(
        [[0.0], np.cumsum(stroke.gain * stroke.k_force * dz[:-1])]
    )
