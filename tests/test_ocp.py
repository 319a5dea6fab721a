"""The stroke planner against independent computations."""

import dataclasses as dc
import json
import logging
import math

import numpy as np
import pytest

from drawing_drake import tool
from drawing_drake.cli import main
from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.planning.ocp_problem import PlannerConfig, PlanningError
from drawing_drake.stroke import (
    ReferenceStroke,
    line_stroke,
    paper_stroke,
    write_reference,
)

MODEL = PlanningModelConfig()
TILTED = ToolConfig()


@pytest.fixture(scope="module")
def paper_plan():
    return plan_stroke(paper_stroke(), TILTED, MODEL)


def test_plan_is_consistent_with_its_own_model(paper_plan):
    plan = paper_plan.plan
    dt = plan.dt
    # States from the plan's inputs (the single integrator)...
    for state, rate in [
        ("x", "vx"),
        ("y", "vy"),
        ("z", "vz"),
        ("psi", "omega_psi"),
    ]:
        integrated = getattr(plan, state)[0] + np.concatenate(
            [[0.0], np.cumsum(getattr(plan, rate)[:-1] * dt)]
        )
        assert integrated == pytest.approx(
            getattr(plan, state), rel=1e-9, abs=1e-12
        )
    # ...then force, wear and width, step by step with tool.py.
    force = tool.contact_force(plan.z, 0.0, MODEL.theta, MODEL.theta0)
    assert force == pytest.approx(plan.force, rel=1e-9)
    d = [TILTED.d0]
    for k in range(len(plan) - 1):
        step = math.hypot(plan.x[k + 1] - plan.x[k], plan.y[k + 1] - plan.y[k])
        d.append(tool.wear_step(d[-1], force[k], step, MODEL.K_d))
    assert np.array(d) == pytest.approx(plan.d, rel=1e-9)
    alpha, beta = tool.ellipse_axes(plan.d, TILTED.m, TILTED.gamma)
    width = tool.deposition_width(alpha, beta, plan.psi)
    assert width == pytest.approx(plan.width, rel=1e-9)


def test_gamma50_tracks_width_and_path(paper_plan):
    plan, reference = paper_plan.plan, paper_stroke()
    worn_in = slice(50, None)  # After 0.4 s.
    error = plan.width[worn_in] - reference.width[worn_in]
    assert np.sqrt(np.mean(error**2)) < 0.05e-3
    assert np.max(np.hypot(plan.x - reference.x, plan.y - reference.y)) < 0.1e-3
    # |psi| stays on the max() law's cos branch; force within its bounds;
    # the pencil's heading turns no faster than allowed, corner included.
    switch = tool.max_law_switch_angle(TILTED.m, TILTED.gamma)
    assert np.all(np.abs(plan.psi) <= switch + 1e-9)
    assert plan.force.min() >= 0.3 - 1e-9 and plan.force.max() <= 4.0 + 1e-9
    heading_rate = np.abs(np.diff(plan.headings())) / plan.dt
    assert heading_rate.max() <= 2.0 + 1e-6


#: N = 50: small enough for IPOPT's quasi-Newton to finish in seconds.
SMALL = paper_stroke(leg=0.005)


@pytest.fixture(scope="module")
def small_ipm():
    return plan_stroke(SMALL, TILTED, MODEL)


def _no_ipm(*args, **kwargs):
    raise AssertionError("the IPM ran: SNOPT and IPOPT must plan alone")


