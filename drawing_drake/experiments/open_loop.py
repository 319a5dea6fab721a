"""The paper's stroke drawn open loop by the tool systems alone.

The main job until the station and planner land: a nominal motion (the
reference path at a constant penetration, psi fixed), the tip's force from
the planning model's force map, and the ``ToolWear`` and ``Deposition``
systems in one Drake diagram. It shows what the tip does when nobody plans
for its wear.
"""

import dataclasses as dc
import json
import math
import time

import cv2
import numpy as np
from pydrake.common.yaml import yaml_dump
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drawing_drake import tool
from drawing_drake.canvas import canvas_image, cross_section_widths
from drawing_drake.config import (
    DepositionConfig,
    PlanningModelConfig,
    ToolConfig,
    WearLawConfig,
    validate_tool,
)
from drawing_drake.errors import InputError
from drawing_drake.files import (
    AtomicDirectory,
    atomic_write_bytes,
    atomic_write_text,
)
from drawing_drake.stroke import ReferenceStroke, format_reference
from drawing_drake.systems import Deposition, ToolWear

# Rows of the nominal motion's signal vector.
_X, _Y, _Z, _HEADING, _PSI, _FORCE, _CONTACT = range(7)


@dc.dataclass(frozen=True)
class NominalMotion:
    """A commanded open-loop motion, sampled as the reference is.

    Attributes:
      t: times (s).
      signals: (7, N) rows x, y, z (m, P), major-axis heading (rad), psi
        (rad), force (N) and contact (0 or 1).
    """

    t: np.ndarray
    signals: np.ndarray


def fixed_psi_for_width(width: float, tool_config: ToolConfig) -> float:
    """The psi at which the sharpened tip draws ``width`` (paper's law).

    ``alpha cos psi = width`` on the branch starting at psi = 0; psi = 0 when
    the tip is narrower than ``width`` (it cannot do better) and at gamma = 0
    (a round tip has no orientation).
    """
    alpha, _ = tool.ellipse_axes(
        tool_config.d0, tool_config.m, tool_config.gamma
    )
    if tool_config.gamma == 0 or width >= alpha:
        return 0.0
    return math.acos(width / alpha)


def nominal_motion(
    reference: ReferenceStroke,
    tool_config: ToolConfig,
    model: PlanningModelConfig,
    *,
    force: float = 1.5,
    psi: float | None = None,
) -> NominalMotion:
    """The reference path at the penetration that gives ``force`` (N).

    The penetration comes from the planning model's force map on a flat
    paper (z_ref = 0); psi is fixed (default: ``fixed_psi_for_width`` of the
    first reference width).
    """
    if not (math.isfinite(force) and force > 0):
        raise InputError(f"force = {force!r} N: must be > 0.")
    if not (math.isfinite(model.theta) and model.theta < 0):
        raise InputError(
            f"theta = {model.theta!r} N/m: the force map needs theta < 0 so "
            "that pressing in (z < z_ref) gives a positive force."
        )
    if psi is None:
        psi = fixed_psi_for_width(float(reference.width[0]), tool_config)
    z = (force - model.theta0) / model.theta
    headings = np.unwrap(
        tool.major_axis_heading(reference.tangent_headings(), psi)
    )
    count = len(reference)
    signals = np.vstack(
        [
            reference.x,
            reference.y,
            np.full(count, z),
            headings,
            np.full(count, psi),
            np.full(
                count, tool.contact_force(z, 0.0, model.theta, model.theta0)
            ),
            np.ones(count),
        ]
    )
    return NominalMotion(np.asarray(reference.t, dtype=float), signals)


@dc.dataclass
class OpenLoopResult:
    """What an open-loop run produced.

    Attributes:
      reference: the reference stroke.
      motion: the commanded motion.
      tip_depth: d at each reference sample (m), as the wear state had it.
      axes: (N, 2) [alpha, beta] at each sample (m).
      model_width: the paper's width law at each sample (m).
      deposited_width: graphite width across the path from the raster (m);
        NaN within ``corner_exclusion`` of the stroke's ends and corners.
      canvas: the final coverage canvas.
      wall_time: seconds of simulation.
    """

    reference: ReferenceStroke
    motion: NominalMotion
    tip_depth: np.ndarray
    axes: np.ndarray
    model_width: np.ndarray
    deposited_width: np.ndarray
    canvas: object
    wall_time: float


def _selector(rows) -> MatrixGain:
    matrix = np.zeros((len(rows), 7))
    for i, row in enumerate(rows):
        matrix[i, row] = 1.0
    return MatrixGain(matrix)


