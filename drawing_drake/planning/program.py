"""The condensed stroke OCP as a MathematicalProgram for SNOPT and IPOPT
(``nlp.py``): its variables, the linear constraints and the convex costs.

Variables are z (mm), d (mm) and psi (rad), scaled so the solvers see
numbers near 1; ``MM`` converts.
"""

import dataclasses as dc

import numpy as np
import scipy.sparse as sparse
from pydrake.solvers import MathematicalProgram

from drawing_drake.planning.ocp_problem import MM, StrokeProblem


@dc.dataclass
class OcpProgram:
    prog: MathematicalProgram
    z: np.ndarray  # z (mm)
    psi: np.ndarray | None  # psi (rad), None when fixed at 0
    d: np.ndarray  # d (mm)

    def indices(self, variables) -> np.ndarray:
        """Positions of ``variables`` in the program's vector."""
        return np.asarray(self.prog.FindDecisionVariableIndices(variables))

    def __post_init__(self):
        # Reading and writing solutions by index, not variable by variable
        # (GetSolution on 100k variables costs a quarter of a second).
        self.z_index = self.indices(self.z)
        self.d_index = self.indices(self.d)
        self.psi_index = None if self.psi is None else self.indices(self.psi)


def difference(n: int) -> sparse.csc_matrix:
    """(n - 1, n) forward difference."""
    return sparse.diags(
        [-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n)
    ).tocsc()


def add_quadratic_terms(prog, Q, b, c, variables) -> list:
    """Convex terms 0.5 v'Q[t]v + b[t]'v + c[t], v = variables[t : t + k].

    Q is (m, k, k), b (m, k), c (m,): one small binding per term, so the
    costs hold O(m) numbers and the solver sees a banded Hessian, where one
    (n, n) matrix would cost n^2 memory (75 GB at 100k samples).
    """
    k = Q.shape[1]
    return [
        prog.AddQuadraticCost(
            Q[t], b[t], float(c[t]), variables[t : t + k], is_convex=True
        )
        for t in range(len(Q))
    ]


def build_linear_part(problem: StrokeProblem) -> OcpProgram:
    """Variables, linear constraints and the fixed quadratic costs."""
    c = problem.config
    n, dt = problem.size, problem.dt
    theta, theta0, K_d = (
        problem.model.theta,
        problem.model.theta0,
        problem.model.K_d,
    )
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(n, "z_mm")
    d = prog.NewContinuousVariables(n, "d_mm")
    psi = None
    if problem.psi_max > 0:
        psi = prog.NewContinuousVariables(n, "psi")
        if problem.fixed_psi is None:
            prog.AddBoundingBoxConstraint(0.0, problem.psi_max, psi)
        else:
            fixed = problem.fixed_psi
            prog.AddBoundingBoxConstraint(fixed, fixed, psi)
    lower, upper = problem.z_bounds
    prog.AddBoundingBoxConstraint(MM * lower, MM * upper, z)
    d0 = MM * problem.tool.d0
    prog.AddBoundingBoxConstraint(d0, d0, d[0])
    # Wear, in mm: d[t+1] - d[t] - K_d L theta z[t] = K_d L (theta0 - theta
    # z_ref) mm.
    gain = K_d * problem.step
    D = difference(n)
    wear_z = sparse.diags(-gain * theta, 0, shape=(n - 1, n)).tocsc()
    rhs = MM * gain * (theta0 - theta * problem.z_ref[:-1])
    prog.AddLinearEqualityConstraint(
        sparse.hstack([wear_z, D]).tocsc(), rhs, np.concatenate([z, d])
    )
    # Rates.
    limit = MM * c.max_z_speed * dt
    prog.AddLinearConstraint(
        D, -limit * np.ones(n - 1), limit * np.ones(n - 1), z
    )
    # Fixed costs on z: force pull and z speed, integrated over time, as
    # dt sum (k_force z + offset)^2 + dt k_rate^2 |D z|^2: one small term
    # per step, so the problem's Hessian is banded, never an (n, n) array.
    k_force = theta / MM / c.force_tolerance
    offset = (
        theta0 - theta * problem.z_ref - problem.nominal_force
    ) / c.force_tolerance
    k_rate = 1.0 / (MM * dt * c.z_speed_tolerance)
    first = np.zeros(n - 1)
    first[-1] = 1.0  # The last step's term also carries z[n - 1]'s pull.
    Q = np.zeros((n - 1, 2, 2))
    Q[:, 0, 0] = k_force**2 + k_rate**2
    Q[:, 1, 1] = first * k_force**2 + k_rate**2
    Q[:, 0, 1] = Q[:, 1, 0] = -(k_rate**2)
    b = np.stack([k_force * offset[:-1], first * k_force * offset[-1]], 1)
    c0 = offset[:-1] ** 2 + first * offset[-1] ** 2
    add_quadratic_terms(prog, 2 * dt * Q, 2 * dt * b, dt * c0, z)
    if problem.z_before is not None:
        # dt k_rate^2 (z[0] - z_before)^2, the step from the height sent.
        before = MM * problem.z_before
        prog.AddQuadraticCost(
            [[2 * dt * k_rate**2]],
            [-2 * dt * k_rate**2 * before],
            dt * k_rate**2 * before**2,
            z[:1],
            is_convex=True,
        )
    if psi is not None and problem.fixed_psi is None:
        limit = c.max_psi_rate * dt
        sign = np.ones(n) if problem.sign is None else problem.sign
        turn = np.zeros(n - 1) if problem.turn is None else problem.turn
        # Heading steps: sign[t+1] psi[t+1] - sign[t] psi[t] + turn[t].
        S = sparse.diags(
            [-sign[:-1], sign[1:]], [0, 1], shape=(n - 1, n)
        ).tocsc()
        prog.AddLinearConstraint(S, -limit - turn, limit - turn, psi)
        # dt k_psi^2 |S psi + turn|^2, one term per step.
        k_psi = 1.0 / (dt * c.psi_rate_tolerance)
        a = np.stack([-sign[:-1], sign[1:]], axis=1)
        add_quadratic_terms(
            prog,
            2 * dt * k_psi**2 * a[:, :, None] * a[:, None, :],
            2 * dt * k_psi**2 * turn[:, None] * a,
            dt * k_psi**2 * turn**2,
            psi,
        )
    elif psi is None:
        # gamma = 0: W = c_alpha d, linear, so its cost is quadratic too.
        c_alpha = problem.width_per_depth[0]
        k = c_alpha / MM / c.width_tolerance
        target = problem.reference.width / c.width_tolerance
        add_quadratic_terms(
            prog,
            np.full((n, 1, 1), 2 * dt * k**2),
            (-2 * dt * k * target)[:, None],
            dt * target**2,
            d,
        )
    return OcpProgram(prog, z, psi, d)