@pytest.mark.parametrize(
    "solver, status",
    [
        ("snopt", "SNOPT info 1 (optimality"),
        # 7-16 s on 2 shared cores.
        pytest.param("ipopt", "IPOPT status 0 (", marks=pytest.mark.slow),
    ],
)
def test_nlp_solvers_reach_the_ipms_optimum_from_the_guess(
    small_ipm, monkeypatch, solver, status
):
    from drawing_drake.planning import ocp

    monkeypatch.setattr(ocp, "solve_banded_ipm", _no_ipm)
    result = plan_stroke(
        SMALL, TILTED, MODEL, config=PlannerConfig(solver=solver)
    )
    # The same optimum by a second method. Both stop at a relative
    # optimality of ~1e-6 (SNOPT) and 1e-7 (IPOPT), whose cost differs from
    # the IPM's by ~1e-8 relative (scripts/bench_nlp.py): 1e-6 holds it.
    assert result.stats["cost"] == pytest.approx(
        small_ipm.stats["cost"], rel=1e-6
    )
    assert result.plan.width == pytest.approx(small_ipm.plan.width, abs=2e-6)
    assert result.stats["solver"] == solver
    assert result.stats["status"].startswith(status)
    # Their own count: a quasi-Newton method takes far more iterations
    # than the IPM's Newton steps, and fewer than its limits.
    assert small_ipm.stats["iterations"] < result.stats["iterations"] < 5000
    assert result.stats["solve_time_s"] > 0


@pytest.mark.parametrize("solver", ["ipm", "snopt", "ipopt"])
def test_a_time_limit_too_short_raises_naming_it(solver):
    config = PlannerConfig(solver=solver, time_limit=1e-3)
    pattern = (
        rf"planner.time_limit = 0.001 s reached after \d+ iterations of "
        f"{solver} "
    )
    with pytest.raises(PlanningError, match=pattern):
        plan_stroke(paper_stroke(leg=0.01), TILTED, MODEL, config=config)


def test_ipopt_keeps_the_bounds_exactly():
    # A nominal force above max_force pulls the force onto its bound, so
    # the z bound is active; IPOPT's default bound relaxation would step
    # past it by ~1e-8 relative.
    from drawing_drake.planning.nlp import solve_nlp
    from drawing_drake.planning.ocp import assemble_plan

    config = PlannerConfig(max_force=1.2, nominal_force=3.0)
    problem = _branched_problem(
        SMALL, config=dc.replace(config, solver="ipopt")
    )
    z0, psi0 = _guess(problem)
    solution = solve_nlp(problem, z0, psi0, "ipopt")
    lower, upper = problem.z_bounds
    # The returned z (m) is the program's z (mm) over MM: the division
    # rounds by at most half an ulp of z, ~1e-19 m here.
    rounding = np.spacing(np.abs(lower))
    assert np.all(solution.z >= lower - rounding)
    assert np.all(solution.z <= upper + rounding)
    assert np.min(solution.z - lower) < 1e-9  # The bound is active.
    assert np.all((solution.psi >= 0) & (solution.psi <= problem.psi_max))
    # The plan's d starts at d0 and only grows (wear); its force, z
    # through the linear force map, is within max_force to its rounding.
    plan = assemble_plan(problem, solution.z, solution.psi)
    assert plan.d[0] == TILTED.d0
    assert np.all(np.diff(plan.d) >= 0)
    assert plan.force.max() <= 1.2 * (1 + 1e-14)


def test_a_point_past_a_bound_by_one_ulp_is_refused():
    from drawing_drake.planning.nlp import bound_violations
    from drawing_drake.planning.program import MM, build_linear_part

    problem = _branched_problem(SMALL)
    program = build_linear_part(problem)
    z0, psi0 = _guess(problem)

    def point(z_mm):
        x = np.zeros(program.prog.num_vars())
        x[program.z_index] = z_mm
        x[program.d_index] = MM * problem.depth(z_mm / MM)
        x[program.psi_index] = psi0
        return x

    assert bound_violations(program, point(MM * z0)) == []
    on_bound = MM * problem.z_bounds[0]
    assert bound_violations(program, point(on_bound)) == []
    [message] = bound_violations(
        program, point(np.nextafter(on_bound, -np.inf))
    )
    assert message.startswith("bound on z_mm broken by")

    # A round tip, psi fixed: the OCP is linear least squares in z when no
    # bound is active. Build and solve its normal equations independently.
    round_tip = ToolConfig(gamma=0.0, d0=1.8e-3)
    c_alpha = 2.0 / round_tip.m  # Diameter per unit depth at gamma = 0.
    base = line_stroke(length=0.02, width=c_alpha * 1.8e-3)
    width = c_alpha * 1.8e-3 + np.zeros(len(base))  # The sharpened tip.
    reference = ReferenceStroke(base.t, base.x, base.y, width)
    # Wear makes the line a little wider than wanted: plan the closest.
    config = PlannerConfig(on_unreachable="warn")
    result = plan_stroke(reference, round_tip, MODEL, config=config)
    n, dt = len(reference), reference.dt
    theta, K_d = MODEL.theta, MODEL.K_d
    step = np.hypot(np.diff(reference.x), np.diff(reference.y))
    # d = d0 + K_d cumsum(theta z L): rows of d in z.
    D = np.zeros((n, n))
    for t in range(1, n):
        D[t, :t] = K_d * theta * step[:t]
    rows, rhs = [], []
    w = math.sqrt(dt)
    rows.append(w * c_alpha * D / config.width_tolerance)
    rhs.append(w * (width - c_alpha * round_tip.d0) / config.width_tolerance)
    rows.append(w * theta * np.eye(n) / config.force_tolerance)
    rhs.append(w * np.full(n, config.nominal_force) / config.force_tolerance)
    difference = np.diff(np.eye(n), axis=0)
    rows.append(w * difference / dt / config.z_speed_tolerance)
    rhs.append(np.zeros(n - 1))
    z, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    force = theta * z
    assert force.min() > 0.3 and force.max() < 4.0  # No bound active.
    assert result.plan.z == pytest.approx(z, rel=1e-6, abs=1e-10)
    assert np.all(result.plan.psi == 0.0)