def run_open_loop(
    reference: ReferenceStroke,
    tool_config: ToolConfig | None = None,
    model: PlanningModelConfig | None = None,
    *,
    deposition: DepositionConfig | None = None,
    wear_law: WearLawConfig | None = None,
    force: float = 1.5,
    psi: float | None = None,
) -> OpenLoopResult:
    """Draw ``reference`` open loop with ToolWear and Deposition."""
    tool_config = tool_config or ToolConfig()
    model = model or PlanningModelConfig()
    deposition = deposition or DepositionConfig()
    validate_tool(tool_config)
    motion = nominal_motion(reference, tool_config, model, force=force, psi=psi)
    dt = reference.dt

    builder = DiagramBuilder()
    source = builder.AddSystem(
        TrajectorySource(
            PiecewisePolynomial.FirstOrderHold(motion.t, motion.signals)
        )
    )
    wear = builder.AddSystem(
        ToolWear(tool_config, model.K_d, dt, wear_law=wear_law)
    )
    paper = builder.AddSystem(Deposition(deposition, dt))
    for rows, port in [
        ([_FORCE], wear.GetInputPort("contact_force")),
        ([_X, _Y, _Z], wear.GetInputPort("tip_position")),
        ([_PSI], wear.GetInputPort("psi")),
        ([_X, _Y, _HEADING], paper.GetInputPort("contact_pose")),
        ([_CONTACT], paper.GetInputPort("in_contact")),
    ]:
        gain = builder.AddSystem(_selector(rows))
        builder.Connect(source.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), port)
    builder.Connect(
        wear.GetOutputPort("ellipse_axes"), paper.GetInputPort("ellipse_axes")
    )
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    wear_context = wear.GetMyContextFromRoot(context)
    depth = np.empty(len(reference))
    start = time.perf_counter()
    simulator.Initialize()
    for k, t in enumerate(reference.t):
        # Just past each sample time, so its update has run.
        simulator.AdvanceTo(float(t) + 1e-3 * dt)
        depth[k] = wear.GetOutputPort("tip_depth").Eval(wear_context)[0]
    wall_time = time.perf_counter() - start
    canvas = paper.get_canvas(paper.GetMyContextFromRoot(context))

    alpha, beta = tool.ellipse_axes(depth, tool_config.m, tool_config.gamma)
    model_width = tool.deposition_width(alpha, beta, motion.signals[_PSI])
    return OpenLoopResult(
        reference=reference,
        motion=motion,
        tip_depth=depth,
        axes=np.column_stack([alpha, beta]),
        model_width=model_width,
        deposited_width=_deposited_width(canvas, reference, alpha),
        canvas=canvas,
        wall_time=wall_time,
    )


def _deposited_width(canvas, reference: ReferenceStroke, alpha) -> np.ndarray:
    """Raster width across the path, NaN near ends and corners."""
    headings = reference.tangent_headings()
    normals = np.column_stack([-np.sin(headings), np.cos(headings)])
    half_span = 1.5 * float(np.max(alpha))
    widths = cross_section_widths(
        canvas, reference.positions(), normals, half_span
    )
    arc = np.concatenate(
        [[0.0], np.cumsum(np.hypot(np.diff(reference.x), np.diff(reference.y)))]
    )
    turn = np.abs(np.angle(np.exp(1j * np.diff(headings))))
    corners = arc[1:][turn > math.radians(10.0)]
    features = np.concatenate([[arc[0], arc[-1]], corners])
    near = np.min(np.abs(arc[:, None] - features[None, :]), axis=1) < half_span
    widths[near] = np.nan
    return widths


def summarize(result: OpenLoopResult, tool_config: ToolConfig) -> dict:
    """Figures of an open-loop run; widths in m, V as the paper sums it."""
    reference = result.reference
    valid = np.isfinite(result.deposited_width)
    model_error = np.abs(result.model_width - reference.width)
    deposited_error = np.abs(
        result.deposited_width[valid] - reference.width[valid]
    )
    return {
        "samples": len(reference),
        "dt_s": reference.dt,
        "duration_s": reference.duration,
        "length_m": reference.length(),
        "tool": dc.asdict(tool_config),
        "force_N": float(result.motion.signals[_FORCE, 0]),
        "psi_rad": float(result.motion.signals[_PSI, 0]),
        "tip_depth_m": {
            "start": float(result.tip_depth[0]),
            "end": float(result.tip_depth[-1]),
        },
        "ellipse_axes_m": {
            "start": result.axes[0].tolist(),
            "end": result.axes[-1].tolist(),
        },
        "model_width": {
            "V_m": float(np.sum(model_error)),
            "mae_m": float(np.mean(model_error)),
        },
        "deposited_width": {
            "samples_measured": int(valid.sum()),
            "V_m": float(np.sum(deposited_error)),
            "mae_m": float(np.mean(deposited_error)),
            "mean_over_model": float(
                np.mean(
                    result.deposited_width[valid] / result.model_width[valid]
                )
            ),
        },
        "covered_area_m2": result.canvas.covered_area(),
        "raster_tiles": result.canvas.tile_count,
        "wall_time_s": result.wall_time,
    }


def write_open_loop(result: OpenLoopResult, tool_config: ToolConfig, out_dir):
    """Write reference.csv, canvas.png, camera.yaml, widths and summary.

    The directory appears whole or not at all.
    """
    summary = summarize(result, tool_config)
    image, H = canvas_image(result.canvas)
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError("OpenCV could not encode the canvas as PNG.")
    reference = result.reference
    rows = ["t,x,y,width,model_width,tip_depth"]
    for k in range(len(reference)):
        values = (
            reference.t[k],
            reference.x[k],
            reference.y[k],
            result.deposited_width[k],
            result.model_width[k],
            result.tip_depth[k],
        )
        rows.append(",".join(repr(float(v)) for v in values))
    with AtomicDirectory(out_dir) as staging:
        atomic_write_text(
            staging / "reference.csv", format_reference(reference)
        )
        atomic_write_bytes(staging / "canvas.png", png.tobytes())
        atomic_write_text(
            staging / "camera.yaml",
            yaml_dump({"H_paper_from_image": H.tolist()}),
        )
        atomic_write_text(staging / "widths.csv", "\n".join(rows) + "\n")
        atomic_write_text(
            staging / "summary.json", json.dumps(summary, indent=2) + "\n"
        )
    return summary
