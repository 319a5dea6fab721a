"""The world's laws: a float (the contact's per-step path) and an array
give the same values."""

import numpy as np
import pytest

from drawing_drake.world import (
    Bump,
    Saturating,
    Stiffening,
    SurfaceHeight,
    normal_force,
    surface_height,
)

PENETRATIONS = np.array([-2e-4, 0.0, 1e-5, 3e-4, 7.5e-4, 1.6e-3])


@pytest.mark.parametrize(
    "law",
    [None, Stiffening(exponent=1.4), Saturating(max_force=1.0)],
    ids=["linear", "stiffening", "saturating"],
)
@pytest.mark.parametrize("theta0", [0.0, 0.3, -0.5])
def test_normal_force_of_a_float_is_the_array_law(law, theta0):
    array = normal_force(PENETRATIONS, -2000.0, theta0, law)
    floats = [
        normal_force(float(p), -2000.0, theta0, law) for p in PENETRATIONS
    ]
    assert all(type(f) is float for f in floats)
    np.testing.assert_allclose(floats, array, rtol=1e-14, atol=1e-15)
    # The law presses: positive inside the paper (for theta0 >= 0), zero
    # outside, never negative.
    assert array[0] == 0.0 and min(array) >= 0.0
    if theta0 >= 0:
        assert array[-1] > 0.9


def test_surface_height_of_floats_is_the_array_surface():
    surface = SurfaceHeight(
        slope=[0.004, -0.003],
        curvature=0.05,
        bumps=[Bump(center=[0.08, 0.07], radius=0.01, height=2e-4)],
    )
    x = np.array([0.0, 0.05, 0.08, 0.1, 0.2])
    y = np.array([0.0, 0.06, 0.07, 0.075, 0.15])
    array = surface_height(x, y, surface)
    floats = [
        surface_height(float(a), float(b), surface)
        for a, b in zip(x, y, strict=True)
    ]
    np.testing.assert_allclose(floats, array, rtol=1e-14, atol=1e-18)
    assert abs(array[2] - array[3]) > 1e-4  # the bump is there
    assert surface_height(0.05, 0.06, None) == 0.0