def test_gamma0_draws_one_width_only():
    round_tip = ToolConfig(gamma=0.0)
    result = plan_stroke(
        paper_stroke(),
        round_tip,
        MODEL,
        config=PlannerConfig(on_unreachable="warn"),
    )
    plan = result.plan
    assert np.all(plan.psi == 0.0)  # psi does not matter for a round tip.
    # The width only grows with wear: it cannot go 1.0 mm then 0.7 mm.
    assert np.all(np.diff(plan.width) >= -1e-12)
    first, second = plan.width[:250], plan.width[250:]
    assert np.max(np.abs(first - 1.0e-3)) > 0.2e-3
    assert np.min(second) >= np.max(first) - 1e-12
    assert result.stats["unreachable"]


def test_an_unreachable_reference_is_warned_about_by_each_plan(caplog):
    reference = line_stroke(length=0.01, width=0.3e-3)  # Under d0's width.
    config = PlannerConfig(on_unreachable="warn")
    with caplog.at_level(logging.DEBUG, logger="drawing_drake.planning.ocp"):
        for _ in range(2):
            plan_stroke(reference, ToolConfig(gamma=0.0), MODEL, config=config)
        quiet = plan_stroke(
            reference,
            ToolConfig(gamma=0.0),
            MODEL,
            config=config,
            log_unreachable=False,
        )
    said = [r for r in caplog.records if "unreachable" in r.getMessage()]
    # No state outside the call: each plan says it, unless told not to.
    assert [r.levelno for r in said] == [logging.WARNING, logging.WARNING]
    assert quiet.stats["unreachable"]


def test_warm_start_from_the_last_plan(paper_plan):
    again = plan_stroke(
        paper_stroke(), TILTED, MODEL, warm_start=paper_plan.plan
    )
    assert again.stats["cost"] <= paper_plan.stats["cost"] * (1 + 1e-9)
    assert again.stats["iterations"] <= paper_plan.stats["iterations"]


def test_unreachable_widths_get_numbers():
    blunt = ToolConfig(d0=0.5e-3)
    with pytest.raises(PlanningError) as info:
        plan_stroke(paper_stroke(), blunt, MODEL)
    message = str(info.value)
    assert "1.000 mm (sample 0, t = 0.000 s) needs d >= 1.668 mm" in message
    assert "gamma = 50.0 deg; d0 = 0.500 mm" in message
    wide = ToolConfig(d0=4.0e-3)
    with pytest.raises(PlanningError, match="narrower than"):
        plan_stroke(paper_stroke(), wide, MODEL)


