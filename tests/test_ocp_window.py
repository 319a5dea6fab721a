"""A window of a stroke being drawn: plan_stroke's nominal_force, hold_psi
and z_before, against the whole-stroke plan and against SNOPT."""

import dataclasses as dc

import numpy as np
import pytest

from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.planning.ocp_problem import PlannerConfig, make_problem
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import ReferenceStroke, paper_stroke

MODEL = PlanningModelConfig()
TILTED = ToolConfig()
CONFIG = PlannerConfig(on_unreachable="warn")


@pytest.fixture(scope="module")
def paper():
    reference = paper_stroke()
    return reference, plan_stroke(reference, TILTED, MODEL, config=CONFIG).plan


def _tail(reference, plan, s):
    """The reference and the plan from sample s on, as a warm start."""
    window = ReferenceStroke(
        reference.t[s:], reference.x[s:], reference.y[s:], reference.width[s:]
    )
    warm = plan_from_states(
        window.t, window.x, window.y, plan.z[s:], plan.psi[s:],
        plan.force[s:], plan.d[s:], plan.width[s:],
    )  # fmt: skip
    return window, warm


@pytest.mark.parametrize("s", [50, 300])
def test_the_rest_of_a_stroke_replanned_from_its_state_is_the_plans_tail(
    paper, s
):
    # Bellman: the tail of an optimal plan is optimal for the tail problem
    # from the same state, the tip at the plan's d and the height before it
    # the plan's. psi held at the plan's, z alone is planned.
    reference, plan = paper
    window, warm = _tail(reference, plan, s)
    tool_config = dc.replace(TILTED, d0=float(plan.d[s]))
    result = plan_stroke(
        window, tool_config, MODEL, config=CONFIG, warm_start=warm,
        hold_psi=True, z_before=float(plan.z[s - 1]),
    ).plan  # fmt: skip
    np.testing.assert_allclose(result.force, plan.force[s:], atol=1e-6)
    np.testing.assert_array_equal(np.abs(result.psi), np.abs(plan.psi[s:]))
    # Without the height before it, the first sample is free of the z
    # speed term that held it: it moves, and a re-plan sends it next.
    loose = plan_stroke(
        window, tool_config, MODEL, config=CONFIG, warm_start=warm,
        hold_psi=True,
    ).plan  # fmt: skip
    assert abs(loose.force[0] - plan.force[s]) > 0.02


def test_a_window_with_every_option_reaches_snopts_optimum(paper):
    # The banded IPM and SNOPT on the MathematicalProgram, the same window:
    # a nominal force per sample, psi held, the height before it given,
    # on a surface tilted under it.
    reference, plan = paper
    s, e = 200, 260
    window = ReferenceStroke(
        reference.t[s:e], reference.x[s:e], reference.y[s:e],
        reference.width[s:e],
    )  # fmt: skip
    warm = plan_from_states(
        window.t, window.x, window.y, plan.z[s:e], plan.psi[s:e],
        plan.force[s:e], plan.d[s:e], plan.width[s:e],
    )  # fmt: skip
    surface = SurfaceMap(coefficients=[[1e-4], [2e-3]], origin=[0.1, 0.1])
    stats = {
        solver: plan_stroke(
            window,
            dc.replace(TILTED, d0=float(plan.d[s])),
            MODEL,
            surface=surface,
            config=dc.replace(CONFIG, solver=solver, force_tolerance=0.1),
            warm_start=warm,
            nominal_force=plan.force[s:e] + 0.05,
            hold_psi=True,
            z_before=float(plan.z[s - 1]) - 2e-5,
        ).stats
        for solver in ("ipm", "snopt")
    }
    assert stats["ipm"]["status"] == "converged"
    assert stats["snopt"]["status"].startswith("SNOPT info 1 (")
    assert stats["ipm"]["cost"] == pytest.approx(
        stats["snopt"]["cost"], rel=1e-8
    )


def test_the_cost_pulls_each_sample_to_its_own_nominal_force():
    reference = paper_stroke(leg=0.005)
    nominal = np.linspace(0.5, 2.5, len(reference))
    problem = make_problem(
        reference, TILTED, MODEL, SurfaceMap(), CONFIG, nominal
    )
    z = np.full(len(reference), -0.6e-3)
    psi = np.full(len(reference), 0.4)
    base = make_problem(reference, TILTED, MODEL, SurfaceMap(), CONFIG)
    force = problem.force(z)
    by_hand = reference.dt * np.sum(
        ((force - nominal) ** 2 - (force - CONFIG.nominal_force) ** 2)
        / CONFIG.force_tolerance**2
    )
    assert problem.cost(z, psi) - base.cost(z, psi) == pytest.approx(
        by_hand, rel=1e-12
    )


def test_bad_window_options_are_named():
    reference = paper_stroke(leg=0.005)
    with pytest.raises(InputError, match="nominal_force: .3,. values"):
        plan_stroke(reference, TILTED, MODEL, nominal_force=[1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="hold_psi: .*give one"):
        plan_stroke(reference, TILTED, MODEL, hold_psi=True)


def test_a_deadline_returns_the_ipms_iterate_within_the_bounds(paper):
    # A window pulled to planner.min_force: the IPM needs 10 or more
    # iterations to reach the bound. A re-plan out of time sends the
    # iterate it has, strictly inside every bound.
    import time

    reference, plan = paper
    window, warm = _tail(reference, plan, 31)
    window = ReferenceStroke(
        window.t[:10], window.x[:10], window.y[:10], window.width[:10]
    )
    tool_config = dc.replace(TILTED, d0=float(plan.d[31]))
    config = dc.replace(CONFIG, force_tolerance=0.03, max_iterations=1)
    common = dict(
        config=config, warm_start=warm, hold_psi=True,
        nominal_force=np.full(10, CONFIG.min_force),
        z_before=float(plan.z[30]),
    )  # fmt: skip
    converged = plan_stroke(window, tool_config, MODEL, **common)
    assert converged.stats["status"] == "converged"
    assert converged.stats["iterations"] >= 10
    # z's speed bound takes it there from the 1.5 N before.
    assert converged.plan.force[-1] < CONFIG.min_force + 0.05
    late = plan_stroke(
        window, tool_config, MODEL, deadline=time.perf_counter(), **common
    )
    assert late.stats["status"] == "deadline"
    assert late.stats["iterations"] == 0
    problem = make_problem(window, tool_config, MODEL, SurfaceMap(), config)
    lower, upper = problem.z_bounds
    assert np.all((late.plan.z > lower) & (late.plan.z < upper))
    assert np.all(late.plan.force > CONFIG.min_force)
    assert np.all(late.plan.force < CONFIG.max_force)
    # A deadline not reached changes nothing.
    early = plan_stroke(
        window, tool_config, MODEL, deadline=time.perf_counter() + 60, **common
    )
    np.testing.assert_array_equal(early.plan.z, converged.plan.z)
