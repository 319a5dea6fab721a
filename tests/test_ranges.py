"""The range tables: they name real fields, cover every number, and accept
just inside and refuse just outside each bound, naming the field's path."""

import copy
import dataclasses as dc
import math
import re
import typing

import numpy as np
import pytest

from drawing_drake import ranges
from drawing_drake.config import WearLawConfig
from drawing_drake.errors import InputError
from drawing_drake.ranges import Range, check_ranges, must_be, plain
from drawing_drake.scenario import LoadScenario, Scenario, Ur5eRtdeDriver
from drawing_drake.world import (
    Bump,
    CameraBias,
    GraphiteSpread,
    Saturating,
    Stiffening,
    SurfaceHeight,
    TipOffset,
    TipRecession,
    TrackingLag,
)

ALL_TABLES = ranges.tables()


def _full_scenarios() -> list[Scenario]:
    """Scenarios with every effect on, a bump, and each driver and force
    law: every table applies to one of them."""
    scenarios = []
    for law, driver in ((Stiffening(), None), (Saturating(), Ur5eRtdeDriver())):
        scenario = Scenario()
        effects = scenario.world.effects
        effects.surface_height = SurfaceHeight(bumps=[Bump(), Bump()])
        effects.force_nonlinearity = law
        effects.wear_law = WearLawConfig()
        effects.tracking_lag = TrackingLag()
        effects.tip_offset = TipOffset()
        effects.camera_bias = CameraBias()
        effects.graphite_spread = GraphiteSpread()
        effects.tip_recession = TipRecession()
        scenario.surface_map.coefficients = [[0.0, 0.0], [0.0]]
        if driver is not None:
            scenario.driver = driver
        scenarios.append(scenario)
    return scenarios


def _rules():
    """(scenario index, path, rule) of every rule, each path once."""
    seen = {}
    for k, scenario in enumerate(_full_scenarios()):
        for path, _, _, rule in ranges.rules_at(scenario):
            seen.setdefault(path, (k, path, rule))
    return list(seen.values())


def _numeric(hint) -> bool:
    if hint in (float, int):
        return True
    return any(_numeric(a) for a in typing.get_args(hint))


def _classes(cls, found):
    """The dataclasses a Scenario holds, through unions and lists."""
    if dc.is_dataclass(cls) and cls not in found:
        found.add(cls)
        for hint in typing.get_type_hints(cls).values():
            _classes(hint, found)
    for arg in typing.get_args(cls):
        _classes(arg, found)
    return found


def test_every_rule_names_a_field_of_its_class():
    for cls, rules in ALL_TABLES.items():
        names = {f.name for f in dc.fields(cls)}
        assert set(rules) <= names, (cls.__name__, set(rules) - names)


def test_every_number_of_every_configuration_class_has_a_rule():
    for cls in _classes(Scenario, set()):
        hints = typing.get_type_hints(cls)
        numeric = {name for name, hint in hints.items() if _numeric(hint)}
        if not numeric:
            continue
        assert cls in ALL_TABLES, f"{cls.__name__} has no range table"
        missing = numeric - set(ALL_TABLES[cls])
        assert not missing, (cls.__name__, missing)


def test_the_full_scenarios_are_valid():
    for scenario in _full_scenarios():
        check_ranges(scenario)


def _step(value, direction, integer):
    if integer:
        return value + (1 if direction > 0 else -1)
    return float(np.nextafter(value, direction * math.inf))


def _scalar_cases(rule: Range):
    """(values just inside, values just outside) one number of ``rule``."""
    inside, outside = [], [math.nan, math.inf, -math.inf]
    for bound, is_open, up in (
        (rule.gt, True, 1),
        (rule.ge, False, 1),
        (rule.lt, True, -1),
        (rule.le, False, -1),
    ):
        if bound is None:
            continue
        if is_open:
            inside.append(_step(bound, up, rule.integer))
            outside.append(bound)
        else:
            inside.append(bound)
            outside.append(_step(bound, -up, rule.integer))
    if not inside:
        inside = [0.0, -1e300, 1e300]
    if rule.integer:
        inside = [int(v) for v in inside]
        outside.append(inside[0] + 0.5)
    return inside, outside


def _cases(rule: Range):
    """(values inside, (value outside, path suffix, printed value))."""
    if rule.choices:
        return list(rule.choices), [("nonsense", "", "'nonsense'")]
    inside, bad = _scalar_cases(rule)
    optional = [None] if rule.optional else []
    if rule.each:
        good = [[[inside[0], inside[-1]], [inside[0]]], []]
        outside = [([[inside[0], v]], "[0][1]", plain(v)) for v in bad]
        return good, outside
    if rule.length is not None:
        n = rule.length
        good = [[v] * n for v in inside]
        wrong = [[inside[0]] * (n - 1), [inside[0]] * (n + 1)]
        wrong += [[inside[0]] * (n - 1) + [v] for v in bad]
        if not rule.optional:
            wrong.append(None)
        return good + optional, [(v, "", plain(v)) for v in wrong]
    wrong = bad if rule.optional else [*bad, None]
    return inside + optional, [(v, "", plain(v)) for v in wrong]


