"""drawing-drake: robotic deposition with a wearing tool, built on Drake.

A UR5e draws pencil strokes whose width it plans with a learned model of the
wearing tip, measures with a camera and improves stroke after stroke; after
Zheng, Bujarbaruah and Borrelli, "Data-Driven Optimization for Deposition
with Degradable Tools".
"""

import os
from importlib.metadata import PackageNotFoundError, version

# The project's linear algebra is many small solves, and its parallel runs
# fork one worker per core: OpenBLAS's own threads would contend with them
# for the same cores (a diagnosis took 66 s with them, 40 s without;
# docs/performance.md). Set before numpy loads; a user's setting wins.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

try:
    __version__ = version("drawing-drake")
except PackageNotFoundError:  # Run from a source tree without installing.
    __version__ = "0.0.0+unknown"
