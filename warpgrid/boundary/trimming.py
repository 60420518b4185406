"""Trimming a grid grown on an extended surface at the true boundary: :func:`trim`, the
orchestration of the band (``band``), classify, cut, merge and the assembly (``assembly``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import GridError
from ..geometry.polygons import newell_vectors
from ..grid import Grid
from .assembly import CutGrid, Interior, assemble
from .band import node_bounds, select_band
from .classify import CORNER_ANGLE, CORNER_WINDOW, BoundaryLoops, Tolerances, boundary_loops, classify_nodes
from .cut import clip_faces, cut_rods, distance_reach, edge_table, find_crossings, loop_pieces, node_table
from .merge import Merge

__all__ = ["trim"]


def _check_merge(merge) -> float:
    merge = float(merge)
    if not (0.0 <= merge < 0.5):
        raise GridError(f"trim: merge must be in [0, 0.5), got {merge}")
    return merge


# trim() runs past 80 lines only for its docstring, the specification of trimming; the body is the
# sequence of steps, each a function of its own.
def trim(grid, surface, *, merge: float = 0.3, corner_angle: float = CORNER_ANGLE):
    """Trim a grid grown on an extended surface at the true surface's boundary.

    Parameters
    ----------
    grid : Grid
        Nodes on (an extension of) ``surface``; faces counter-clockwise seen from the surface normal
        (triangles or quads, and seam triangles; a grid wound the other way is handled and keeps its
        winding). Trim an untrimmed grid: the ``boundary_faces`` of an input grid are not carried over.
    surface : Surface
        The true surface, world coordinates, with its ``boundary_loops``. Given an extended
        surface (``Surface.extended``), its ``core`` is the true one.
    merge : float, keyword-only
        In [0, 0.5): boundary nodes closer than ``merge * R`` to a neighbour are merged (see
        Notes). 0 merges only coincident nodes (closer than about 1e-4 R).
    corner_angle : float, keyword-only
        Degrees of turning that make a boundary polyline vertex a corner (default 30).

    Returns
    -------
    Grid
        A new grid (same method and R): the inside nodes (original order), then the boundary
        nodes (``rounds`` -1, lattice copied from the inside end of their rod); rods cut to their
        inside pieces (they keep their ``rod_rest``), boundary rods along every loop
        (``boundary_rods`` True, ``rod_rest`` R); whole faces in ``faces``, whole seam triangles in
        ``seam_faces``, the clipped faces (seam ones too) as polygons in ``boundary_faces`` (every
        side a rod); ``node_ids`` kept for the input nodes,
        new ones for the nodes trimming adds. ``meta["trim"]`` holds ``merge``, ``boundary_nodes``
        (nodes on the boundary), ``merged`` (merges done), ``dropped_nodes`` (input nodes removed),
        ``corner_nodes``, ``boundary_faces``, ``seam_faces``, ``short_rods`` (rods at a boundary node still under
        ``merge R`` where a merge would have folded a face), ``removed_rods`` (see Notes),
        ``repaired_faces`` (faces clipped by the fallback polygon, see Notes) and
        ``reclassified`` (nodes near the boundary where the side test overrode :func:`inside`).
        A surface without boundary returns ``grid`` itself.

    Raises
    ------
    GridError
        ``merge`` outside [0, 0.5) (a ValueError).

    Notes
    -----
    Classification. Nodes farther than R from the boundary polylines are classified by
    :func:`inside`. Nearer ones use the side of the nearest boundary point: the sign of
    (node - nearest point) along the boundary's outward tangent there (at a polyline vertex the
    mean of its two segments' outward directions, which makes the test exact for plane polygons).
    This is the test the rod crossings are computed with, so nodes and crossings agree; where it
    differs from :func:`inside` (a node a hair beyond the edge but mostly off the mesh along the
    normal) it wins, and ``meta["trim"]["reclassified"]`` counts such nodes. Nodes within
    ``4 max(1e-6 R, 1e-6 diagonal)`` of the boundary count as on it (inside), and for the
    topology only are nudged inward by twice that, so a boundary through a node or along a rod is
    not a special case.

    Crossings. A rod crosses a boundary segment where the segment passes through the plane
    containing the rod and the surface normal, within the rod's span (half-open segment ends, so a
    polyline vertex on that plane counts once or not at all). The crossing point is on the
    boundary polyline. A rod may cross several times (a rod cutting off a square's corner with
    both ends outside keeps its middle piece; a rod with both ends inside that dips across a
    hole's corner loses its middle piece). Where the count disagrees with the end classes (round
    off), the crossing nearest a rod end is dropped or one just past the end added; with none at
    hand the crossing is found by bisection and snapped to the polyline.

    Faces. The boundary loops keep the surface on their left, so a loop piece inside a face runs
    from where it enters the face to where it leaves; walking the face outline counter-clockwise
    from each exit to the next entry, then along the loop piece (its corner nodes) to its exit,
    gives the inside polygon(s) of the face, counter-clockwise. A face whose loop pieces do not
    pair up (an inconsistency, not expected) falls back to the polygon of its inside nodes and
    crossings in outline order, counted in ``repaired_faces``. A hole smaller than a face, lying
    inside it without crossing its rods, is not cut out.

    A clipped polygon stays one polygon, the panel as built: its sides are the inside pieces of
    the face's rods and boundary rods, so every face side is a rod and no diagonal is invented. It
    is kept when it can be triangulated (a simple polygon of positive area; the triangles, for the
    best worst triangle by dynamic programming over the diagonals, serve only that test and
    merging's fold checks).

    Merging. Pairs closer than ``merge * R`` with a boundary node, along a rod or across a
    clipped polygon (a corner node beside an inside node), are contracted, shortest first: an
    inside node snaps onto the boundary node (it keeps its index, lattice and round and becomes
    a boundary node); two boundary nodes merge at their midpoint snapped onto the boundary, or at
    the corner when one is a corner node (corners never move). Faces that collapse are dropped.
    A contraction that would fold a face is skipped (counted in ``short_rods``; this happens
    beside concave corners, rarely), except where the fold is a rod now cutting across a concave
    corner: that rod goes (``removed_rods``) and its two faces become one polygon. A face that
    a merge flattens onto the boundary (a sliver between boundary nodes) goes, with the chord it
    hung from; the boundary then runs along its other sides. Duplicate rods are merged (a rod
    along the boundary is a boundary rod). Short rods between two inside nodes are the growth's
    and are left alone.

    Only the band near the boundary is worked on (``band.select_band``: the nodes within
    ``band.TRIM_BAND`` R of it or not proven inside, with every rod and face touching them); the
    interior beyond passes through as it is, so trimming costs what the boundary holds.
    """
    return _trim(grid, surface, merge, corner_angle, band=True)


def _trim_all(grid, surface, *, merge: float = 0.3, corner_angle: float = CORNER_ANGLE):
    """:func:`trim` working on every node, rod and face of the grid, no band: kept only as the
    reference the band is held to, the same output bit for bit (tests/boundary/test_trim_band.py)
    and the baseline of benchmarks/trim_speed.py."""
    return _trim(grid, surface, merge, corner_angle, band=False)


def _trim(grid, surface, merge, corner_angle: float, *, band: bool):
    """:func:`trim`, on the band near the boundary or (``band`` False) on the whole grid."""
    merge = _check_merge(merge)
    surface = getattr(surface, "core", surface)  # an extended surface is trimmed at its core
    if not surface.boundary_loops:
        return grid
    R = float(grid.R)
    lattice_faces = len(grid.faces)
    full = _with_seam_faces(grid)
    loops = boundary_loops(surface, corner_angle, CORNER_WINDOW * R)
    tol = Tolerances.of(surface, R)
    if band:
        bounds = node_bounds(full.nodes, surface, R, tol)
        part = select_band(full.nodes, full.rods, full.faces, bounds, R, tol, surface.device)
        inner, hints = Interior(full, part.nodes, part.rods, part.faces), part.bounds
    else:
        inner, hints = Interior.none(full), None
    cut = _cut(_sub_grid(inner), surface, loops, R, tol, merge, hints)
    return assemble(grid, cut, inner, loops, tol, merge, lattice_faces)


def _sub_grid(inner: Interior):
    """The grid of the sub-grid's nodes, rods and faces (its node ids: the input indices)."""
    g = inner.grid
    if len(inner.nodes) == len(g.nodes) and len(inner.rods) == len(g.rods) and len(inner.faces) == len(g.faces):
        return g
    local = np.full(len(g.nodes), -1, dtype=np.int64)
    local[inner.nodes] = np.arange(len(inner.nodes))
    faces = local[g.faces[inner.faces]].reshape(-1, g.faces.shape[1])
    return Grid(nodes=g.nodes[inner.nodes], rods=local[g.rods[inner.rods]], faces=faces, R=g.R,
                rod_rest=g.rod_rest[inner.rods], lattice=g.lattice[inner.nodes], rounds=g.rounds[inner.nodes],
                boundary_rods=g.boundary_rods[inner.rods], method=g.method, node_ids=inner.nodes)


def _cut(grid, surface, loops: BoundaryLoops, R: float, tol: Tolerances, merge: float, hints) -> CutGrid:
    """The steps of trimming on ``grid``: classify, cut, merge (``hints``: the nodes' bounds, or
    None)."""
    X = grid.nodes
    N = len(X)
    sides = classify_nodes(X, surface, loops, R, tol, reach=distance_reach(grid, X, R, tol), hints=hints)
    edges = edge_table(grid, X, sides, loops, R)
    hits = find_crossings(edges, sides, surface, loops, R, tol)
    pieces = loop_pieces(hits, loops, N)
    nodes = node_table(grid, X, sides, edges, hits, pieces, loops)
    faces = clip_faces(edges, sides.inside, hits, pieces, X)
    rods, rests, flags, plain = cut_rods(edges, sides.inside, hits, pieces, N, R)
    merger = Merge(nodes, faces, rods, flags, _unit_face_normals(X, edges.faces), loops,
                   max(merge * R, tol.coincident), tol.area, edges.width)
    merger.run()
    return CutGrid(merger=merger, sides=sides, edges=edges, rests=rests, plain=plain, repaired=faces.repaired,
                   unmatched=pieces.unmatched)


def _with_seam_faces(grid):
    """``grid`` with its seam triangles after its faces, so they are cut like the others; in a quad
    grid a triangle (a, b, c) rides as the quad (a, b, c, c), whose fourth side has no length."""
    seams = getattr(grid, "seam_faces", None)
    if seams is None or not len(seams):
        return grid
    width = grid.faces.shape[1]
    padded = np.concatenate([seams, np.repeat(seams[:, -1:], width - 3, axis=1)], axis=1)
    return dataclasses.replace(grid, faces=np.concatenate([grid.faces, padded]), seam_faces=None)


def _unit_face_normals(X, faces):
    """(F, 3) unit Newell normals of the faces, or None without faces."""
    if not len(faces):
        return None
    n = newell_vectors(X[faces])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
