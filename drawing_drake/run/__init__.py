"""The run path: one stroke, from plan to run log, on either station.

``draw_stroke`` builds the run diagram around the simulated station or the
hardware-interface one (``station.MakeDrawingStation`` picks by the
scenario's driver), runs it with one Simulator loop, logs every plan
sample through one path, measures the widths with the ``WidthMeasurement``
system, and returns one ``Run``:

- ``diagram``: the plan's joint commands, the station, the width
  measurement and the sample logger;
- ``loop``: the Simulator loop, in real time on hardware, with its Ctrl-C
  and safety-stop handling;
- ``measured``: ``measured.csv``'s columns from the logged pose and wrench;
- ``camera``: the camera calibration a run starts with;
- ``jobs``: many independent runs, in processes or on a cluster.
"""

from drawing_drake.run.camera import calibrate_camera
from drawing_drake.run.jobs import draw_all, draw_job
from drawing_drake.run.loop import (
    carry_wear,
    draw_stroke,
    replay_pose,
    sharpen_world,
    world_sharpened_depth,
)
from drawing_drake.run.result import Run, RunStopped

__all__ = [
    "Run",
    "RunStopped",
    "calibrate_camera",
    "carry_wear",
    "draw_all",
    "draw_job",
    "draw_stroke",
    "replay_pose",
    "sharpen_world",
    "world_sharpened_depth",
]
