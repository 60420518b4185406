"""Trimming a grid grown on an extended surface at the true boundary: :func:`trim`, the
orchestration of classify, cut and merge, and the assembly of the trimmed grid."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..errors import GridError
from ..grid import Grid
from .classify import CORNER_ANGLE, CORNER_WINDOW, BoundaryLoops, Tolerances, classify_nodes
from .cut import clip_faces, cut_rods, distance_reach, edge_table, find_crossings, loop_pieces, node_table
from .faces import dedupe, is_thin, project, sliver_chord, splice
from .merge import Merge

__all__ = ["trim"]

ALONG_GAP = 0.1
"""A rod with both ends on the boundary and one face runs along the boundary (and becomes a
boundary rod) when its midpoint lies within this fraction of its length of the boundary: a chord
of a boundary curve sags far less, a rod across a corner far more."""

DROPPED_AREA = 1e-6
"""Times R^2: a clipped polygon that cannot be triangulated is dropped; above this area it is
counted (and warned about), below it is a zero-area remnant of a merge, dropped quietly."""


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
    """
    merge = _check_merge(merge)
    surface = getattr(surface, "core", surface)  # an extended surface is trimmed at its core
    if not surface.boundary_loops:
        return grid
    R = float(grid.R)
    X = np.asarray(grid.nodes, dtype=np.float64)
    N = len(X)
    lattice_faces = len(grid.faces)
    grid = _with_seam_faces(grid)
    loops = BoundaryLoops.of(surface, corner_angle, CORNER_WINDOW * R)
    tol = Tolerances.of(surface, R)

    sides = classify_nodes(X, surface, loops, R, tol, reach=distance_reach(grid, X, R, tol))
    edges = edge_table(grid, X, sides, loops, R)
    hits = find_crossings(edges, sides, surface, loops, R, tol)
    pieces = loop_pieces(hits, loops, N)
    nodes = node_table(grid, X, sides, edges, hits, pieces, loops)
    faces = clip_faces(edges, sides.inside, hits, pieces, X)
    rods, rests, flags = cut_rods(edges, sides.inside, hits, pieces, N, R)

    merger = Merge(nodes, faces, rods, flags, _unit_face_normals(X, edges.faces), loops,
                   max(merge * R, tol.coincident), tol.area, edges.width)
    merger.run()
    return _assemble(grid, merger, sides, edges, faces.repaired, pieces.unmatched, rests, loops, tol, merge,
                     lattice_faces)


def _with_seam_faces(grid):
    """``grid`` with its seam triangles after its faces, so they are cut like the others; in a quad
    grid a triangle (a, b, c) rides as the quad (a, b, c, c), whose fourth side has no length."""
    seams = getattr(grid, "seam_faces", None)
    if seams is None or not len(seams):
        return grid
    width = grid.faces.shape[1]
    padded = np.concatenate([seams, np.repeat(seams[:, -1:], width - 3, axis=1)], axis=1)
    return dataclasses.replace(grid, faces=np.concatenate([grid.faces, padded]), seam_faces=None)


# ---- assembly -------------------------------------------------------------------------------------


def _assemble(grid, merger: Merge, sides, edges, repaired: int, unmatched: int, rests, loops: BoundaryLoops,
              tol: Tolerances, merge: float, lattice_faces: int):
    """The trimmed Grid from the merged cut grid: final polygons and rods, unused nodes dropped,
    nodes renumbered, ``meta["trim"]``; warns about inconsistencies. Input faces from
    ``lattice_faces`` on are seam triangles."""
    nodes, N, R = merger.nodes, len(sides.inside), float(grid.R)
    final = merger.union.roots().copy()
    block, kept, slivers = _final_polygons(merger, final)
    chords = _drop_slivers(kept, slivers, nodes.pos, len(nodes))
    whole_faces, outlines, dropped_faces = _clipped_polygons(kept, nodes.pos, merger.triangulate, R)
    whole_faces, source = _whole_faces(merger.faces.whole, block, whole_faces)
    seam = np.asarray(merger.faces.regular, dtype=np.int64).reshape(-1)[source] >= lattice_faces
    rods, rests, flags, gone = _final_rods(merger, final, rests, chords, whole_faces, outlines, loops, tol)
    short_rods = _short_rods(rods, nodes, merge * R)
    used = _used_nodes(rods, whole_faces, outlines, sides.inside, final, N)
    new_index = np.full(len(nodes), -1, dtype=np.int64)
    new_index[used] = np.arange(int(used.sum()))
    out_rods, out_rest, out_flag = _unique_rods(new_index[rods], rests, flags, R, len(nodes))
    out_faces = new_index[whole_faces]
    out_panels = [new_index[ids] for ids in outlines]
    if edges.flip:
        out_faces, out_panels = out_faces[:, ::-1], [ids[::-1] for ids in out_panels]
    out_faces, out_seams = out_faces[~seam], out_faces[seam][:, :3]
    if repaired or dropped_faces or unmatched:
        warnings.warn(
            f"trim: {repaired} faces clipped by the fallback polygon, {dropped_faces} dropped as "
            f"invalid, {unmatched} loop pieces without a matching face",
            stacklevel=3,
        )
    meta = dict(grid.meta)
    meta["trim"] = {
        "merge": merge,
        "boundary_nodes": int(np.count_nonzero(nodes.bnd[used])),
        "merged": int(merger.merged),
        "dropped_nodes": int(N - np.count_nonzero(used[:N])),
        "corner_nodes": int(np.count_nonzero(nodes.is_corner[used])),
        "boundary_faces": len(out_panels),
        "seam_faces": len(out_seams),
        "short_rods": short_rods,
        "removed_rods": int(np.count_nonzero(merger.removed)) + gone,
        "repaired_faces": int(repaired),
        "reclassified": sides.reclassified,
    }
    return Grid(nodes=nodes.pos[used], rods=out_rods, faces=out_faces, R=grid.R, rod_rest=out_rest,
                lattice=nodes.lattice[used], rounds=nodes.rounds[used], boundary_rods=out_flag,
                method=grid.method, meta=meta, boundary_faces=out_panels, seam_faces=out_seams,
                node_ids=_node_ids(grid.node_ids, used, N))