def test_bad_bounds_are_named():
    with pytest.raises(InputError, match="infeasible"):
        plan_stroke(
            paper_stroke(),
            TILTED,
            MODEL,
            config=PlannerConfig(min_force=5.0, max_force=4.0),
        )
    # A config built in code is held to the scenario's ranges too.
    for fields, message in (
        ({"max_iterations": 0}, "planner.max_iterations = 0: must be an int"),
        ({"time_limit": -1.0}, r"planner.time_limit = -1.0: must be null or"),
        ({"solver": "scp"}, "planner.solver = 'scp': the Gauss-Newton SCP"),
    ):
        with pytest.raises(InputError, match=message):
            plan_stroke(SMALL, TILTED, MODEL, config=PlannerConfig(**fields))


def _plan_command(tmp_path, *extra):
    """``plan`` on a short paper stroke with --out and --stats in
    ``tmp_path``; returns (exit code, reference, plan path, stats path)."""
    reference = write_reference(paper_stroke(leg=0.01), tmp_path / "ref.csv")
    out, stats = tmp_path / "plan.csv", tmp_path / "stats.json"
    command = ["plan", "--reference", str(reference), "--out", str(out)]
    code = main(command + ["--stats", str(stats), *extra])
    return code, reference, out, stats


def test_plan_command_writes_plan_and_stats(tmp_path, capsys):
    code, reference, out, stats = _plan_command(tmp_path)
    assert code == 0
    data = json.loads(stats.read_text())
    for key in (
        "solver",
        "status",
        "success",
        "cost",
        "iterations",
        "build_time_s",
        "solve_time_s",
        "N",
        "model",
        "weights",
    ):
        assert key in data
    assert set(data["model"]) >= {
        "m",
        "gamma",
        "d0",
        "theta",
        "theta0",
        "K_d",
        "dt",
        "surface_map",
    }
    assert data["N"] == 100


@pytest.mark.parametrize(
    "content, extra, message",
    [
        ("t,x,y\n0,0,0\n", [], "missing column(s) ['width']"),
        (None, ["--scenario-text", "tool: {d0: 0.0005}"], "unreachable"),
        (
            None,
            ["--scenario-text", "planner: {min_force: 5.0, max_force: 1.0}"],
            "infeasible",
        ),
    ],
)
def test_plan_bad_input_exits_2_and_writes_nothing(
    tmp_path, capsys, content, extra, message
):
    reference = tmp_path / "ref.csv"
    if content is None:
        write_reference(paper_stroke(leg=0.01), reference)
    else:
        reference.write_text(content)
    out = tmp_path / "plan.csv"
    assert (
        main(["plan", "--reference", str(reference), "--out", str(out), *extra])
        == 2
    )
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("solver", ["ipm", "snopt"])
def test_plan_time_limit_is_one_line_exit_2_and_no_file(
    tmp_path, capsys, solver
):
    code, reference, out, stats = _plan_command(
        tmp_path, "--solver", solver, "--time-limit", "0.001"
    )
    assert code == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(
        "drawing-drake: error: planner.time_limit = 0.001 s reached after "
    )
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert not out.exists() and not stats.exists()
    assert list(tmp_path.iterdir()) == [reference]


def test_paper_plan_is_executable_through_the_corner(paper_plan):
    # The pencil's heading turns through the corner (psi's mirror and the
    # ellipse's half-turn symmetry): the UR5e follows within its limits.
    from drawing_drake.planning.motion import (
        arm_layout,
        plan_to_joint_trajectory,
    )
    from drawing_drake.scenario import Scenario

    trajectory = plan_to_joint_trajectory(
        paper_plan.plan, arm_layout(Scenario())
    )
    speed = np.abs(np.diff(trajectory.q, axis=0)) / trajectory.dt
    assert speed.max() < 0.9 * math.pi


def _branched_problem(reference, tool_config=TILTED, config=None):
    from drawing_drake.planning.heading import choose_heading_branches
    from drawing_drake.planning.ocp_problem import (
        initial_guess,
        make_problem,
    )
    from drawing_drake.planning.surface_map import SurfaceMap

    problem = make_problem(
        reference, tool_config, MODEL, SurfaceMap(), config or PlannerConfig()
    )
    return choose_heading_branches(problem, initial_guess(problem)[1])[0]


