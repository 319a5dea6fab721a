"""The camera's correction rules (drawing/correct.py): which samples it
trusts, its step limit and the wear rate's re-fit."""

import math

import numpy as np
import pytest

from drawing_drake.drawing.correct import (
    END_WIDTHS,
    REFIT_MIN_WORK,
    Correction,
    WearFit,
    corner_span,
    corners,
    depth_from_widths,
    limited,
    trusted_samples,
)
from drawing_drake.stroke import ReferenceStroke
from tests.helpers import SCENARIOS

W = 1.0e-3  # m
STEP = 0.2e-3  # m of arc per sample


def vee(interior_deg: float, leg: float = 15e-3) -> ReferenceStroke:
    """A V: down one leg, up the other, ``interior_deg`` apart, its
    corner at the origin; samples every ``STEP`` along each leg."""
    half = math.radians(interior_deg) / 2
    s = np.arange(0.0, leg + STEP / 2, STEP)
    a = np.column_stack([-np.sin(half) * s[::-1], np.cos(half) * s[::-1]])
    b = np.column_stack([np.sin(half) * s[1:], np.cos(half) * s[1:]])
    xy = np.vstack([a, b]) + [0.05, 0.05]
    n = len(xy)
    return ReferenceStroke(
        t=np.arange(n) * 0.008, x=xy[:, 0], y=xy[:, 1], width=np.full(n, W)
    )


def arc_of(reference) -> np.ndarray:
    return np.concatenate(
        [[0.0], np.cumsum(np.hypot(np.diff(reference.x), np.diff(reference.y)))]
    )


def test_a_right_angle_keeps_the_end_span_and_an_acute_one_grows():
    # Closed form: the legs' bands part at w / 2 cot(theta / 2), and one
    # width more is left out; never less than END_WIDTHS widths.
    assert corner_span(math.pi / 2, W) == pytest.approx(END_WIDTHS * W)
    theta = math.radians(40)
    expected = 0.5 * W / math.tan(theta / 2) + W
    assert expected > END_WIDTHS * W
    assert corner_span(theta, W) == pytest.approx(expected)
    assert corner_span(0.0, W) == math.inf


@pytest.mark.parametrize("interior", [40.0, 90.0, 140.0])
def test_a_corner_is_found_with_its_interior_angle(interior):
    reference = vee(interior)
    (found,) = corners(reference, W)
    at, angle = found
    assert at == pytest.approx(15e-3, abs=STEP)
    assert math.degrees(angle) == pytest.approx(interior, abs=0.5)


def test_a_straight_line_and_a_wide_circle_have_no_corner():
    s = np.arange(0, 0.02, STEP)
    line = ReferenceStroke(
        t=s, x=0.05 + s, y=np.full_like(s, 0.05), width=np.full_like(s, W)
    )
    a = np.arange(0, 2 * math.pi, STEP / 12e-3)
    circle = ReferenceStroke(
        t=a,
        x=0.05 + 12e-3 * np.cos(a),
        y=0.05 + 12e-3 * np.sin(a),
        width=np.full_like(a, W),
    )
    assert corners(line, W) == [] and corners(circle, W) == []
    assert trusted_samples(circle).sum() > 0.8 * len(a)


def test_an_acute_corner_leaves_out_more_than_the_end_span():
    reference = vee(40.0)
    distance = np.abs(arc_of(reference) - 15e-3)
    trusted = trusted_samples(reference)
    span = corner_span(math.radians(40), W)
    # Nothing trusted within the span, everything trusted beyond it (and
    # the end spans), so samples between 1.5 and ~2.4 widths are out.
    assert not trusted[distance < span - STEP].any()
    ends = END_WIDTHS * W
    arc = arc_of(reference)
    middle = (distance > span + STEP) & (arc > ends + STEP)
    middle &= arc < arc[-1] - ends - STEP
    assert trusted[middle].all()
    assert not trusted[
        (distance > END_WIDTHS * W) & (distance < span - STEP)
    ].any()


