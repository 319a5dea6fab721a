"""The paper experiment's result files: the tables, the plot, the strokes
and ``summary.md``, for one protocol or several.

``results`` maps (protocol name, gamma in deg as text) to that
configuration's ``IterationRecord`` list.
"""

import math
from pathlib import Path

import numpy as np

from drawing_drake.experiments.protocols import ELEMENTS, Protocol
from drawing_drake.files import atomic_write_bytes, atomic_write_text
from drawing_drake.plots import new_figure, save_figure

#: The paper's claim (Fig. 6): gamma = 50 better at every iteration, with
#: the error lower by 3.6 % to 65.5 %.
PAPER_LOWER = (3.6, 65.5)

ERRORS_HEADER = "protocol,gamma_deg,iteration,V,mae_mm"
PARAMETERS_HEADER = (
    "protocol,gamma_deg,iteration,theta,theta0,K_d,d0,theta_ci95,K_d_ci95,"
    "K_d_bound"
)


def write_results(staging: Path, results, chosen) -> None:
    """Every result file of the experiment into ``staging``."""
    import cv2

    several = len(chosen) > 1
    lines, parameters = [ERRORS_HEADER], [PARAMETERS_HEADER]
    for (name, gamma), records in results.items():
        for r in records:
            lines.append(
                f"{name},{gamma},{r.iteration},{float(r.V)!r},"
                f"{float(r.mae) * 1e3!r}"
            )
            values = (r.theta, r.theta0, r.K_d, r.d0, r.theta_interval)
            parameters.append(
                f"{name},{gamma},{r.iteration},"
                + ",".join(repr(float(v)) for v in values)
                + f",{float(r.K_d_interval)!r},{float(r.K_d_bound)!r}"
            )
        photos = [r for r in records if r.photo is not None]
        if photos:
            strip = np.hstack([_crop(r.photo) for r in photos])
            ok, png = cv2.imencode(".png", strip[:, :, ::-1])
            stem = (
                f"strokes_{name}_gamma{gamma}"
                if several
                else (f"strokes_gamma{gamma}")
            )
            atomic_write_bytes(staging / f"{stem}.png", png.tobytes())
    atomic_write_text(staging / "errors.csv", "\n".join(lines) + "\n")
    atomic_write_text(staging / "parameters.csv", "\n".join(parameters) + "\n")
    _plot(staging / "comparison.png", results, several)
    by_protocol = {p.name: _configurations(results, p.name) for p in chosen}
    if several:
        text = _protocols_summary(chosen, by_protocol)
    else:
        text = _summary(chosen[0], by_protocol[chosen[0].name])
    atomic_write_text(staging / "summary.md", text)


def _configurations(results, name) -> dict:
    return {g: records for (p, g), records in results.items() if p == name}


