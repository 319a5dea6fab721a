"""The tool-tip model against hand calculations, on all four scalar types."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from drawing_drake import tool

M = 5.45
GAMMA50 = math.radians(50.0)


def hand_axes(d, m, gamma):
    """The paper's section, written out independently of tool.py."""
    a = math.tan(gamma)
    return (
        2 * m * math.sqrt(1 + a**2) * d / (m**2 - a**2),
        2 * d / math.sqrt(m**2 - a**2),
    )


def test_axes_gamma0_is_a_circle_of_diameter_2d_over_m():
    alpha, beta = tool.ellipse_axes(0.2725e-3, M, 0.0)
    # 2 * 0.2725 mm / 5.45 = 0.1 mm, the paper's initial tip.
    assert alpha == pytest.approx(0.1e-3, rel=1e-12)
    assert beta == pytest.approx(0.1e-3, rel=1e-12)


def test_axes_gamma50_by_hand():
    # a = tan 50 deg = 1.19175359; m^2 - a^2 = 29.7025 - 1.42027662
    # = 28.28222338; alpha = 2 * 5.45 * 1.55572383 * d / 28.28222338
    # = 0.599578 d; beta = 2 d / 5.31810337 = 0.376074 d.
    alpha, beta = tool.ellipse_axes(1.0e-3, M, GAMMA50)
    assert alpha == pytest.approx(0.599578e-3, rel=1e-6)
    assert beta == pytest.approx(0.376074e-3, rel=1e-6)


def test_paper_parameters_are_inconsistent_as_documented():
    # gamma = 0: a 0.1 mm tip needs d = 0.2725 mm, not the paper's 0.1 mm.
    assert tool.depth_for_axes(0.1e-3, M, 0.0) == pytest.approx(0.2725e-3)
    # gamma = 50 deg: a 1.0 mm line needs d >= 1.668 mm (alpha is the most
    # the max() law can give).
    assert tool.depth_for_axes(1.0e-3, M, GAMMA50) == pytest.approx(
        1.66785e-3, rel=1e-4
    )


def test_depth_for_axes_inverts_ellipse_axes():
    for gamma in (0.0, 0.3, GAMMA50, 1.2):
        d = tool.depth_for_axes(0.8e-3, M, gamma)
        assert tool.ellipse_axes(d, M, gamma)[0] == pytest.approx(0.8e-3)


@pytest.mark.parametrize(
    "psi, paper, swept",
    [
        (0.0, 1.0, 1.0),
        (math.pi / 2, 0.6, 0.6),
        # psi = 30 deg: max(cos 30, 0.6 sin 30) = 0.8660254;
        # sqrt(0.75 + 0.36 * 0.25) = sqrt(0.84) = 0.9165151.
        (math.radians(30), 0.8660254, 0.9165151),
        # psi = 60 deg: max(0.5, 0.6 * 0.8660254 = 0.5196152);
        # sqrt(0.25 + 0.36 * 0.75) = sqrt(0.52) = 0.7211103.
        (math.radians(60), 0.5196152, 0.7211103),
    ],
)
def test_widths_by_hand(psi, paper, swept):
    assert tool.deposition_width(1.0, 0.6, psi) == pytest.approx(paper, 1e-7)
    assert tool.swept_width(1.0, 0.6, psi) == pytest.approx(swept, 1e-7)


def test_max_law_under_reads_swept_width_by_at_most_sqrt2():
    psi = np.linspace(0, math.pi / 2, 100001)
    for beta in (1.0, 0.6, 0.2):
        ratio = tool.swept_width(1.0, beta, psi) / tool.deposition_width(
            1.0, beta, psi
        )
        assert np.all(ratio >= 1 - 1e-12)
        assert ratio.max() <= math.sqrt(2) + 1e-12
    # Round tip: the ratio reaches sqrt(2) at 45 deg.
    assert tool.swept_width(1.0, 1.0, math.pi / 4) / tool.deposition_width(
        1.0, 1.0, math.pi / 4
    ) == pytest.approx(math.sqrt(2))


