"""report.json and report.html: the diagnosis written for tools and people.

``report.json`` is docs/design.md's layout (format ``drawing-drake-
diagnosis/1``; ``gap``, ``where``, ``effects`` ranked, ``verdict``).
``report.html`` is one self-contained page: the verdict and what to do, the
residuals drawn over the paper, the ranking with shrink bars and intervals,
and measured against predicted signals before and after the chosen effect.
"""

import base64
import html
import json
import math

import numpy as np

from drawing_drake.diagnosis import catalog
from drawing_drake.diagnosis.diagnose import EXPLAINED_SHRINK, Diagnosis
from drawing_drake.files import AtomicDirectory, atomic_write_text
from drawing_drake.plots import figure_png, new_figure

SHEET = (0.2, 0.15)


def write_report(diagnosis: Diagnosis, out_dir) -> None:
    """Write ``report.json`` and ``report.html`` into ``out_dir``, which
    appears whole."""
    with AtomicDirectory(out_dir, "diagnosis report") as staging:
        atomic_write_text(
            staging / "report.json",
            json.dumps(_finite(diagnosis.report), indent=2) + "\n",
        )
        atomic_write_text(staging / "report.html", render_html(diagnosis))


def _finite(value):
    """JSON has no NaN: NaN and infinities become null."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _png(figure) -> str:
    data = base64.b64encode(figure_png(figure)).decode("ascii")
    return f'<img alt="" src="data:image/png;base64,{data}">'


def _show(signal: str, value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if signal == "force":
        return f"{value:.3f} N"
    return f"{value * 1e6:.1f} um"


def _significance(g: dict) -> str:
    if g["significant"]:
        return "yes"
    lacks = [
        word
        for word, flag in (
            ("detectable", "detectable"),
            ("material", "material"),
        )
        if not g[flag]
    ]
    return "no (not " + " nor ".join(lacks) + ")"


def _notes(report: dict) -> str:
    if not report.get("notes"):
        return ""
    items = "".join(f"<li>{html.escape(n)}</li>" for n in report["notes"])
    return f"<p>Notes:</p><ul>{items}</ul>"


def _focus_stage(diagnosis: Diagnosis) -> str:
    """The stage the plots show: the first significant one, else width."""
    for stage, _, _ in catalog.STAGES:
        if diagnosis.stages[stage]["significant"]:
            return stage
    return "width"


def _shown(diagnosis: Diagnosis) -> list[str]:
    """Stages whose signals the before/after plots show."""
    shown = [
        stage
        for stage, _, _ in catalog.STAGES
        if diagnosis.stages[stage]["significant"] and stage != "tracking"
    ]
    return shown or ["width"]


def _residual_map(diagnosis: Diagnosis, stage: str) -> str:
    s = diagnosis.stages[stage]
    signal = s["signal"]
    scale = 1.0 if signal == "force" else 1e6
    unit = "N" if signal == "force" else "um"
    figure = new_figure(figsize=(7, 5), dpi=100)
    axes = figure.add_subplot()
    axes.add_patch(
        _rectangle((0, 0), SHEET[0] * 1e3, SHEET[1] * 1e3, fill=False)
    )
    values = []
    for r in s["nominal"].residuals:
        r = np.asarray(r, float)
        size = np.linalg.norm(r, axis=1) if r.ndim == 2 else r
        values.append(size)
    limit = max(
        float(np.nanpercentile(np.abs(np.concatenate(values)), 98)), 1e-12
    )
    for run, size in zip(s["runs"], values, strict=True):
        points = axes.scatter(
            run.measured[:, 0] * 1e3,
            run.measured[:, 1] * 1e3,
            c=size * scale,
            s=4,
            cmap="coolwarm" if signal != "pose" else "viridis",
            vmin=-limit * scale if signal != "pose" else 0,
            vmax=limit * scale,
        )
        axes.annotate(
            run.name, run.measured[0, :2] * 1e3, fontsize=7, alpha=0.7
        )
    figure.colorbar(points, label=f"held-out {signal} residual ({unit})")
    axes.set_aspect("equal")
    axes.set_xlabel("x in P (mm)")
    axes.set_ylabel("y in P (mm)")
    axes.set_title(f"{signal} residual of the nominal model, over the paper")
    return _png(figure)


def _rectangle(*args, **kwargs):
    from matplotlib.patches import Rectangle

    return Rectangle(*args, **kwargs)


def _ranking(report: dict) -> str:
    effects = report["effects"]
    if not effects:
        return "<p>No effect was tried: no stage has a significant gap.</p>"
    figure = new_figure(figsize=(7, 0.5 + 0.45 * len(effects)), dpi=100)
    axes = figure.add_subplot()
    names = [f"{e['name']} ({e['signal']})" for e in effects]
    shrink = [100 * e["shrink"] for e in effects]
    low = [100 * (e["shrink"] - e["shrink_interval"][0]) for e in effects]
    high = [100 * (e["shrink_interval"][1] - e["shrink"]) for e in effects]
    colours = ["tab:green" if e["chosen"] else "tab:grey" for e in effects]
    y = np.arange(len(effects))[::-1]
    axes.barh(y, shrink, xerr=[low, high], color=colours, capsize=3)
    axes.axvline(100 * EXPLAINED_SHRINK, color="k", ls="--", lw=0.8)
    axes.set_yticks(y, names)
    axes.set_xlim(min(-10, min(shrink) - 10), 105)
    axes.set_xlabel("held-out gap shrink (%), 95 % interval; green: chosen")
    return _png(figure)


def _before_after(diagnosis: Diagnosis, stage: str) -> str:
    s = diagnosis.stages[stage]
    signal = s["signal"]
    if signal == "pose":
        return ""
    after = s["final"]
    runs = diagnosis.runs[:4]
    figure = new_figure(figsize=(8, 2.2 * len(runs)), dpi=100)
    scale, unit = (1.0, "N") if signal == "force" else (1e3, "mm")
    for i, run in enumerate(runs):
        k = i
        axes = figure.add_subplot(len(runs), 1, i + 1)
        measured = run.force if signal == "force" else run.width
        nominal = measured - s["nominal"].residuals[k]
        axes.plot(run.t, measured * scale, ".", ms=2, label="measured")
        axes.plot(run.t, nominal * scale, "--", label="nominal model")
        if after.effects:
            fitted = measured - after.residuals[k]
            axes.plot(
                run.t,
                fitted * scale,
                "-",
                label="with " + " + ".join(after.effects),
            )
        axes.set_ylabel(f"{signal} ({unit})")
        axes.set_title(f"{run.name} (held out)", fontsize=9)
        if i == 0:
            axes.legend(fontsize=8)
    axes.set_xlabel("t (s)")
    return _png(figure)


def _arm_rows(arm: dict) -> str:
    """The arm table's rows: modelled, servoJ's and the lab's figures."""

    def cell(value, scale, digits, none="-"):
        return none if value is None else f"{value * scale:.{digits}g}"

    rows = []
    for name, key in (
        ("modelled", "modelled"),
        ("servoJ", "servoj"),
        ("this lab's", "lab"),
    ):
        figures = arm[key]
        if figures is None:
            rows.append(
                f"<tr><td>{name}</td><td colspan=3>unknown: the tracking "
                "gap is not explained</td></tr>"
            )
            continue
        rows.append(
            f"<tr><td>{name}</td>"
            f"<td>{cell(figures['latency'], 1e3, 3)}</td>"
            f"<td>{cell(figures['bandwidth'], 1.0, 3, 'no low-pass')}</td>"
            f"<td>{cell(figures['tip_stiffness'], 1e-3, 3)}</td></tr>"
        )
    return "".join(rows)