def _set(scenario, path, value):
    for where, owner, name, _ in ranges.rules_at(scenario):
        if where == path:
            setattr(owner, name, value)
            return
    raise KeyError(path)


@pytest.mark.parametrize(
    "index, path, rule", _rules(), ids=[p for _, p, _ in _rules()]
)
def test_each_rule_accepts_inside_and_refuses_outside(index, path, rule):
    base = _full_scenarios()[index]
    inside, outside = _cases(rule)
    for value in inside:
        scenario = copy.deepcopy(base)
        _set(scenario, path, value)
        check_ranges(scenario)
    for value, suffix, printed in outside:
        scenario = copy.deepcopy(base)
        _set(scenario, path, value)
        with pytest.raises(InputError) as info:
            check_ranges(scenario)
        expected = f"{path}{suffix} = {printed}: must be {must_be(rule)}"
        assert str(info.value).startswith(expected), (value, str(info.value))


@pytest.mark.parametrize(
    "rule, text",
    [
        (Range(gt=0, unit="s"), "> 0 s"),
        (Range(ge=0.5, le=4), "in [0.5, 4]"),
        (Range(gt=-5e-3, lt=5e-3, unit="m"), "in (-0.005, 0.005) m"),
        (Range(unit="N"), "finite (N)"),
        (Range(integer=True, ge=8, le=4096), "an integer in [8, 4096]"),
        (Range(integer=True), "an integer"),
        (
            Range(length=3, unit="m", note="[x, y, z]"),
            "3 finite numbers (m); [x, y, z]",
        ),
        (Range(length=6, gt=0, unit="N m/rad"), "6 numbers > 0 N m/rad"),
        (Range(optional=True), "null or finite"),
        (Range(choices=("a", "b")), "one of ['a', 'b']"),
    ],
)
def test_must_be_says_the_range(rule, text):
    assert must_be(rule) == text


def test_values_print_as_plain_numbers():
    assert plain(np.float64(0.5)) == "0.5"
    assert plain([np.float64(1.0), np.int64(2), math.nan]) == "[1.0, 2, nan]"
    assert plain(np.array([0.25, math.inf])) == "[0.25, inf]"
    assert plain("auto") == "'auto'"


def test_a_nested_field_is_named_by_its_full_path():
    scenario = Scenario()
    scenario.world.effects.surface_height = SurfaceHeight(
        bumps=[Bump(), Bump(radius=np.float64(-0.01))]
    )
    with pytest.raises(InputError) as info:
        check_ranges(scenario.world, "world")
    assert str(info.value) == (
        "world.effects.surface_height.bumps[1].radius = -0.01: must be > 0 m."
    )


@pytest.mark.parametrize(
    "text, where",
    [
        (
            "world:\n  effects:\n    surface_height:\n      bumps:\n"
            "        - {radius: 0.01}\n        - {radius: -1}\n",
            ":6:20: world.effects.surface_height.bumps[1].radius = -1.0: ",
        ),
        (
            "surface_map: {coefficients: [[0, .nan]]}\n",
            ":1:34: surface_map.coefficients[0][1] = nan: must be finite",
        ),
        (
            "world: {effects: {force_nonlinearity: !Saturating "
            "{max_force: 0}}}\n",
            ":1:63: world.effects.force_nonlinearity.max_force = 0.0: ",
        ),
    ],
)
def test_load_scenario_locates_a_nested_range_error(text, where):
    with pytest.raises(InputError) as info:
        LoadScenario(scenario_text=text)
    assert str(info.value).startswith("--scenario-text" + where)


def _tool_gamma(gamma):
    return f"{{tool: {{m: 5.45, gamma: {gamma!r}}}}}"


@pytest.mark.parametrize(
    "text, message",
    [
        (_tool_gamma(math.atan(5.45)), "tool.gamma = 1.3893"),
        (
            "{deposition: {extent: [0, 0, 0, 0.1]}}",
            "deposition.extent = [0.0, 0.0, 0.0, 0.1]: needs x_max > x_min",
        ),
        (
            "{camera: {position: [0, 0, 1], look_at: [0, 0, 1]}}",
            "camera.look_at = [0.0, 0.0, 1.0]: must be a point other",
        ),
        ("{driver: !Ur5eRtdeDriver {robot_ip: ' '}}", "driver.robot_ip is"),
    ],
)
def test_the_checks_across_fields_stay(text, message):
    with pytest.raises(InputError, match=re.escape(message)):
        LoadScenario(scenario_text=text)


def test_gamma_just_under_atan_m_is_a_tool():
    gamma = float(np.nextafter(math.atan(5.45), 0))
    LoadScenario(scenario_text=_tool_gamma(gamma))