def _crop(photo):
    """The stroke's part of a photograph: the middle of the sheet."""
    rows, cols = photo.shape[:2]
    return photo[rows // 6 : rows * 5 // 6, cols * 3 // 10 : cols * 7 // 10]


def _plot(path: Path, results, several) -> None:
    figure = new_figure(figsize=(6, 4), dpi=120)
    axes = figure.add_subplot()
    for (name, gamma), records in sorted(
        results.items(), key=lambda kv: (kv[0][0], float(kv[0][1]))
    ):
        label = f"gamma = {gamma} deg"
        axes.plot(
            [r.iteration for r in records],
            [r.V * 1e3 for r in records],
            marker="o",
            label=f"{name}, {label}" if several else label,
        )
    axes.set_xlabel("iteration")
    axes.set_ylabel("error metric V (mm)")
    axes.set_title("Width error, perpendicular vs tilted pencil")
    axes.legend(fontsize="small")
    axes.grid(True, alpha=0.3)
    save_figure(figure, path)


def lower_by(configurations) -> list[float]:
    """100 (1 - V50 / V0) at each iteration (%), NaN where not measured."""
    return [
        100 * (1 - t.V / p.V)
        for p, t in zip(configurations["0"], configurations["50"], strict=True)
    ]


def _verdict(better: bool) -> str:
    return "better at every iteration" if better else "NOT better everywhere"


def _in_mm(record) -> str:
    text = record.V_text
    return text if math.isnan(record.V) else f"{text} mm"


def _range(values) -> str:
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return "not measured"
    return f"{min(values):.1f} % to {max(values):.1f} %"


def _summary(protocol: Protocol, configurations) -> str:
    if set(configurations) != {"0", "50"}:
        return _one_configuration_summary(protocol, configurations)
    perpendicular, tilted = configurations["0"], configurations["50"]
    # A V not measured (NaN) is better than nothing and lower than nothing.
    better = all(t.V < p.V for t, p in zip(tilted, perpendicular, strict=True))
    lower = lower_by(configurations)
    falling = tilted[-1].V < tilted[0].V
    rows = "\n".join(
        f"| {i + 1} | {p.V_text} | {t.V_text} | "
        + ("-" if math.isnan(d) else f"{d:.1f} %")
        + " |"
        for i, (p, t, d) in enumerate(
            zip(perpendicular, tilted, lower, strict=True)
        )
    )
    last = tilted[-1]
    return f"""# The paper's experiment, simulated

The paper's stroke (1.0 mm right, then 0.7 mm down, 25 mm/s) drawn
{len(tilted)} times each with a perpendicular pencil (gamma = 0) and a
tilted one (gamma = 50 deg, m = 5.45), learning the force map, the wear and
the sharpened depth after every stroke.

Protocol `{protocol.name}`: {protocol.describe()}.

| iteration | V, gamma = 0 (mm) | V, gamma = 50 (mm) | lower by |
|---|---|---|---|
{rows}

**The paper's claim:** gamma = 50 better at every iteration, with the
error lower by {PAPER_LOWER[0]} % to {PAPER_LOWER[1]} %.

**Here:** gamma = 50 is {_verdict(better)},
lower by {_range(lower)}; its error
{"falls" if falling else "does not fall"} from {_in_mm(tilted[0])} to
{_in_mm(last)} as the model is learned (theta = {last.theta:.1f}
N/m, K_d = {last.K_d:.3g} 1/N, d0 = {last.d0 * 1e3:.3f} mm after the last
stroke).

**Where and why it differs.** A round tip draws one width only: its wear
makes it wider with every millimetre, and it cannot draw both 1.0 and
0.7 mm. The tilted pencil reaches both by turning psi. So the
perpendicular error is set by geometry, and learning barely moves it. In
simulation, moreover, the tilted pencil's remaining error is only what the
model still misses, with no tracking or surface errors beyond the
simulated ones, while the paper's real strokes carried all of those. How
much of the margin each element of the protocol makes is measured by
`drawing-drake experiment paper --protocol study` (docs/learning.md).
"""


def _one_configuration_summary(protocol, configurations) -> str:
    ((gamma, records),) = configurations.items()
    rows = "\n".join(
        f"| {r.iteration} | {r.V_text} | {r.mae * 1e3:.4f} | "
        f"{r.theta:.1f} | {r.K_d:.3g} | {r.d0 * 1e3:.3f} |"
        for r in records
    )
    other = "50" if gamma == "0" else "0"
    return f"""# The paper's experiment: gamma = {gamma} deg only

The paper's stroke drawn {len(records)} times with gamma = {gamma} deg,
learning the force map, the wear and the sharpened depth after every
stroke. Protocol `{protocol.name}`: {protocol.describe()}.

| iteration | V (mm) | MAE (mm) | theta (N/m) | K_d (1/N) | d0 (mm) |
|---|---|---|---|---|---|
{rows}

The paper's comparison needs gamma = {other} deg too: run it with
`--gamma {other}` (on a robot, after re-mounting the holder) and compare
the two `errors.csv`.
"""


def _at(records, iteration):
    return records[min(iteration, len(records)) - 1]


def _protocols_summary(chosen, by_protocol) -> str:
    both = all(set(c) == {"0", "50"} for c in by_protocol.values())
    iterations = len(next(iter(next(iter(by_protocol.values())).values())))
    second = min(2, iterations)
    rows = []
    for protocol in chosen:
        configurations = by_protocol[protocol.name]
        cells = [f"`{protocol.name}`"]
        for gamma in ("0", "50"):
            records = configurations.get(gamma)
            cells.append(
                "-"
                if records is None
                else f"{_at(records, second).V_text} / {records[-1].V_text}"
            )
        if both:
            lower = lower_by(configurations)
            better = all(
                t.V < p.V
                for t, p in zip(
                    configurations["50"], configurations["0"], strict=True
                )
            )
            shown = lower[second - 1]
            cells.append("-" if math.isnan(shown) else f"{shown:.1f} %")
            cells.append(_range(lower))
            cells.append("yes" if better else "no")
        rows.append("| " + " | ".join(cells) + " |")
    header = "| protocol | V, gamma = 0 (mm) | V, gamma = 50 (mm) |"
    rule = "|---|---|---|"
    if both:
        header += f" lower by at {second} | lower by, all | better at all |"
        rule += "---|---|---|"
    definitions = "\n".join(f"- `{p.name}`: {p.describe()}." for p in chosen)
    return f"""# The paper's experiment under {len(chosen)} protocols

The paper's stroke drawn {iterations} times per configuration, learning the
force map, the wear and the sharpened depth after every stroke. V is shown
at iteration {second} and at the last ({iterations}).

{definitions}

{header}
{rule}
{chr(10).join(rows)}

**The paper's claim:** gamma = 50 better at every iteration, with the
error lower by {PAPER_LOWER[0]} % to {PAPER_LOWER[1]} %.

{_attribution(chosen, by_protocol, second) if both else ""}"""


def _attribution(chosen, by_protocol, second) -> str:
    """Which difference comes from where: each protocol against the
    paper's, by the elements it changes."""
    names = [p.name for p in chosen]
    if "paper" not in names or len(names) < 2:
        return ""
    paper = by_protocol["paper"]
    base = lower_by(paper)[second - 1]
    lines = [
        "**Which difference comes from where.** Each protocol against the "
        f"paper's, at iteration {second} (the paper's protocol: gamma = 50 "
        f"{_in_mm(_at(paper['50'], second))}, lower by {base:.1f} %):",
        "",
    ]
    for protocol in chosen:
        name = protocol.name
        if name == "paper":
            continue
        changed = [
            f"{e} {ELEMENTS[e]['improved'].label} for "
            f"{ELEMENTS[e]['paper'].label}"
            for e, c in protocol.choices.items()
            if c != "paper"
        ]
        configurations = by_protocol[name]
        lower = lower_by(configurations)[second - 1]
        lines.append(
            f"- `{name}` ({'; '.join(changed)}): gamma = 50 "
            f"{_in_mm(_at(configurations['50'], second))}, gamma = 0 "
            f"{_in_mm(_at(configurations['0'], second))}; lower by "
            f"{lower:.1f} % ({lower - base:+.1f} points)."
        )
    return "\n".join(lines) + "\n"