def _node_ids(ids, used, N: int):
    """(M',) the stable ids of the used nodes: an input node keeps its id, a node the trimming
    added (index N and up in the cut grid) gets the next free one, in index order."""
    cut = np.concatenate([ids, ids.max(initial=-1) + 1 + np.arange(len(used) - N, dtype=np.int64)])
    return cut[used]


def _unit_face_normals(X, faces):
    """(F, 3) unit Newell normals of the faces, or None without faces."""
    if not len(faces):
        return None
    pf = X[faces]
    n = np.cross(pf, np.roll(pf, -1, axis=1)).sum(axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _final_polygons(merger: Merge, final):
    """The polygons at the end, in final node ids.

    Returns
    -------
    block : (B,) int64
        The whole faces no merge touched and without a boundary node, as polygon indices (their
        nodes are their faces' rows: a merge changes every live polygon at the node it merges away).
    kept : dict
        Polygon index -> [ids, normal, whole] for the others that stay, in polygon order.
    slivers : list of list of int
        Slivers between boundary nodes.
    """
    faces, pos, bnd = merger.faces, merger.nodes.pos, merger.nodes.bnd
    W = faces.n_whole
    touched = np.zeros(W, dtype=bool)
    touched[[p for p in merger.touched if p < W]] = True
    plain = ~touched & ~bnd[faces.whole].any(axis=1)
    kept, slivers = {}, []
    for p in np.flatnonzero(~plain).tolist() + list(range(W, len(faces.polys))):
        if not merger.alive[p]:
            continue
        ids = dedupe([int(final[w]) for w in faces.polys[p]])
        if faces.regular[p] >= 0 and len(ids) == merger.width:
            kept[p] = [ids, merger.ref_normal(p), True]
            continue
        if len(ids) < 3:
            continue
        if bnd[ids].all() and is_thin(ids, pos, project(ids, pos, merger.ref_normal(p))[1]):
            slivers.append(ids)
        else:
            kept[p] = [ids, merger.ref_normal(p), False]
    return np.flatnonzero(plain), kept, slivers


def _drop_slivers(kept: dict, slivers, pos, M: int) -> set:
    """Slivers between boundary chords (an inside node snapped onto the boundary between two
    boundary nodes, or moved along it): the boundary now runs along their path, not their chord.
    The chords go (returned as keys ``min * M + max``); the face across a chord, if any, takes the
    path in (``kept`` changes in place; a chord joins boundary nodes, so that face is in it)."""
    chords = set()
    side_of = {}
    for p, (ids, _, _) in kept.items():
        for i in range(len(ids)):
            side_of[ids[i], ids[(i + 1) % len(ids)]] = p
    for ids in slivers:
        i = sliver_chord(ids, pos)
        if i is None or i < 0:
            continue
        a, b = ids[i], ids[(i + 1) % len(ids)]
        chords.add(min(a, b) * M + max(a, b))
        p = side_of.get((b, a))
        if p is not None:
            union = splice(kept[p][0], kept[p][0].index(b), ids[i + 1 :] + ids[: i + 1])
            if union is not None and len(set(union)) == len(union):
                kept[p] = [union, kept[p][1], False]
                for j in range(len(union)):
                    side_of[union[j], union[(j + 1) % len(union)]] = p
    return chords


def _clipped_polygons(kept: dict, pos, triangulate, R: float):
    """The kept polygons: whole faces as {polygon: ids}, the outlines of the clipped ones (each a
    list of node ids, a panel as built) and the count of clipped polygons dropped as invalid (above
    ``DROPPED_AREA``). A clipped polygon is valid when it triangulates (simple, counter-clockwise,
    of positive area); its triangles only test that, the panel stays one polygon."""
    whole_faces, outlines, dropped = {}, [], 0
    for p, (ids, normal, whole) in kept.items():
        if whole:
            whole_faces[p] = ids
        elif triangulate(ids, pos, normal) is not None:
            outlines.append(ids)
        else:
            dropped += int(abs(project(ids, pos, normal)[1]) > DROPPED_AREA * R * R)  # zero-area ones quietly
    return whole_faces, outlines, dropped


def _whole_faces(rows, block, kept_whole: dict):
    """(F', width) the whole faces in polygon order: the untouched ``block`` (rows of ``rows``)
    and the kept ones; and (F',) their polygon indices."""
    p = np.concatenate([block, np.array(list(kept_whole), dtype=np.int64)])
    kept_rows = np.array(list(kept_whole.values()), dtype=np.int64).reshape(-1, rows.shape[1])
    order = np.argsort(p, kind="stable")
    return np.concatenate([rows[block], kept_rows])[order], p[order]


def _side_uses(whole_faces, outlines, key, M: int):
    """(K,) how many faces (whole faces (F, width), clipped outlines) have the rods ``key``
    (``min * M + max``) as a side."""
    a, b = whole_faces, np.roll(whole_faces, -1, axis=1)
    sides = [(np.minimum(a, b) * M + np.maximum(a, b)).ravel()]
    sides.append(np.array([min(x, y) * M + max(x, y) for ids in outlines
                           for x, y in zip(ids, ids[1:] + ids[:1], strict=True)], dtype=np.int64))
    side_keys, side_uses = np.unique(np.concatenate(sides), return_counts=True)
    if not len(side_keys):
        return np.zeros(len(key), np.int64)
    slot = np.clip(np.searchsorted(side_keys, key), 0, len(side_keys) - 1)
    return np.where(side_keys[slot] == key, side_uses[slot], 0)


def _final_rods(merger: Merge, final, rests, chords, whole_faces, outlines, loops: BoundaryLoops,
                tol: Tolerances):
    """The rods in final node ids without collapsed, removed and sliver-chord ones; rods running
    along the boundary flagged. Returns (rods, rests, flags, chord rods removed)."""
    pos, bnd, M = merger.nodes.pos, merger.nodes.bnd, len(merger.nodes)
    rods = final[merger.rods]
    live = (rods[:, 0] != rods[:, 1]) & ~merger.removed
    rods, rests, flags = rods[live], rests[live], merger.flags[live]
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    gone = np.isin(key, np.array(sorted(chords), dtype=np.int64))
    rods, rests, flags, key = rods[~gone], rests[~gone], flags[~gone], key[~gone]
    uses = _side_uses(whole_faces, outlines, key, M)
    # a rod with one face and both ends on the boundary, running along it, is a boundary rod
    # (a lattice rod on the boundary line, the sides of a dropped sliver)
    along = np.flatnonzero((uses == 1) & bnd[rods[:, 0]] & bnd[rods[:, 1]] & ~flags)
    if len(along):
        ends = pos[rods[along]]
        gap = loops.nearest(ends.mean(axis=1))[0]
        flags[along[gap <= ALONG_GAP * np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1) + tol.on]] = True
    return rods, rests, flags, int(np.count_nonzero(gone))