def test_contact_force_and_wear_step_by_hand():
    # 0.75 mm in at theta = -2000 N/m and theta0 = 0.1 N: 1.6 N.
    assert tool.contact_force(-0.75e-3, 0.0, -2000.0, 0.1) == pytest.approx(1.6)
    # 1.8 mm + 1e-3 / N * 1.5 N * 0.2 mm = 1.8003 mm.
    assert tool.wear_step(1.8e-3, 1.5, 0.2e-3, 1e-3) == pytest.approx(1.8003e-3)


def test_wear_law_variants_by_hand():
    d, F, s, K = 1e-3, 2.0, 1e-3, 1e-3
    # n = 2, F_ref = 1 N: K F_ref (F/F_ref)^2 s = 1e-3 * 4 * 1e-3 = 4e-6.
    assert tool.wear_step(d, F, s, K, force_exponent=2.0) == pytest.approx(
        d + 4e-6
    )
    # F_ref = F: any exponent gives the paper's law.
    assert tool.wear_step(
        d, F, s, K, force_exponent=3.0, reference_force=2.0
    ) == pytest.approx(d + K * F * s)
    # c_v = 10 s/m at 0.05 m/s: 1.5x the paper's wear.
    assert tool.wear_step(
        d, F, s, K, speed=0.05, speed_coefficient=10.0
    ) == pytest.approx(d + 1.5 * K * F * s)
    # Sub-linear exponent at zero force: no wear, no NaN.
    assert tool.wear_step(d, 0.0, s, K, force_exponent=0.5) == d


def test_major_axis_heading_is_perpendicular_to_minor_axis():
    assert tool.major_axis_heading(0.0, 0.0) == pytest.approx(math.pi / 2)
    assert tool.major_axis_heading(1.0, 0.25) == pytest.approx(
        1.25 + math.pi / 2
    )


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: tool.ellipse_axes(-1e-3, M, 0.0), "d = -0.001"),
        (lambda: tool.ellipse_axes(1e-3, M, -0.1), "gamma"),
        (lambda: tool.ellipse_axes(1e-3, M, 1.6), "< 1.5708 rad"),
        (lambda: tool.ellipse_axes(1e-3, 0.0, 0.0), "m = 0.0"),
        (lambda: tool.ellipse_axes(1e-3, 1.0, math.radians(46)), "atan(m)"),
        (lambda: tool.wear_step(1e-3, -1.0, 1e-3, 1e-3), "force = -1.0"),
        (lambda: tool.wear_step(1e-3, 1.0, -1e-3, 1e-3), "distance"),
        (lambda: tool.wear_step(1e-3, 1.0, 1e-3, -1.0), "K_d"),
        (lambda: tool.wear_step(1e-3, 1, 1, 1, force_exponent=0), "exponent"),
        (lambda: tool.ellipse_axes(np.array([1e-3, -2e-3]), M, 0.0), "-0.002"),
    ],
)
def test_bad_arguments_are_named(call, message):
    with pytest.raises(ValueError, match="out of range|no ellipse") as info:
        call()
    assert message in str(info.value)


def test_section_error_gives_the_valid_limit():
    with pytest.raises(ValueError, match=r"atan\(m\) = 45.000 deg"):
        tool.ellipse_axes(1e-3, 1.0, math.radians(46))


def test_numpy_arrays_match_scalars():
    d = np.array([0.5e-3, 1.0e-3, 2.0e-3])
    psi = np.array([0.0, 0.4, 1.2])
    alpha, beta = tool.ellipse_axes(d, M, GAMMA50)
    for k in range(3):
        a, b = hand_axes(d[k], M, GAMMA50)
        assert alpha[k] == pytest.approx(a)
        assert tool.deposition_width(alpha, beta, psi)[k] == pytest.approx(
            max(a * math.cos(psi[k]), b * math.sin(psi[k]))
        )


