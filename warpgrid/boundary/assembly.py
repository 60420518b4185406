"""The trimmed Grid from a merged cut grid: final polygons and rods, unused nodes dropped, nodes
renumbered, ``meta["trim"]``; and the splice of the interior trimming did not touch.

Trimming may run on a sub-grid (``band.select_band``: the band near the boundary with every rod and
face touching it); the rest of the grid, its *interior*, is inside and untouched. The output is the
one the whole grid gives: the interior nodes keep their places among the input nodes, the interior
faces theirs among the faces (input order), and the interior rods theirs among the uncut inside
rods, which come first and in edge order (by their ends' indices) before the cut pieces and
boundary rods.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..geometry.vectors import norms
from ..grid import Grid
from .classify import BoundaryLoops, NodeSides, Tolerances
from .cut import Edges
from .faces import dedupe, is_thin, sliver_chord, splice
from .merge import Merge

__all__ = ["ALONG_GAP", "DROPPED_AREA", "CutGrid", "Interior", "assemble"]

ALONG_GAP = 0.1
"""A rod with both ends on the boundary and one face runs along the boundary (and becomes a
boundary rod) when its midpoint lies within this fraction of its length of the boundary: a chord
of a boundary curve sags far less, a rod across a corner far more."""

DROPPED_AREA = 1e-6
"""Times R^2: a clipped polygon that cannot be triangulated is dropped; above this area it is
counted (and warned about), below it is a zero-area remnant of a merge, dropped quietly."""


@dataclass
class CutGrid:
    """What the steps of trimming leave for the assembly, on the (sub-)grid they ran on.

    Attributes
    ----------
    merger : Merge
        The merged cut grid (nodes, polygons, rods).
    sides : NodeSides
        The classification of its input nodes.
    edges : Edges
        Its edge table (``flip``: the faces were turned).
    rests : (K,) float64
        Rest length of each of ``merger.rods`` [m].
    plain : int
        The first ``plain`` of ``merger.rods`` are the uncut inside rods, in edge order.
    repaired, unmatched : int
        Faces clipped by the fallback polygon; loop pieces without a matching face.
    """

    merger: Merge
    sides: NodeSides
    edges: Edges
    rests: np.ndarray
    plain: int
    repaired: int
    unmatched: int


@dataclass
class Interior:
    """The input grid around the sub-grid trimming ran on, and which of it that was.

    Attributes
    ----------
    grid : Grid
        The input grid, seam triangles among its faces (padded to its face width).
    nodes, rods, faces : (n,), (k,), (f,) int64
        The sub-grid's input nodes, rods and faces, ascending; the others are the interior.
    """

    grid: Grid
    nodes: np.ndarray
    rods: np.ndarray
    faces: np.ndarray

    @classmethod
    def none(cls, grid: Grid) -> Interior:
        """The sub-grid is the whole grid."""
        return cls(grid, np.arange(len(grid.nodes)), np.arange(len(grid.rods)), np.arange(len(grid.faces)))


def _edge_keys(ends, N: int) -> np.ndarray:
    """(K,) int64 ``min * N + max`` of node pairs (K, 2): the order of the edge table."""
    key = np.minimum(ends[:, 0], ends[:, 1])
    key *= max(N, 1)
    key += np.maximum(ends[:, 0], ends[:, 1])
    return key


def _rows(a, index):
    """The rows ``index`` of ``a`` (``np.take`` along axis 0: several times faster than fancy
    indexing on (K, W) arrays)."""
    return np.take(a, index, axis=0)


def assemble(grid: Grid, cut: CutGrid, inner: Interior, loops: BoundaryLoops, tol: Tolerances, merge: float,
             lattice_faces: int) -> Grid:
    """The trimmed Grid of ``grid`` from the merged cut (sub-)grid and the interior around it;
    warns about inconsistencies. Input faces from ``lattice_faces`` on are seam triangles."""
    merger, n, R = cut.merger, len(inner.nodes), float(grid.R)
    nodes, N = merger.nodes, len(grid.nodes)
    final = merger.union.roots().copy()
    block, kept, slivers = _final_polygons(merger, final)
    chords = _drop_slivers(kept, slivers, nodes.pos, len(nodes))
    whole_faces, outlines, dropped_faces = _clipped_polygons(kept, nodes.pos, merger.triangulate, R)
    whole_faces, source = _whole_faces(merger.faces.whole, block, whole_faces)
    face_index = inner.faces[np.asarray(merger.faces.regular, dtype=np.int64).reshape(-1)[source]]
    rods, rests, flags, gone, index = _final_rods(merger, final, cut.rests, chords, whole_faces, outlines, loops,
                                                  tol)
    short_rods = _short_rods(rods, nodes, merge * R)
    used = _used_nodes(rods, whole_faces, outlines, cut.sides.inside, final, n)
    lift = np.concatenate([inner.nodes, N + np.arange(len(nodes) - n)])  # sub-grid node -> cut grid node
    used_all = np.ones(N + len(nodes) - n, dtype=bool)
    used_all[lift] = used
    new_index = np.full(len(used_all), -1, dtype=np.int64)
    new_index[used_all] = np.arange(int(used_all.sum()))
    out_rods, out_rest, out_flag = _all_rods(inner, new_index, lift, merger.rods, index < cut.plain, index,
                                             rods, rests, flags, R)
    to_out = new_index[lift]
    out_faces, out_seams = _all_faces(inner, new_index, to_out[whole_faces], face_index, cut.edges.flip,
                                      lattice_faces)
    out_panels = [to_out[ids] for ids in outlines]
    if cut.edges.flip:
        out_panels = [ids[::-1] for ids in out_panels]
    if cut.repaired or dropped_faces or cut.unmatched:
        warnings.warn(
            f"trim: {cut.repaired} faces clipped by the fallback polygon, {dropped_faces} dropped as "
            f"invalid, {cut.unmatched} loop pieces without a matching face",
            stacklevel=4,
        )
    meta = dict(grid.meta)
    meta["trim"] = {
        "merge": merge,
        "boundary_nodes": int(np.count_nonzero(nodes.bnd[used])),
        "merged": int(merger.merged),
        "dropped_nodes": int(N - np.count_nonzero(used_all[:N])),
        "corner_nodes": int(np.count_nonzero(nodes.is_corner[used])),
        "boundary_faces": len(out_panels),
        "seam_faces": len(out_seams),
        "short_rods": short_rods,
        "removed_rods": int(np.count_nonzero(merger.removed)) + gone,
        "repaired_faces": int(cut.repaired),
        "reclassified": cut.sides.reclassified,
    }
    pos = np.concatenate([grid.nodes, nodes.pos[n:]])
    pos[inner.nodes] = nodes.pos[:n]  # merging moves input nodes of the sub-grid only
    kept = np.flatnonzero(used_all)
    return Grid(nodes=_rows(pos, kept), rods=out_rods, faces=out_faces, R=grid.R, rod_rest=out_rest,
                lattice=_rows(np.concatenate([grid.lattice, nodes.lattice[n:]]), kept),
                rounds=np.concatenate([grid.rounds, nodes.rounds[n:]])[kept], boundary_rods=out_flag,
                method=grid.method, meta=meta, boundary_faces=out_panels, seam_faces=out_seams,
                node_ids=_node_ids(grid.node_ids, used_all, N))


def _all_rods(inner: Interior, new_index, lift, cut_rods, plain, index, rods, rests, flags, R: float):
    """The output rods: the sub-grid's final ``rods`` (sub-grid ids; ``index`` into ``cut_rods``,
    ``plain`` where that is an uncut inside rod) merged once each, and the interior rods (each edge
    once: the first rod's ends and rest, a boundary rod if any is) in their places among the uncut
    inside rods.

    The interior is most of a large grid: its rods are found by one stable sort of all the keys (the
    sub-grid's last) and gathered once each, straight into the output (few large temporaries)."""
    g = inner.grid
    sub_rods, sub_rest, sub_flag, first = _unique_rods(new_index[lift][rods], rests, flags, R, len(new_index))
    k = int(np.count_nonzero(plain[first]))  # those first met among the uncut inside rods come first
    edge_key = _edge_keys(lift[cut_rods[index[first[:k]]]], len(g.nodes))
    key = _edge_keys(g.rods, len(g.nodes))
    key[inner.rods] = np.iinfo(np.int64).max
    far = np.argsort(key, kind="stable")[: len(g.rods) - len(inner.rods)]  # interior rods in edge order
    if not len(far):  # no interior: the sub-grid's rods are all
        return sub_rods, sub_rest, sub_flag
    key = key[far]
    flag = g.boundary_rods[far]
    head = np.ones(len(key), dtype=bool)
    head[1:] = key[1:] != key[:-1]
    if not head.all():  # an edge with several rods: the first one's, a boundary rod if any is
        starts = np.flatnonzero(head)
        flag = np.logical_or.reduceat(flag, starts)
        far, key = far[starts], key[starts]
    at_sub = np.concatenate([np.searchsorted(key, edge_key) + np.arange(k), len(far) + np.arange(k, len(sub_rods))])
    is_far = np.ones(len(far) + len(sub_rods), dtype=bool)
    is_far[at_sub] = False
    source = np.zeros(len(is_far), dtype=np.int64)  # the input rod of each output rod (0 for a sub-grid one)
    source[is_far] = far
    out_flag = np.zeros(len(is_far), dtype=bool)
    out_flag[is_far] = flag
    out_rods = np.take(new_index, _rows(g.rods, source))
    out_rest = np.take(g.rod_rest, source)
    out_rest[out_flag] = R
    out_rods[at_sub], out_rest[at_sub], out_flag[at_sub] = sub_rods, sub_rest, sub_flag
    return out_rods, out_rest, out_flag


def _all_faces(inner: Interior, new_index, sub_faces, face_index, flip: bool, lattice_faces: int):
    """The output faces and seam triangles: the sub-grid's whole faces ``sub_faces`` (output ids,
    wound as its edge table turned them; input faces ``face_index``, ascending) and the interior
    faces, in input order (so the seam triangles, input faces from ``lattice_faces`` on, last)."""
    g = inner.grid
    if flip:
        sub_faces = sub_faces[:, ::-1]
    kept = np.ones(len(g.faces), dtype=bool)
    kept[inner.faces] = False
    kept[face_index] = True
    source = np.flatnonzero(kept)  # the input face of each output face
    faces = np.take(new_index, _rows(g.faces, source))
    faces[np.searchsorted(source, face_index)] = sub_faces.reshape(-1, g.faces.shape[1])
    seams = int(np.searchsorted(source, lattice_faces))
    return faces[:seams], faces[seams:, :3]


def _node_ids(ids, used, N: int):
    """(M',) the stable ids of the used nodes: an input node keeps its id, a node the trimming
    added (index N and up in the cut grid) gets the next free one, in index order."""
    cut = np.concatenate([ids, ids.max(initial=-1) + 1 + np.arange(len(used) - N, dtype=np.int64)])
    return cut[used]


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
        if bnd[ids].all() and is_thin(ids, pos, merger.triangulate.area(ids, pos, merger.ref_normal(p))):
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
            dropped += int(abs(triangulate.area(ids, pos, normal)) > DROPPED_AREA * R * R)  # zero-area: quietly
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
    along the boundary flagged. Returns (rods, rests, flags, chord rods removed, the index of each
    into ``merger.rods``)."""
    pos, bnd, M = merger.nodes.pos, merger.nodes.bnd, len(merger.nodes)
    rods = final[merger.rods]
    index = np.flatnonzero((rods[:, 0] != rods[:, 1]) & ~merger.removed)
    rods, rests, flags = rods[index], rests[index], merger.flags[index]
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    gone = np.isin(key, np.array(sorted(chords), dtype=np.int64))
    rods, rests, flags, key, index = rods[~gone], rests[~gone], flags[~gone], key[~gone], index[~gone]
    uses = _side_uses(whole_faces, outlines, key, M)
    # a rod with one face and both ends on the boundary, running along it, is a boundary rod
    # (a lattice rod on the boundary line, the sides of a dropped sliver)
    along = np.flatnonzero((uses == 1) & bnd[rods[:, 0]] & bnd[rods[:, 1]] & ~flags)
    if len(along):
        ends = pos[rods[along]]
        gap = loops.nearest(ends.mean(axis=1))[0]
        flags[along[gap <= ALONG_GAP * norms(ends[:, 1] - ends[:, 0]) + tol.on]] = True
    return rods, rests, flags, int(np.count_nonzero(gone)), index


def _short_rods(rods, nodes, limit: float) -> int:
    """Distinct rods at a boundary node shorter than ``limit`` [m]."""
    M = len(nodes)
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    _, once = np.unique(key, return_index=True)
    length = norms(nodes.pos[rods[once, 1]] - nodes.pos[rods[once, 0]])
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
    is one (then its rest is R); and the position of each one's first appearance."""
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    inv = inv.ravel()
    flag = np.zeros(len(first), dtype=bool)
    np.logical_or.at(flag, inv, flags)
    out_rods = rods[first]
    out_rest = np.where(flag, R, rests[first])
    order = np.argsort(first, kind="stable")
    return out_rods[order], out_rest[order], flag[order], first[order]
