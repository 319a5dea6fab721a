"""Drawings: an SVG's paths read, placed on the sheet, checked and ordered.

- ``svg``: read an SVG file into paths in the drawing's frame D (m, x
  right, y up, origin at the drawing's lower-left corner).
- ``place``: put the drawing on the sheet (frame P) and sample each path
  into a reference stroke.
- ``order``: the drawing order that cuts the pen-up travel.
- ``plan``: the drawing plan: the order, the predicted tip wear and the
  refusals; ``result``: its ``drawing.yaml`` + ``paths/`` directory.
- ``draw``: the plan drawn on the station, path by path, the tip's
  estimate corrected by the camera; ``drawn``: the drawn drawing's
  directory (runs, sheet, width errors).

docs/design.md ("drawing.yaml") describes the result.
"""