def test_autodiff_values_and_derivatives():
    d = AutoDiffXd(1.0e-3, np.array([1.0, 0.0]))
    psi = AutoDiffXd(0.3, np.array([0.0, 1.0]))
    alpha, beta = tool.ellipse_axes(d, M, GAMMA50)
    a, b = hand_axes(1.0e-3, M, GAMMA50)
    assert alpha.value() == pytest.approx(a)
    # Axes are linear in d: d alpha / d d = alpha / d.
    assert alpha.derivatives()[0] == pytest.approx(a / 1.0e-3)
    width = tool.deposition_width(alpha, beta, psi)
    # At psi = 0.3 the cos branch wins: dW/dpsi = -alpha sin psi.
    assert width.value() == pytest.approx(a * math.cos(0.3))
    assert width.derivatives()[1] == pytest.approx(-a * math.sin(0.3))
    swept = tool.swept_width(alpha, beta, psi)
    # d/dpsi sqrt(A c^2 + B s^2) = (B - A) sin psi cos psi / W.
    value = math.sqrt(a**2 * math.cos(0.3) ** 2 + b**2 * math.sin(0.3) ** 2)
    assert swept.derivatives()[1] == pytest.approx(
        (b**2 - a**2) * math.sin(0.3) * math.cos(0.3) / value
    )
    force = tool.contact_force(AutoDiffXd(-1e-3, [1.0]), 0.0, -2000.0, 0.0)
    assert force.derivatives()[0] == pytest.approx(-2000.0)
    new_d = tool.wear_step(d, 1.5, 2e-4, 1e-3, force_exponent=2.0)
    assert new_d.value() == pytest.approx(1e-3 + 1e-3 * 2.25 * 2e-4)
    assert new_d.derivatives()[0] == pytest.approx(1.0)


def test_autodiff_arrays():
    d = np.array([AutoDiffXd(1e-3, [1.0]), AutoDiffXd(2e-3, [1.0])])
    psi = np.array([AutoDiffXd(0.2, [0.0]), AutoDiffXd(1.4, [0.0])])
    alpha, beta = tool.ellipse_axes(d, M, GAMMA50)
    width = tool.deposition_width(alpha, beta, psi)
    expected = tool.deposition_width(
        *tool.ellipse_axes(np.array([1e-3, 2e-3]), M, GAMMA50),
        np.array([0.2, 1.4]),
    )
    assert [w.value() for w in width] == pytest.approx(list(expected))


def test_symbolic_expressions_evaluate_to_the_float_model():
    d_var, psi_var, z_var = Variable("d"), Variable("psi"), Variable("z")
    alpha, beta = tool.ellipse_axes(Expression(d_var), M, GAMMA50)
    width = tool.deposition_width(alpha, beta, Expression(psi_var))
    swept = tool.swept_width(alpha, beta, Expression(psi_var))
    force = tool.contact_force(Expression(z_var), 0.0, -2000.0, 0.1)
    wear = tool.wear_step(Expression(d_var), force, 2e-4, 1e-3)
    assert isinstance(width, Expression)
    for d, psi, z in [(1e-3, 0.2, -1e-3), (2e-3, 1.3, -0.5e-3)]:
        env = {d_var: d, psi_var: psi, z_var: z}
        a, b = hand_axes(d, M, GAMMA50)
        assert width.Evaluate(env) == pytest.approx(
            max(a * math.cos(psi), b * math.sin(psi))
        )
        assert swept.Evaluate(env) == pytest.approx(
            math.hypot(a * math.cos(psi), b * math.sin(psi))
        )
        assert wear.Evaluate(env) == pytest.approx(
            d + 1e-3 * (-2000.0 * z + 0.1) * 2e-4
        )


