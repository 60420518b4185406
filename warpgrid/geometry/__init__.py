"""Geometry written once: vectors and frames, point-segment distances, planar polygons, merging.

Import from the submodules (``warpgrid.geometry.polygons`` and so on); each has one subject.
"""
