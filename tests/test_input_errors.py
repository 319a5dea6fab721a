"""Bad input gives one line that names the file, line, column and value
(issue 17, section 3): never a traceback, never a numpy repr."""

import math

import numpy as np
import pytest

from drawing_drake import cli, tool
from drawing_drake.errors import InputError
from drawing_drake.planning.plan import COLUMNS, Plan, PlanFileError
from drawing_drake.runlog import RunLogError, read_camera_yaml
from drawing_drake.scenario import LoadScenario, Scenario, dump_scenario


def _error(**kwargs) -> str:
    with pytest.raises(InputError) as info:
        LoadScenario(**kwargs)
    message = str(info.value)
    assert "\n" not in message
    return message


def _write(tmp_path, name, content) -> str:
    path = tmp_path / name
    path.write_bytes(
        content if isinstance(content, bytes) else content.encode()
    )
    return str(path)


# --- Empty scenarios ---------------------------------------------------------


@pytest.mark.parametrize("content", ["", "\n\n", "# only a comment\n"])
def test_an_empty_scenario_file_changes_nothing(tmp_path, content):
    path = _write(tmp_path, "empty.yaml", content)
    scenario = LoadScenario(filename=path, scenario_text="{seed: 3}")
    assert dump_scenario(scenario) == dump_scenario(Scenario(seed=3))


@pytest.mark.parametrize("text", ["", "# nothing"])
def test_an_empty_scenario_text_changes_nothing(text):
    scenario = LoadScenario(scenario_text=text)
    assert dump_scenario(scenario) == dump_scenario(Scenario())


def test_a_scenario_that_is_not_a_mapping_is_refused():
    message = _error(scenario_text="[1, 2]")
    assert message.startswith("--scenario-text:1:1: ")
    assert "mapping of Scenario fields" in message


# --- Ranges, checked at load time ---------------------------------------------


@pytest.mark.parametrize(
    "text, field",
    [
        ("{seed: -1}", "seed = -1"),
        ("{seed: 4294967296}", "seed = 4294967296"),
        ("{visualization: {publish_period: 0}}", "publish_period = 0.0"),
        ("{camera: {blur: -1}}", "camera.blur = -1.0"),
        ("{camera: {supersample: 0}}", "camera.supersample = 0"),
        ("{camera: {resolution: [0, 10]}}", "camera.resolution = [0, 10]"),
        ("{world: {K_d: .inf}}", "world.K_d = inf"),
        (
            "{world: {force_sensor: {period: .inf}}}",
            "world.force_sensor.period = inf",
        ),
        (
            "{world: {force_sensor: {bias: [0, 0, .nan, 0, 0, 0]}}}",
            "world.force_sensor.bias",
        ),
        ("{paper: {size: [.nan, 0.1]}}", "paper.size = [nan, 0.1]"),
        (
            "{robot: {initial_position: [0, 0, 0, 0, 0, .inf]}}",
            "robot.initial_position",
        ),
        ("{planning_model: {K_d: -1}}", "planning_model.K_d = -1.0"),
        ("{planning_model: {theta0: .nan}}", "planning_model.theta0 = nan"),
        (
            "{world: {effects: {wear_law: {force_exponent: -1}}}}",
            "world.effects.wear_law.force_exponent = -1.0",
        ),
        (
            "{driver: !Ur5eRtdeDriver {payload_cog: [0, 0, .nan]}}",
            "driver.payload_cog",
        ),
    ],
)
def test_out_of_range_fields_are_refused_at_load_time(text, field):
    message = _error(scenario_text=text)
    assert field in message
    assert message.startswith("--scenario-text:1:")


def test_a_range_error_names_the_file_line_it_was_set_on(tmp_path):
    path = _write(tmp_path, "s.yaml", "tool:\n  m: 5.0\nseed: -7\n")
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}:3:7: seed = -7: ")
    assert "an integer in [0, 4294967296)" in message


# --- YAML syntax and schema errors --------------------------------------------


