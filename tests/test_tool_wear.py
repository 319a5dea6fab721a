"""ToolWear alone, Drake style: ports, one update by hand, independence."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drawing_drake.config import ToolConfig, WearLawConfig
from drawing_drake.errors import InputError
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.systems import ToolWear

TOOL = ToolConfig(m=5.45, gamma=math.radians(50.0), d0=1.8e-3)


def make(**kwargs):
    dut = ToolWear(TOOL, 1e-3, 0.008, **kwargs)
    context = dut.CreateDefaultContext()
    return dut, context


def fix(dut, context, force, position, psi=0.0):
    dut.GetInputPort("contact_force").FixValue(context, [force])
    dut.GetInputPort("tip_position").FixValue(context, position)
    dut.GetInputPort("psi").FixValue(context, [psi])


def step(dut, context):
    """Apply one periodic update to ``context``."""
    update = dut.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)


def test_ports():
    dut, _ = make()
    inputs = {
        dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
        for i in range(dut.num_input_ports())
    }
    outputs = {
        dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
        for i in range(dut.num_output_ports())
    }
    assert inputs == {"contact_force": 1, "tip_position": 3, "psi": 1}
    assert outputs == {"tip_depth": 1, "ellipse_axes": 2, "width": 1}


def test_outputs_at_the_sharpened_tip():
    dut, context = make()
    fix(dut, context, 0.0, [0, 0, 0], psi=0.0)
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == 1.8e-3
    alpha, beta = dut.GetOutputPort("ellipse_axes").Eval(context)
    # 0.599578 d and 0.376074 d (see test_tool.py) at d = 1.8 mm.
    assert alpha == pytest.approx(1.079240e-3, rel=1e-6)
    assert beta == pytest.approx(0.676933e-3, rel=1e-6)
    assert dut.GetOutputPort("width").Eval(context)[0] == pytest.approx(alpha)


def test_width_follows_psi_by_law():
    dut, context = make()
    fix(dut, context, 0.0, [0, 0, 0], psi=math.radians(60))
    alpha, beta = dut.GetOutputPort("ellipse_axes").Eval(context)
    paper = max(alpha * 0.5, beta * math.sin(math.radians(60)))
    assert dut.GetOutputPort("width").Eval(context)[0] == pytest.approx(paper)
    swept, swept_context = make(width_law="swept")
    fix(swept, swept_context, 0.0, [0, 0, 0], psi=math.radians(60))
    assert swept.GetOutputPort("width").Eval(swept_context)[0] == pytest.approx(
        math.hypot(alpha * 0.5, beta * math.sin(math.radians(60)))
    )


def test_one_wear_step_by_hand():
    dut, context = make()
    fix(dut, context, 1.5, [0.05, 0.10, -0.75e-3])
    step(dut, context)  # The first update records the position only.
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == 1.8e-3
    fix(dut, context, 2.0, [0.05 + 0.3e-3, 0.10 + 0.4e-3, -0.75e-3])
    step(dut, context)
    # The force at the segment's start (1.5 N) over 0.5 mm:
    # 1.8 mm + 1e-3 / N * 1.5 N * 0.5 mm = 1.80075 mm.
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == pytest.approx(
        1.80075e-3, rel=1e-12
    )


def test_no_force_no_wear():
    dut, context = make()
    fix(dut, context, -0.3, [0.0, 0.0, 0.0])  # Negative reads as no contact.
    step(dut, context)
    fix(dut, context, 0.0, [0.01, 0.0, 0.0])
    step(dut, context)
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == 1.8e-3


def test_an_estimator_sums_a_measured_force_as_read():
    # A sensor's zero-mean noise about a light press: clipped at 0 it
    # wears the tip, summed as read it averages away. Forces -0.5 N then
    # +0.7 N over 1 mm each: 1e-3 / N * 0.2 N * 1 mm = 0.2 um.
    depths = {}
    for clip in (True, False):
        dut, context = make(clip_force=clip)
        for k, force in enumerate([-0.5, 0.7, 0.0]):
            fix(dut, context, force, [k * 1e-3, 0.0, 0.0])
            step(dut, context)
        depths[clip] = dut.GetOutputPort("tip_depth").Eval(context)[0]
    assert depths[False] == pytest.approx(1.8e-3 + 0.2e-6, rel=1e-12)
    assert depths[True] == pytest.approx(1.8e-3 + 0.7e-6, rel=1e-12)
    with pytest.raises(InputError, match="clip_force=False .* linear"):
        make(clip_force=False, wear_law=WearLawConfig(force_exponent=2.0))


@pytest.mark.parametrize(
    "height, worn", [(-1e-3, True), (1.9e-3, True), (2.1e-3, False)]
)
def test_an_estimator_wears_only_at_the_surface(height, worn):
    """With a surface map, a force read with the tip more than
    contact_margin (2 mm) above z_ref is noise and wears nothing."""
    surface = SurfaceMap(coefficients=[[0.5e-3]])  # z_ref = 0.5 mm.
    dut, context = make(surface=surface)
    z = surface.height(0.0, 0.0) + height
    fix(dut, context, 2.0, [0.0, 0.0, z])
    step(dut, context)
    fix(dut, context, 2.0, [0.01, 0.0, z])
    step(dut, context)
    depth = dut.GetOutputPort("tip_depth").Eval(context)[0]
    expected = 1.8e-3 + (1e-3 * 2.0 * 0.01 if worn else 0.0)
    assert depth == pytest.approx(expected, rel=1e-12)


def test_world_wear_law_and_tip_offset():
    law = WearLawConfig(force_exponent=2.0, speed_coefficient=10.0)
    dut, context = make(wear_law=law, tip_offset=0.2e-3)
    fix(dut, context, 2.0, [0.0, 0.0, 0.0])
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == pytest.approx(
        2.0e-3
    )
    step(dut, context)
    fix(dut, context, 2.0, [0.2e-3, 0.0, 0.0])
    step(dut, context)
    # 1e-3 * 1 N * (2 N / 1 N)^2 * 0.2 mm * (1 + 10 s/m * 0.025 m/s)
    # = 1e-6 m: d = 2.0 mm + 1 um.
    assert dut.GetOutputPort("tip_depth").Eval(context)[0] == pytest.approx(
        2.001e-3, rel=1e-12
    )


def test_outputs_do_not_feed_through_force_or_position():
    dut, _ = make()
    force = dut.GetInputPort("contact_force").get_index()
    position = dut.GetInputPort("tip_position").get_index()
    psi = dut.GetInputPort("psi").get_index()
    for name in ("tip_depth", "ellipse_axes", "width"):
        out = dut.GetOutputPort(name).get_index()
        assert not dut.HasDirectFeedthrough(force, out)
        assert not dut.HasDirectFeedthrough(position, out)
    width = dut.GetOutputPort("width").get_index()
    assert dut.HasDirectFeedthrough(psi, width)


def _wear_diagram(force):
    builder = DiagramBuilder()
    dut = builder.AddSystem(ToolWear(TOOL, 1e-3, 0.008))
    path = PiecewisePolynomial.FirstOrderHold(
        [0.0, 1.0], np.array([[0.0, 0.025], [0.0, 0.0], [0.0, 0.0]])
    )
    mover = builder.AddSystem(TrajectorySource(path))
    pusher = builder.AddSystem(ConstantVectorSource([force]))
    still = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(mover.get_output_port(), dut.GetInputPort("tip_position"))
    builder.Connect(pusher.get_output_port(), dut.GetInputPort("contact_force"))
    builder.Connect(still.get_output_port(), dut.GetInputPort("psi"))
    return builder.Build(), dut


def test_two_simulators_on_one_system_do_not_interfere():
    diagram, dut = _wear_diagram(1.5)
    first, second = Simulator(diagram), Simulator(diagram)
    first.AdvanceTo(1.0)
    second.AdvanceTo(0.4961)  # Just past the update at 62 * 8 ms.
    first.AdvanceTo(1.0)  # Running the other must not have moved this one.

    def depth(simulator):
        sub = dut.GetMyContextFromRoot(simulator.get_context())
        return dut.GetOutputPort("tip_depth").Eval(sub)[0]

    # Updates at 0, 8 ms, ..., 1000 ms: wear over the whole 25 mm at 1.5 N:
    # 1.8 mm + 1e-3 * 1.5 * 0.025 = 1.8375 mm; at 0.496 s, 12.4 mm drawn:
    # 1.8 mm + 1e-3 * 1.5 * 0.0124 = 1.8186 mm.
    assert depth(first) == pytest.approx(1.8375e-3, rel=1e-9)
    assert depth(second) == pytest.approx(1.8186e-3, rel=1e-9)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"width_law": "ellipse"}, "width_law = 'ellipse'"),
        ({"tip_offset": -5e-3}, "tip_offset"),
        ({"wear_law": WearLawConfig(force_exponent=-1.0)}, "force_exponent"),
    ],
)
def test_bad_configuration_is_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        ToolWear(TOOL, 1e-3, 0.008, **kwargs)


def test_bad_tool_and_period_are_named():
    with pytest.raises(InputError, match="tool.gamma"):
        ToolWear(ToolConfig(gamma=1.5), 1e-3, 0.008)
    with pytest.raises(InputError, match="period = 0.0"):
        ToolWear(TOOL, 1e-3, 0.0)
    with pytest.raises(InputError, match="K_d = -1"):
        ToolWear(TOOL, -1.0, 0.008)