def render_html(diagnosis: Diagnosis) -> str:
    """report.html's text."""
    report = diagnosis.report
    verdict = report["verdict"]
    focus = _focus_stage(diagnosis)
    e = html.escape
    effect = verdict["effect"]
    if isinstance(effect, list):
        effect = " + ".join(effect)
    shrink = verdict["shrink"]
    shrink_text = (
        "-"
        if shrink is None
        else f"{100 * shrink:.0f} % (95 %: "
        f"{100 * verdict['shrink_interval'][0]:.0f} to "
        f"{100 * verdict['shrink_interval'][1]:.0f} %)"
    )
    gap_rows = "".join(
        f"<tr><td>{e(signal)}</td><td>{e(g['stage'])}</td>"
        f"<td>{_show(signal, g['rms'])}</td>"
        f"<td>{_show(signal, g['noise'])}</td>"
        f"<td>{_show(signal, g['gap'])}</td>"
        f"<td>{_show(signal, g['resolvable'])}</td>"
        f"<td>{_show(signal, g['tolerance'])}</td>"
        f"<td>{_significance(g)}</td></tr>"
        for signal, g in report["gap"].items()
        if "floor" in g
    )
    planning = report["gap"]["planning_model"]
    span_rows = "".join(
        f"<tr><td>{e(s['run'])}</td><td>{e(s['signal'])}</td>"
        f"<td>{s['t_start']:.2f}-{s['t_end']:.2f}</td>"
        f"<td>({1e3 * s['from_xy'][0]:.0f}, {1e3 * s['from_xy'][1]:.0f}) to "
        f"({1e3 * s['to_xy'][0]:.0f}, {1e3 * s['to_xy'][1]:.0f})</td>"
        f"<td>{_show(s['signal'], s['peak'])}</td></tr>"
        for s in report["where"]["spans"]
    )
    effect_rows = "".join(
        f"<tr><td>{e(x['name'])}</td><td>{e(x['signal'])}</td>"
        f"<td>{100 * x['shrink']:.0f} %</td>"
        f"<td>{100 * x['shrink_interval'][0]:.0f} to "
        f"{100 * x['shrink_interval'][1]:.0f} %</td>"
        f"<td>{_show(x['signal'], x['heldout_gap_after'])}</td>"
        f"<td>{x['complexity']}</td><td>{'yes' if x['chosen'] else ''}</td>"
        f"<td><code>{e(json.dumps(_finite(x['params'])))}</code></td></tr>"
        for x in report["effects"]
    )
    run_rows = "".join(
        f"<tr><td>{e(r['name'])}</td><td>{e(r['source'])}</td>"
        f"<td>{r['gamma_deg']:.0f}</td><td>{1e3 * r['d0']:.3f}</td>"
        f"<td>{r['samples']}</td></tr>"
        for r in report["runs"]
    )
    first = report["where"]["first"] or "none"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>drawing-drake diagnosis</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; }}