def test_a_yaml_syntax_error_is_one_line_with_line_and_column(tmp_path):
    path = _write(tmp_path, "bad.yaml", "tool:\n  m: [1, 2\nseed: 1\n")
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}:3:")
    assert "not valid YAML" in message
    assert "at 2:6" in message  # Where the unclosed list opened.


def test_a_yaml_syntax_error_in_the_text_names_the_option():
    message = _error(scenario_text="seed: [1")
    assert message.startswith("--scenario-text:1:9: not valid YAML")


def test_an_unknown_key_is_named_with_its_line(tmp_path):
    path = _write(tmp_path, "typo.yaml", "seed: 1\ntool:\n  m: 5\n  gama: 1\n")
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}:4:3: unknown key 'gama'")
    assert "in tool" in message
    assert "'gamma'" in message  # The valid keys are listed.


def test_an_unknown_key_in_a_nested_list_item():
    text = "world:\n  effects:\n    surface_height:\n      bumps:\n"
    text += "        - {radius: 0.01, hieght: 1e-4}\n"
    message = _error(scenario_text=text)
    assert message.startswith("--scenario-text:5:26: unknown key 'hieght'")
    assert "world.effects.surface_height.bumps[0]" in message


@pytest.mark.parametrize(
    "text, where, said",
    [
        ("tool:\n  m: five\n", ":2:6:", "tool.m = five: must be a number"),
        ("tool:\n  m: 'five'\n", ":2:6:", "tool.m = 'five': must be a number"),
        ("seed: abc\n", ":1:7:", "seed = abc: must be an integer"),
        ("seed: 1.5\n", ":1:7:", "seed = 1.5: must be an integer"),
        ("tool: {m: [1]}\n", ":1:11:", "tool.m = a list: must be a number"),
        ("tool: {m: }\n", ":1:10:", "tool.m = empty (null): must be a"),
        ("tool: 5\n", ":1:7:", "tool = 5: must be a mapping"),
        (
            "driver: !Ur5eRtdeDriver\n  gain: x\n",
            ":2:9:",
            "driver.gain = x: must be a number",
        ),
        (
            "robot:\n  X_WB:\n    translation: [0, a, 0]\n",
            ":3:22:",
            "robot.X_WB.translation[1] = a: must be a number",
        ),
        ("driver: !Foo {}\n", ":1:9:", "valid tags are ['!Ur5eSimDriver'"),
        ("tool:\n  m: 5\n  m: 6\n", ":3:3:", "key 'm' appears twice"),
    ],
)
def test_a_bad_value_names_its_field_line_and_value(
    tmp_path, text, where, said
):
    path = _write(tmp_path, "s.yaml", text)
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}{where} ")
    assert said in message


# --- Input files that are not files, not text ---------------------------------


def test_a_scenario_that_is_a_directory(tmp_path):
    message = _error(filename=tmp_path)
    assert message == f"scenario {tmp_path}: is a directory, not a file."


def test_a_camera_yaml_that_is_a_directory(tmp_path):
    (tmp_path / "camera.yaml").mkdir()
    with pytest.raises(RunLogError) as info:
        read_camera_yaml(tmp_path / "camera.yaml")
    assert "is a directory, not a file" in str(info.value)


def test_a_camera_yaml_with_bad_yaml_is_one_line(tmp_path):
    path = _write(tmp_path, "camera.yaml", "H_paper_from_image: [[1, 0\n")
    with pytest.raises(RunLogError) as info:
        read_camera_yaml(path)
    assert str(info.value).startswith(f"{path}:2:1: not valid YAML")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "content, said",
    [
        (b"\x00\x01\x02seed: 1", "is a binary file, not YAML text"),
        (b"seed: 1 # \xff\xfe\n", "is not UTF-8 text (at byte 10)"),
        (b"seed: \x07\n", ":1:7: not valid YAML: character '\\x07'"),
    ],
)
def test_a_scenario_that_is_not_text_is_one_line(tmp_path, content, said):
    path = _write(tmp_path, "s.yaml", content)
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}")
    assert said in message


