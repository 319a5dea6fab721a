"""make_set: a set of the other lab's run directories for one case."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import camera, effects, files, strokes, widths, world

KINDS = ["line", "arc", "corner"]


def stroke_order(runs: int):
    """(kind, gamma_deg) per run: kinds cycle, gamma alternates 0 / 50."""
    return [(KINDS[i % 3], 50 if i % 2 else 0) for i in range(runs)]


def _floats(obj):
    if isinstance(obj, dict):
        return {k: _floats(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_floats(v) for v in obj]
    if isinstance(obj, np.floating | np.integer):
        return obj.item()
    return obj


def simulate_run(spec, index: int, *, seed=0, sensor="ur5e"):
    """Plan, world, photograph and widths of one run (nothing written)."""
    kind, gamma_deg = stroke_order(index + 1)[-1]
    stroke_rng = np.random.default_rng(
        [seed, spec.get("stroke_seed", 0), index]
    )
    noise_rng = np.random.default_rng([seed, 7919, index])
    eff = spec["effects"]
    plan = strokes.make_plan(kind, gamma_deg, stroke_rng)
    motion = world.simulate(plan, eff, sensor, noise_rng)
    img, h_true = camera.photograph(motion, plan.gamma, eff, noise_rng)
    h = camera.calibrate(img)
    measured = widths.measure(img, h, plan.x, plan.y)
    return plan, motion, img, h, h_true, measured


def _truth_doc(spec, plan, sensor, seed, index):
    lag = spec["effects"].get("tracking_lag") or {}
    return _floats(
        {
            "truth": effects.truth(spec),
            "effects": spec["effects"],
            "world": {
                "theta": -world.PAPER_STIFFNESS,
                "theta0": 0.0,
                "K_d": world.K_D_TRUE,
                "d0": plan.d0
                + (spec["effects"].get("tip_offset") or {}).get("offset", 0.0),
            },
            "arm": {
                "kind": "cartesian",
                "latency": world.ARM["latency"] + lag.get("latency", 0.0),
                "time_constant": world.ARM["time_constant"]
                + lag.get("time_constant", 0.0),
                "tip_stiffness": world.ARM["stiffness"],
                "pose_noise": world.POSE_NOISE,
            },
            "force_sensor": dict(world.SENSORS[sensor], name=sensor),
            "camera": {
                "size": list(camera.SIZE),
                "focal_px": camera.FOCAL,
                "blur_px": camera.BLUR,
                "read_noise_dn": camera.READ_NOISE,
            },
            "stroke": {
                "kind": plan.kind,
                "speed": plan.speed,
                "index": index,
                "stroke_seed": spec.get("stroke_seed", 0),
            },
            "seed": seed,
        }
    )


def make_set(out_dir, spec, *, runs=6, seed=0, sensor="ur5e") -> list[Path]:
    """Write `runs` run directories under out_dir and return their paths."""
    if sensor not in world.SENSORS:
        raise ValueError(f"sensor must be one of {sorted(world.SENSORS)}")
    if runs < 1:
        raise ValueError("runs must be >= 1")
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise FileExistsError(f"{out} exists and is not an empty directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(runs):
        plan, motion, img, h, _, measured = simulate_run(
            spec, i, seed=seed, sensor=sensor
        )

        def fill(tmp, plan=plan, motion=motion, img=img, h=h, w=measured, i=i):
            ref = {"t": plan.t, "x": plan.x, "y": plan.y, "width": plan.width}
            files.write_csv(tmp / "reference.csv", ref)
            files.write_csv(tmp / "plan.csv", plan.table())
            files.write_csv(tmp / "measured.csv", motion.measured)
            files.write_csv(
                tmp / "widths.csv",
                {"t": plan.t, "x": plan.x, "y": plan.y, "width": w},
            )
            files.write_png(tmp / "canvas.png", img)
            files.write_yaml(
                tmp / "camera.yaml", {"H_paper_from_image": h.tolist()}
            )
            files.write_yaml(
                tmp / "run.yaml",
                _floats(
                    {
                        "format": "drawing-drake-run/1",
                        "source": "external",
                        "tool": {
                            "m": strokes.M_SLOPE,
                            "gamma": plan.gamma,
                            "d0": plan.d0,
                        },
                        "planning_model": {
                            "theta": strokes.THETA,
                            "theta0": strokes.THETA0,
                            "K_d": strokes.K_D,
                        },
                        "dt": strokes.DT,
                        "iteration": 0,
                        "seed": seed,
                        "notes": (
                            f"labworld: another lab's {plan.kind} stroke at"
                            f" gamma {np.rad2deg(plan.gamma):.0f} deg,"
                            f" {sensor} sensor, run {i + 1} of {runs}"
                        ),
                    }
                ),
            )
            files.write_yaml(
                tmp / "truth.yaml", _truth_doc(spec, plan, sensor, seed, i)
            )

        name = f"run_{i + 1:02d}_{plan.kind}_g{round(np.rad2deg(plan.gamma))}"
        paths.append(files.write_run_dir(out / name, fill))
    return paths