def _short_rods(rods, nodes, limit: float) -> int:
    """Distinct rods at a boundary node shorter than ``limit`` [m]."""
    M = len(nodes)
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    _, once = np.unique(key, return_index=True)
    length = np.linalg.norm(nodes.pos[rods[once, 1]] - nodes.pos[rods[once, 0]], axis=1)
    return int(np.count_nonzero((length < limit) & (nodes.bnd[rods[once, 0]] | nodes.bnd[rods[once, 1]])))


def _used_nodes(rods, whole_faces, outlines, cls, final, N: int):
    """(M,) bool: the surviving nodes of a rod or face, and the inside input nodes."""
    M = len(final)
    used = np.zeros(M, dtype=bool)
    used[rods.ravel()] = True
    used[whole_faces.ravel()] = True
    used[[i for ids in outlines for i in ids]] = True
    used[:N] |= cls & (final[:N] == np.arange(N))
    used &= final == np.arange(M)
    return used


def _unique_rods(rods, rests, flags, R: float, M: int):
    """Duplicate rods merged: one each, in order of first appearance, a boundary rod if any copy
    is one (then its rest is R)."""
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    inv = inv.ravel()
    flag = np.zeros(len(first), dtype=bool)
    np.logical_or.at(flag, inv, flags)
    out_rods = rods[first]
    out_rest = np.where(flag, R, rests[first])
    order = np.argsort(first, kind="stable")
    return out_rods[order], out_rest[order], flag[order]
