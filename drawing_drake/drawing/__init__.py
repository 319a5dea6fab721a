"""Drawings: an SVG's paths read, placed on the sheet, checked and ordered.

- ``svg``: read an SVG file into paths in the drawing's frame D (m, x
  right, y up, origin at the drawing's lower-left corner).
- ``place``: put the drawing on the sheet (frame P) and sample each path
  into a reference stroke.
- ``order``: the drawing order that cuts the pen-up travel.
- ``hatch``: a filled region's hatch lines, spaced by the wearing tip's
  width; ``fill``: the fills as the plan hatches them (across the
  ellipse's major axis, against a round tip's passes).
- ``plan``: the drawing plan: the order, the predicted tip wear and the
  refusals; ``result``: its ``drawing.yaml`` + ``paths/`` directory.
- ``draw``: the plan drawn on the station, path by path, the tip's
  estimate corrected by the camera; ``drawn``: the drawn drawing's
  directory (runs, sheet, width errors; ``widths_svg``: widths.svg).

docs/design.md ("drawing.yaml") describes the result.
"""