# --- The command line ---------------------------------------------------------


@pytest.mark.parametrize(
    "options, said",
    [
        (["--scenario-text", "{seed: -1}"], "seed = -1"),
        (["--scenario-text", "seed: [1"], "--scenario-text:1:9:"),
        (["--scenario-text", "{tool: {gama: 1}}"], "unknown key 'gama'"),
        (["--scenario-text", "{tool: {m: five}}"], "tool.m = five"),
        (["--scenario", "DIR"], "is a directory, not a file"),
        (["--scenario", "BINARY"], "is a binary file"),
    ],
)
def test_the_cli_prints_one_line_and_exits_2(tmp_path, capsys, options, said):
    binary = _write(tmp_path, "binary.yaml", bytes(range(256)))
    directory = tmp_path / "scenarios"
    directory.mkdir()
    options = [
        {"DIR": str(directory), "BINARY": binary}.get(o, o) for o in options
    ]
    argv = ["plan", "--reference", str(tmp_path / "r.csv")]
    argv += ["--out", str(tmp_path / "plan.csv"), *options]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("drawing-drake: error: ")
    assert said in err
    assert "Traceback" not in err


# --- Numbers print as numbers -------------------------------------------------


def test_a_plan_message_has_no_numpy_repr():
    table = {name: np.zeros(3) for name in COLUMNS}
    table["t"] = np.array([0.0, 0.008, 0.016])
    table["z"] = np.array([0.0, math.nan, 0.0])
    with pytest.raises(PlanFileError) as info:
        Plan(**table)
    assert "np.float64" not in str(info.value)
    assert "nan is not finite" in str(info.value)


def test_a_section_message_has_no_numpy_repr():
    with pytest.raises(ValueError) as info:
        tool.ellipse_axes(1e-3, np.array([1.0, 2.0]), np.array([1.2, 0.1]))
    assert "np.float64" not in str(info.value)
    assert "with m = 1.0:" in str(info.value)


def test_an_untagged_union_names_the_type_that_has_the_key(tmp_path):
    # The file's tag does not carry over: an untagged driver is the first
    # type, as yaml_load_typed reads it; the message says which tag to add.
    path = _write(tmp_path, "hw.yaml", "driver: !Ur5eRtdeDriver {gain: 200}\n")
    message = _error(filename=path, scenario_text="driver: {gain: 50}")
    assert message.startswith("--scenario-text:1:10: unknown key 'gain'")
    assert "(Ur5eSimDriver)" in message
    assert "a !Ur5eRtdeDriver has it" in message


@pytest.mark.parametrize(
    "text, field",
    [
        ("{planner: {max_force: .inf}}", "planner.max_force = inf: must be"),
        ("{planner: {min_force: 5.0}}", "planner force bounds [5.0, 4.0]"),
        ("{planner: {max_iterations: 0}}", "planner.max_iterations = 0"),
        ("{planner: {nominal_force: .nan}}", "planner.nominal_force = nan"),
        ("{surface_map: {origin: [0, .inf]}}", "surface_map.origin"),
    ],
)
def test_planner_and_surface_map_ranges(text, field):
    assert field in _error(scenario_text=text)


def test_a_scenario_asking_for_the_removed_scp_is_told_ipm_replaced_it(
    tmp_path,
):
    path = _write(tmp_path, "old.yaml", "planner:\n  solver: scp\n")
    message = _error(filename=path)
    assert message.startswith(f"scenario {path}:2:")
    assert "planner.solver = 'scp': the Gauss-Newton SCP" in message
    assert "was removed" in message and "'ipm', the default" in message
    assert "Valid solvers are ['ipm', 'snopt', 'ipopt']" in message
    # A solver that never was gets the plain list.
    message = _error(scenario_text="planner: {solver: osqp}")
    assert "planner.solver = 'osqp': valid solvers are" in message
    assert "removed" not in message