def test_symbolic_arrays():
    v = [Variable("a"), Variable("b")]
    alpha = np.array([Expression(v[0]), Expression(v[1])])
    with np.errstate(invalid="ignore"):  # numpy's object loop, see tool.py
        beta = 0.5 * alpha
    width = tool.deposition_width(alpha, beta, np.array([0.1, 1.5]))
    env = {v[0]: 1.0, v[1]: 2.0}
    assert width[0].Evaluate(env) == pytest.approx(math.cos(0.1))
    assert width[1].Evaluate(env) == pytest.approx(
        max(2 * math.cos(1.5), 1.0 * math.sin(1.5))
    )


# --- The swept ellipse, cut by a line ---------------------------------------


def _raster_crossing(p0, p1, alpha, beta, heading, point, normal):
    """Ends of the line's crossing through the raster ``Deposition`` lays."""
    from drawing_drake.canvas import CoverageCanvas

    resolution = 1e-6
    canvas = CoverageCanvas([0.0, 0.0, 0.006, 0.006], resolution)
    canvas.deposit_capsule(p0, p1, alpha, beta, heading)
    s = np.arange(-3e-3, 3e-3, 0.1 * resolution)
    x, y = np.asarray(point)[:, None] + s * np.asarray(normal)[:, None]
    coverage = canvas.to_array()
    rows = ((0.006 - y) / resolution).astype(int)
    cols = (x / resolution).astype(int)
    inside = (rows >= 0) & (rows < 6000) & (cols >= 0) & (cols < 6000)
    covered = np.zeros(len(s), bool)
    covered[inside] = coverage[rows[inside], cols[inside]] > 0.5
    if not covered.any():
        return math.nan, math.nan
    return s[covered].min(), s[covered].max()


@pytest.mark.parametrize(
    "p1, heading, point, normal",
    [
        ((3.8e-3, 3.3e-3), 0.7, (3.4e-3, 3.1e-3), (-0.6, 0.8)),  # oblique
        ((3.4e-3, 3.0e-3), 0.0, (3.2e-3, 3.0e-3), (0.0, 1.0)),  # across
        ((3.4e-3, 3.0e-3), 1.2, (3.0e-3, 3.1e-3), (1.0, 0.0)),  # along
        ((3.0e-3, 3.0e-3), 2.0, (3.1e-3, 3.0e-3), (0.6, 0.8)),  # no move
        ((3.4e-3, 3.0e-3), 0.3, (5.5e-3, 3.0e-3), (0.0, 1.0)),  # misses
    ],
)
def test_swept_section_matches_the_deposited_raster(p1, heading, point, normal):
    p0, alpha, beta = (3.0e-3, 3.0e-3), 1.4e-3, 0.8e-3
    low, high = tool.swept_section(p0, p1, alpha, beta, heading, point, normal)
    want = _raster_crossing(p0, p1, alpha, beta, heading, point, normal)
    if math.isnan(want[0]):
        assert math.isnan(low) and math.isnan(high)
    else:
        # The raster's pixel is 1 um.
        assert [low, high] == pytest.approx(want, abs=1.5e-6)


def test_swept_section_broadcasts():
    p0 = np.zeros((4, 2))
    p1 = np.column_stack([np.linspace(0, 1e-3, 4), np.zeros(4)])
    low, high = tool.swept_section(
        p0, p1, 1e-3, 1e-3, 0.0, [[5e-4, 0.0]], [[0.0, 1.0]]
    )
    assert low.shape == high.shape == (4,)
    # The line x = 0.5 mm: the still disc grazes it; a move to x = 1/3 mm
    # cuts it by its end disc; moves past it by their band.
    chord = math.sqrt(0.5**2 - (0.5 - 1 / 3) ** 2) * 1e-3
    assert high == pytest.approx([0.0, chord, 0.5e-3, 0.5e-3], abs=1e-9)
    assert low == pytest.approx(-high, abs=1e-9)