.verdict {{ background: #f4f4f4; padding: 1em; border-left: 4px solid #444; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>Sim-to-real gap diagnosis</h1>
<div class="verdict">
<p><b>Verdict:</b> {e(verdict["status"])}; effect: {e(str(effect))};
held-out gap shrink {e(shrink_text)}.</p>
<p>{e(verdict["advice"])}</p>
</div>
<h2>The gap (held-out runs, nominal model)</h2>
<table><tr><th>signal</th><th>stage</th><th>RMS</th><th>noise</th>
<th>systematic gap</th><th>detectable above</th><th>tolerance</th>
<th>significant</th></tr>
{gap_rows}</table>
<p>A gap is significant when it is both detectable (above what these runs'
own scatter resolves) and material (above the tolerance).</p>
{_notes(report)}
<p>The planning model's own width law ({e(planning["width_law"])}) differs
from the world's swept ellipse by {
        _show("width", planning["rms_against_world"])
    } RMS on these runs
(<code>ellipse_projection</code>).</p>
<h2>The arm</h2>
<p>The servo's figures: the modelled arm the commands are replayed
through, servoJ's on a UR5e at lookahead 0.1 s and gain 300
(<code>models/scenarios/arms/ur5e_servoj.yaml</code>), and this lab's arm
as the tracking stage measured it against the modelled one.</p>
<table><tr><th>arm</th><th>latency (ms)</th><th>tracking bandwidth
(Hz)</th><th>tip stiffness (kN/m)</th></tr>{_arm_rows(report["arm"])}</table>
<h2>Where</h2>
<p>First stage with a significant gap, in causal order: <b>{e(first)}</b>.</p>
{_residual_map(diagnosis, focus)}
<table><tr><th>run</th><th>signal</th><th>t (s)</th><th>from, to (mm in
P)</th><th>peak</th></tr>{span_rows}</table>
<h2>Which: effects ranked by held-out shrink</h2>
{_ranking(report)}
<table><tr><th>effect</th><th>signal</th><th>shrink</th><th>95 %</th>
<th>gap after</th><th>parameters</th><th>chosen</th><th>fitted</th></tr>
{effect_rows}</table>
<h2>How far: measured and predicted, before and after</h2>
{"".join(_before_after(diagnosis, stage) for stage in _shown(diagnosis))}
<h2>Runs</h2>
<p>{report["heldout"]} held out per fold, {report["folds"]} folds.</p>
<table><tr><th>run</th><th>source</th><th>gamma (deg)</th><th>d0 (mm)</th>
<th>samples</th></tr>{run_rows}</table>
</body></html>
"""
