"""Shared fixtures: a fast scenario for station runs."""

import pytest

from drawing_drake.scenario import LoadScenario


@pytest.fixture
def fast_scenario():
    """The default scenario with short approach moves, for quick runs."""
    return LoadScenario(
        scenario_text=(
            "motion: {approach_time: 0.5, touch_down_time: 0.2, "
            "lift_off_time: 0.2}"
        )
    )