def _guess(problem):
    """The planner's guess, psi on the problem's chosen branches."""
    from drawing_drake.planning.heading import choose_heading_branches
    from drawing_drake.planning.ocp_problem import initial_guess

    z0, psi0 = initial_guess(dc.replace(problem, sign=None, turn=None))
    return z0, choose_heading_branches(
        dc.replace(problem, sign=None, turn=None), psi0
    )[1]


@pytest.mark.parametrize("gamma", [0.0, TILTED.gamma])
def test_the_programs_costs_are_banded(gamma):
    # Memory linear in N: no cost term spans more than two neighbouring
    # samples' variables, so the Hessian holds O(N) numbers (a dense
    # (N, N) matrix took 5.6 GB at 10k samples).
    from drawing_drake.planning.program import build_linear_part

    tool_config = ToolConfig(gamma=gamma)
    for dt in (0.008, 0.004):
        problem = _branched_problem(paper_stroke(dt=dt), tool_config)
        prog = build_linear_part(problem).prog
        sizes = [b.variables().size for b in prog.quadratic_costs()]
        assert max(sizes) <= 2
        assert sum(s * s for s in sizes) <= 12 * problem.size
        for binding in prog.linear_equality_constraints():
            A = binding.evaluator().get_sparse_A()
            assert A.nnz <= 3 * A.shape[0]


@pytest.mark.parametrize("gamma", [0.0, TILTED.gamma])
def test_the_programs_fixed_costs_are_the_objectives_terms(gamma):
    # The program's per-step terms summed against StrokeProblem.cost, an
    # independent evaluation of the objective, at an arbitrary point.
    from drawing_drake.planning.program import MM, build_linear_part

    problem = _branched_problem(paper_stroke(), ToolConfig(gamma=gamma))
    program = build_linear_part(problem)
    rng = np.random.default_rng(3)
    lower, upper = problem.z_bounds
    z = lower + (upper - lower) * rng.random(problem.size)
    psi = problem.psi_max * rng.random(problem.size)
    d = problem.depth(z)
    x = np.zeros(program.prog.num_vars())
    x[program.z_index] = MM * z
    x[program.d_index] = MM * d
    if program.psi is not None:
        x[program.psi_index] = psi
    else:
        psi = np.zeros(problem.size)
    total = program.prog.EvalBindings(program.prog.quadratic_costs(), x)
    expected = problem.cost(z, psi)
    if program.psi is not None:
        width = problem.width(d, psi) - problem.reference.width
        c = problem.config
        expected -= problem.dt * np.sum((width / c.width_tolerance) ** 2)
    assert float(np.sum(total)) == pytest.approx(expected, rel=1e-10)


def test_predicted_depth_steps_like_wear_step():
    from drawing_drake.planning.nominal import predict_tip_depth

    rng = np.random.default_rng(5)
    x, y = np.cumsum(rng.random((2, 400)) * 1e-4, axis=1)
    force = rng.random(400) * 4 - 0.5
    d = [2e-4]
    for k in range(399):
        step = math.hypot(x[k + 1] - x[k], y[k + 1] - y[k])
        d.append(tool.wear_step(d[-1], max(force[k], 0.0), step, 3e-4))
    assert np.array_equal(predict_tip_depth(x, y, force, 2e-4, 3e-4), d)


def test_a_reference_beyond_the_sample_limit_is_refused(monkeypatch):
    from drawing_drake.planning import ocp_problem

    monkeypatch.setattr(ocp_problem, "MAX_SAMPLES", 400)
    with pytest.raises(PlanningError, match="501 samples.*at most 400.*split"):
        plan_stroke(paper_stroke(), TILTED, MODEL)


