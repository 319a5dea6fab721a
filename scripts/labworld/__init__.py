"""labworld: another lab's robot, pencil, paper and camera, simulated.

An independent world for the diagnosis benchmark: it shares no code with
drawing_drake and writes run log directories in drawing-drake-run/1 format
(source: external, no layout fields) as a lab with a Cartesian arm and its
own camera would.

Modules:
- tip.py      the cone-and-plane contact ellipse, its extent and width
- strokes.py  the lab's strokes (lines, arcs, corners) and its nominal plan
- world.py    the Cartesian arm, the paper's force law, wear, the UR5e-like
              force sensor, the world's effects
- camera.py   the photograph (perspective, fiducials, blur, grain, noise)
              and the homography read off its fiducials
- widths.py   the lab's width measurement
- effects.py  CASES, truth labels, scaled()
- files.py    atomic files and whole run directories
- runs.py     make_set
- check.py    the sanity checks (python scripts/labworld/check.py)

Interface: CASES (label, truth, spec), make_set(out_dir, spec, *, runs=6,
seed=0, sensor="ur5e") and scaled(spec, factor).

Width measurement on effect-free strokes, against the true swept width at
the same samples (check.py, quiet sensor, middle 80 % of each stroke): a
systematic error of +0.40 to +0.55 % (+1.6 to +2.2 um) on the 0.4 mm lines
(gamma 0) and -0.14 to -0.27 % (-1.2 to -3.1 um) on the 0.85-1.15 mm lines
(gamma 50); each sample scatters by 5-8 um. The homography read off the
fiducials is within about 7 um of the truth at the sheet's centre.
One set of six runs takes 4-7 s on two cores.
"""

from .effects import CASES, case, scaled, truth
from .runs import make_set

__all__ = ["CASES", "case", "make_set", "scaled", "truth"]
