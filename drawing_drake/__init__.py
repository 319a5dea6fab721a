"""drawing-drake: robotic deposition with a wearing tool, built on Drake.

A UR5e draws pencil strokes whose width it plans with a learned model of the
wearing tip, measures with a camera and improves stroke after stroke; after
Zheng, Bujarbaruah and Borrelli, "Data-Driven Optimization for Deposition
with Degradable Tools".
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("drawing-drake")
except PackageNotFoundError:  # Run from a source tree without installing.
    __version__ = "0.0.0+unknown"