@pytest.mark.parametrize(
    "width_model, gamma",
    [("paper", TILTED.gamma), ("swept", TILTED.gamma), ("paper", 0.0)],
)
def test_the_interior_point_method_reaches_snopts_optimum(width_model, gamma):
    # Two methods on one problem: the banded interior-point method (the
    # default) on the problem's arrays, and SNOPT on the MathematicalProgram
    # with symbolic width costs. The IPM stops at a duality gap of 1e-10
    # of the cost: it is never higher than SNOPT's by more (measured: 4e-11
    # higher with the swept law, 3e-12 lower with the paper's).
    tool_config = ToolConfig(gamma=gamma)
    plans = {
        solver: plan_stroke(
            SMALL,
            tool_config,
            MODEL,
            config=PlannerConfig(
                solver=solver, width_model=width_model, on_unreachable="warn"
            ),
        )
        for solver in ("ipm", "snopt")
    }
    ipm, snopt = plans["ipm"].stats, plans["snopt"].stats
    assert ipm["status"] == "converged"
    assert snopt["status"].startswith("SNOPT info 1 (")
    assert ipm["cost"] <= snopt["cost"] * (1 + 1e-10)
    assert ipm["cost"] == pytest.approx(snopt["cost"], rel=2e-8)
    assert plans["ipm"].plan.width == pytest.approx(
        plans["snopt"].plan.width, abs=2e-6
    )


def test_the_interior_point_method_keeps_every_bound_strictly():
    # A nominal force above max_force pulls the force onto its bound: the
    # interior-point iterates never reach it, so the plan keeps it
    # strictly, within the 1e-8 relative accuracy of the optimum.
    config = PlannerConfig(nominal_force=6.0, max_force=2.0)
    plan = plan_stroke(SMALL, TILTED, MODEL, config=config).plan
    assert plan.force.max() < 2.0
    assert plan.force.max() > 2.0 - 1e-6  # Active: pressed to the limit.
    assert plan.force.min() > config.min_force
    assert np.max(np.abs(plan.vz)) < config.max_z_speed
    heading_rate = np.abs(np.diff(plan.headings())) / plan.dt
    assert heading_rate.max() < config.max_psi_rate


def test_the_slew_limit_is_the_per_sample_recursion():
    from drawing_drake.planning.heading import _slew_limited

    rng = np.random.default_rng(11)
    for trial in range(60):
        q = np.cumsum(rng.normal(size=200) * (0.1, 1.0, 5.0)[trial % 3])
        if trial % 4 == 0:
            q = np.repeat(rng.normal(size=8) * 5, 25)  # Steps, flat runs.
        step = (0.05, 0.5, 2.0)[trial % 3]
        expected = q.copy()
        for t in range(1, len(q)):
            expected[t] = min(
                max(q[t], expected[t - 1] - step), expected[t - 1] + step
            )
        assert np.allclose(_slew_limited(q, step), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("width_model", ["swept", "paper"])
def test_an_equal_width_corner_turns_the_short_way(width_model):
    # 0.95 mm on both legs of a right angle: |psi| ~ 40 deg either side, so
    # the pencil turns 10 deg through the corner (psi's mirror), not 80
    # through psi = 90 deg, where the swept ellipse draws 0.70 mm.
    reference = paper_stroke(widths=(0.95e-3, 0.95e-3), leg=0.015)
    config = PlannerConfig(width_model=width_model)
    plan = plan_stroke(reference, TILTED, MODEL, config=config).plan
    corner = int(np.argmin(np.hypot(reference.x - 0.065, reference.y - 0.10)))
    far = np.abs(np.arange(len(reference)) - corner) > 20
    far[:20] = False  # The tip wears in.
    error = plan.width[far] - reference.width[far]
    assert np.sqrt(np.mean(error**2)) < 5e-6
    turned = np.ptp(plan.headings()[corner - 40 : corner + 40])
    assert turned < math.radians(30)


def test_the_sign_search_is_the_full_viterbi_recursion():
    from drawing_drake.planning.heading import _viterbi_signs

    rng = np.random.default_rng(5)
    for trial in range(40):
        n = int(rng.integers(2, 300))
        cost = rng.random((2, 2, n - 1)) ** 4
        if trial % 2:
            cost[0, 0] = cost[1, 1] = 1e-3 * rng.random(n - 1)  # Long runs.
        total = np.zeros(2)
        for t in range(n - 1):
            total = np.min(total[:, None] + cost[:, :, t], axis=0)
        sign = _viterbi_signs(cost)
        found = cost[sign[:-1], sign[1:], np.arange(n - 1)].sum()
        assert found == pytest.approx(total.min(), rel=1e-12, abs=1e-15)