class _Plan:
    def __init__(self, d, psi):
        self.d, self.psi = d, psi


def test_widths_spoiled_near_an_acute_corner_do_not_move_the_offset():
    # Widths drawn by a tip 40 um deeper than planned, read wrong (the
    # other leg's graphite) out to 2.2 widths of the corner: the offset is
    # still the 40 um; with the 1.5-width span alone it would not be.
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.tool import ellipse_axes, swept_width

    scenario = LoadScenario(filename=SCENARIOS / "paper_gamma50.yaml")
    reference = vee(40.0)
    n = len(reference)
    plan = _Plan(d=np.full(n, 1.9e-3), psi=np.full(n, 0.6))
    alpha, beta = ellipse_axes(plan.d + 40e-6, 5.45, scenario.tool.gamma)
    widths = swept_width(alpha, beta, plan.psi)
    near = np.abs(arc_of(reference) - 15e-3) < 2.2 * W
    widths[near] *= 1.6
    found = depth_from_widths(widths, plan, reference, scenario)
    assert found.offset == pytest.approx(40e-6, rel=1e-9)
    # The samples it used: every one at least the span (2.37 widths) from
    # the corner and 1.5 widths from the ends, none of the spoiled ones,
    # and fewer than the 1.5-width rule alone would take.
    arc = arc_of(reference)
    distance = np.abs(arc - 15e-3)
    beyond = (distance > 2.4 * W) & (arc >= 1.5 * W)
    beyond &= arc <= arc[-1] - 1.5 * W
    old = (distance >= 1.5 * W) & (arc >= 1.5 * W) & (arc <= arc[-1] - 1.5 * W)
    assert beyond.sum() <= found.samples <= beyond.sum() + 2
    assert found.samples < old.sum() - 6


def test_a_step_limit_clips_the_applied_correction():
    correction = Correction(offset=300e-6, samples=40, applied=300e-6)
    assert limited(correction, None).applied == 300e-6
    assert limited(correction, 50e-6).applied == pytest.approx(50e-6)
    assert limited(correction, 50e-6).offset == 300e-6
    back = Correction(offset=-80e-6, samples=40, applied=-80e-6)
    assert limited(back, 50e-6).applied == pytest.approx(-50e-6)


def test_the_wear_rate_is_refitted_from_corrected_depths():
    # The world wears at 1.3 x the model's K_d; the camera's depths carry a
    # constant 30 um offset (the width law's). Paths of 8 mN m of work:
    # the first correction sets the base, the fit needs 10 mN m after it,
    # and then recovers the world's rate exactly.
    model, world = 0.6e-3, 0.78e-3
    fit = WearFit(K_d=model)
    depth = 1.8e-3
    corrected = []
    for _ in range(4):
        depth += world * 8e-3
        corrected.append(depth + 30e-6)
    fit.path(8e-3, corrected[0])
    assert fit.K_d == model  # A base, no change yet.
    fit.path(8e-3, corrected[1])
    assert 8e-3 < REFIT_MIN_WORK and fit.K_d == model
    fit.path(8e-3, corrected[2])
    assert fit.K_d == pytest.approx(world, rel=1e-9)
    # An uncorrected path's work joins the next corrected span.
    fit.path(8e-3, None)
    fit.path(8e-3, corrected[3] + world * 8e-3)
    assert fit.K_d == pytest.approx(world, rel=1e-9)
    # A sharpening: the drop in depth is not read as negative wear.
    fit.sharpened()
    fit.path(8e-3, 1.8e-3 + 30e-6)
    assert fit.K_d == pytest.approx(world, rel=1e-9)
    # A fit is kept within REFIT_FACTOR of the model's.
    wild = WearFit(K_d=model)
    wild.path(8e-3, 1.8e-3)
    wild.path(20e-3, 1.8e-3 + 1e-3)
    assert wild.K_d == pytest.approx(4 * model)
