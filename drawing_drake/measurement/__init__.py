"""Measurement: images and rasters to widths along the reference, and V."""
