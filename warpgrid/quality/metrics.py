"""The paper's grid quality indices (section 2.4, Tables 1-7), for the whole grid and its interior.

``evaluate(grid, surface)`` measures a grid the way the paper's tables do:

- rod lengths: count, total, mean, min, max, the standard deviation alpha_l (eq. 11, population)
  and the equivalent standard deviation alpha' = alpha_l / mean (eq. 12);
- shape quality: Qt of triangles (eq. 13) or Qq of quads (eq. 14), mean and standard deviation,
  and for quads the planarity (diagonal-line distance / mean side);
- the share of rods within each tolerance mu of their target length (Tables 2 and 4);
- the share of nodes with the regular valence (6 in a triangle grid, 4 in a quad grid).

Each figure comes twice, as in the paper's tables: for the full grid and, in the paper's
parentheses, for the interior, which leaves out the faces near the boundary (where the paper
trims and extends by hand). The heavy per-rod and per-face work runs in the Warp kernels of
``warpgrid.kernels.quality``; reductions are numpy (``warpgrid.quality.figures``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from .. import checks
from ..errors import GridError
from ..kernels import quality as _kernels
from .coverage import coverage, grid_triangles
from .figures import QualityFigures, QualityReport, selection_figures

__all__ = ["evaluate", "quad_quality", "rod_lengths", "triangle_quality"]

# The interior leaves out the faces with a node closer to the boundary than this many R (the
# paper's parentheses exclude "the rods near the boundary": one rod length is the band the paper
# trims and extends by hand).
INTERIOR_MARGIN = 1.0

_REGULAR_VALENCE = {3: 6, 4: 4}
_FACE_KIND = {3: "triangle", 4: "quad"}
_FACE_WIDTHS = (3, 4)


# ---- kernel wrappers (numpy in, numpy out) ------------------------------------------------------


def _points(nodes: np.ndarray, device) -> wp.array:
    return wp.array(np.ascontiguousarray(nodes), dtype=wp.vec3d, device=device)


def _launch(kernel, dim: int, inputs: list, outputs: int, device) -> list[np.ndarray]:
    """Run ``kernel`` over ``dim`` threads into ``outputs`` fresh float64 arrays; their numpy copies."""
    arrays = [wp.empty(dim, dtype=wp.float64, device=device) for _ in range(outputs)]
    wp.launch(kernel, dim=dim, inputs=inputs, outputs=arrays, device=device)
    # on the CPU device .numpy() is a view of Warp's buffer: copy so the result owns its memory
    return [a.numpy().copy() for a in arrays]


def _rod_lengths(points: wp.array, rods: np.ndarray, device) -> np.ndarray:
    if len(rods) == 0:
        return np.zeros(0)
    rods_wp = wp.array(rods, dtype=wp.vec2i, device=device)
    return _launch(_kernels.rod_length_kernel, len(rods), [points, rods_wp], 1, device)[0]


def _face_quality(points: wp.array, faces: np.ndarray, device) -> tuple[np.ndarray, np.ndarray]:
    """(shape quality, extra) of each face: (Qt, area) of triangles, (Qq, planarity) of quads."""
    if len(faces) == 0:
        return np.zeros(0), np.zeros(0)
    faces_wp = wp.array(faces, dtype=wp.int32, device=device)
    quality, extra = _launch(_kernels.face_quality_kernel, len(faces), [points, faces_wp], 2, device)
    return quality, extra


def _edge_distance(points: wp.array, count: int, edges: np.ndarray, device) -> np.ndarray:
    if count == 0:
        return np.zeros(0)
    if len(edges) == 0:
        return np.full(count, np.inf)
    edges_wp = wp.array(edges.astype(np.int32), dtype=wp.vec2i, device=device)
    return _launch(_kernels.point_edge_distance_kernel, count, [points, edges_wp, len(edges)], 1, device)[0]


def rod_lengths(grid, *, device=None) -> np.ndarray:
    """Length of every rod of a grid.

    Parameters
    ----------
    grid : Grid-like
        Needs ``nodes`` (N, 3) float [m] and ``rods`` (E, 2) int.
    device : str or wp.Device, optional
        Warp device to compute on; default ``wp.get_device()``.

    Returns
    -------
    (E,) float64
        Rod lengths [m].

    See Also
    --------
    evaluate : all quality figures of a grid.
    warpgrid.grid.rod_lengths : the same in numpy, in the nodes' own precision.
    """
    device = wp.get_device(device)
    nodes = checks.point_array(grid.nodes, "rod_lengths")
    rods = checks.index_array(grid.rods, "rods", "rod_lengths", count=len(nodes), widths=(2,))
    return _rod_lengths(_points(nodes, device), rods, device)


def triangle_quality(nodes, tris, *, device=None) -> tuple[np.ndarray, np.ndarray]:
    """Area and eq. 13 shape quality of triangles.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m].
    tris : (F, 3) int
        The three nodes (indices) of each triangle.
    device : str or wp.Device, optional
        As :func:`quad_quality`.

    Returns
    -------
    area : (F,) float64
        Triangle areas [m^2].
    qt : (F,) float64
        Qt = 4 sqrt(3) A / (l1^2 + l2^2 + l3^2): 1 equilateral, 0 degenerate.

    Examples
    --------
    >>> area, qt = triangle_quality([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> round(float(qt[0]), 4)  # right isosceles: sqrt(3) / 2
    0.866
    """
    device = wp.get_device(device)
    nodes = checks.point_array(nodes, "triangle_quality")
    tris = checks.index_array(tris, "tris", "triangle_quality", count=len(nodes), widths=(3,))
    qt, area = _face_quality(_points(nodes, device), tris, device)
    return area, qt


def quad_quality(nodes, quads, *, device=None) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 14 shape quality and planarity of quads.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m].
    quads : (F, 4) int
        Node indices of each quad ABCD, in cyclic order.
    device : str or wp.Device, optional
        Warp device to compute on; default ``wp.get_device()``.

    Returns
    -------
    qq : (F,) float64
        Qq (eq. 14): 1 for a square, 2ab / (a^2 + b^2) for an a x b rectangle, 0 for a degenerate
        or folded (concave, self-crossing) quad.
    planarity : (F,) float64
        Distance between the diagonal lines AC and BD over the mean side length; 0 when planar.
    """
    device = wp.get_device(device)
    nodes = checks.point_array(nodes, "quad_quality")
    quads = checks.index_array(quads, "quads", "quad_quality", count=len(nodes), widths=(4,))
    return _face_quality(_points(nodes, device), quads, device)



# ---- evaluate ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Measured:
    """A grid's checked arrays and its per-rod and per-face values (evaluate's working set)."""

    R: float
    tolerances: tuple
    nodes: np.ndarray  # (N, 3) float64 [m]
    points: wp.array  # the nodes on the device, wp.vec3d
    rods: np.ndarray  # (E, 2) int32
    faces: np.ndarray  # (F, 3) or (F, 4) int32
    rest: np.ndarray  # (E,) float64 target lengths [m]
    flagged: np.ndarray  # (E,) bool boundary rods
    lengths: np.ndarray  # (E,) float64 [m]
    face_q: np.ndarray  # (F,) float64 shape quality Qt or Qq
    face_extra: np.ndarray  # (F,) float64 area [m^2] (triangles) or planarity (quads)
    valence: np.ndarray  # (N,) int64 rods at each node

    @property
    def width(self) -> int:
        return self.faces.shape[1]


def _measure(grid, R, tolerances, device, where: str) -> _Measured:
    """Check the grid's arrays once and run the per-rod and per-face kernels."""
    R = getattr(grid, "R", None) if R is None else R
    if R is None:
        raise GridError(f"{where}: R is missing (grid.R is None and no R was given)")
    R = checks.positive(R, "R", where)
    tolerances = checks.lengths(tolerances, "tolerances", where)
    nodes = checks.point_array(grid.nodes, where)
    count = len(nodes)
    rods = checks.index_array(grid.rods, "rods", where, count=count, widths=(2,))
    faces = checks.index_array(getattr(grid, "faces", None), "faces", where, count=count, widths=_FACE_WIDTHS)
    e = (len(rods),)
    rest = checks.shaped(getattr(grid, "rod_rest", None), "rod_rest", where, shape=e, dtype=np.float64, fill=R)
    flagged = checks.shaped(getattr(grid, "boundary_rods", None), "boundary_rods", where, shape=e, dtype=bool,
                            fill=False)
    points = _points(nodes, device)
    lengths = _rod_lengths(points, rods, device)
    face_q, face_extra = _face_quality(points, faces, device)
    return _Measured(R=R, tolerances=tolerances, nodes=nodes, points=points, rods=rods, faces=faces, rest=rest,
                     flagged=flagged, lengths=lengths, face_q=face_q, face_extra=face_extra,
                     valence=np.bincount(rods.ravel(), minlength=count))


def _edge_keys(edges: np.ndarray, count: int) -> np.ndarray:
    """One int64 key per undirected edge (E, 2): min * count + max."""
    edges = np.sort(edges, axis=1).astype(np.int64)
    return edges[:, 0] * count + edges[:, 1]


def _open_boundary(faces: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid's open boundary, the face edges used by exactly one face.

    Returns the key of every face edge (F * k,) in face order, the open edges (B, 2) and which
    nodes (N,) bool lie on them."""
    face_edges = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    edge_keys = _edge_keys(face_edges, count)
    unique_keys, uses = np.unique(edge_keys, return_counts=True)
    open_edges = np.stack([unique_keys[uses == 1] // count, unique_keys[uses == 1] % count], axis=1)
    on_open_boundary = np.zeros(count, dtype=bool)
    on_open_boundary[open_edges.ravel()] = True
    return edge_keys, open_edges, on_open_boundary


def _boundary_distance(surface, m: _Measured, open_edges, device, where: str) -> tuple[str, np.ndarray]:
    """(reference, (N,) distance [m]) of every node to the boundary the interior is measured from:
    the surface's, or without a surface the grid's own open boundary."""
    count = len(m.nodes)
    if surface is None:
        return "grid", _edge_distance(m.points, count, open_edges, device)
    to_boundary = np.asarray(surface.distance_to_boundary(m.nodes), dtype=np.float64).reshape(-1)
    if to_boundary.shape != (count,):
        raise GridError(f"{where}: surface.distance_to_boundary returned shape {to_boundary.shape}, "
                               f"expected ({count},)")
    return "surface", to_boundary


def _rods_of_face_edges(rods: np.ndarray, edge_keys: np.ndarray, count: int) -> np.ndarray:
    """(E,) bool: the rods whose (min, max) key is among ``edge_keys``. Face edges that are not rods
    (an inconsistent grid) simply select nothing."""
    rod_keys = _edge_keys(rods, count)
    order = np.argsort(rod_keys, kind="stable")
    sorted_keys = rod_keys[order]
    slot = np.searchsorted(sorted_keys, edge_keys)
    slot_ok = slot < len(sorted_keys)
    hit = slot_ok.copy()
    hit[slot_ok] = sorted_keys[slot[slot_ok]] == edge_keys[slot_ok]
    selected = np.zeros(len(rods), dtype=bool)
    selected[order[slot[hit]]] = True
    return selected


def _interior(m: _Measured, far: np.ndarray, edge_keys, on_open_boundary):
    """(faces (F,), rods (E,), nodes (N,)) bool masks of the interior (see ``evaluate``, Notes)."""
    if len(m.faces) == 0:
        rods = far[m.rods].all(axis=1) if len(m.rods) else np.zeros(0, dtype=bool)
        return np.zeros(0, dtype=bool), rods, far.copy()
    faces = far[m.faces].all(axis=1)
    rods = _rods_of_face_edges(m.rods, edge_keys[np.repeat(faces, m.width)], len(m.nodes))
    nodes = np.zeros(len(m.nodes), dtype=bool)
    nodes[m.faces[faces].ravel()] = True
    return faces, rods, nodes & ~on_open_boundary


def _max_surface_distance(surface, nodes: np.ndarray, where: str) -> float | None:
    if surface is None or not len(nodes):
        return None
    distance = np.asarray(surface.closest_point(nodes)[1], dtype=np.float64).reshape(-1)
    if distance.shape != (len(nodes),):
        raise GridError(f"{where}: surface.closest_point returned distances of shape "
                               f"{distance.shape}, expected ({len(nodes)},)")
    return float(distance.max())


def _coverage(grid, surface, nodes, samples, device) -> float | None:
    """The coverage figure where it can be measured: a surface mesh, nodes and grid triangles."""
    if (surface is None or not samples or not len(nodes)
            or not hasattr(surface, "vertices") or not hasattr(surface, "faces")):
        return None
    if not len(grid_triangles(grid)):
        return None
    return coverage(grid, surface, samples=int(samples), device=device)


def evaluate(
    grid, surface=None, R=None, *, tolerances=(0.01, 0.03, 0.05, 0.08), device=None,
    coverage_samples: int = 20000,
) -> QualityReport:
    """Measure a grid with the paper's quality indices, for the full grid and its interior.

    Parameters
    ----------
    grid : Grid-like
        Needs ``nodes`` (N, 3) float [m], ``rods`` (E, 2) int, ``faces`` (F, 3) or (F, 4) int
        (may be empty), ``R`` float [m]; optionally ``rod_rest`` (E,) float [m], the target
        length of each rod (default R), and ``boundary_rods`` (E,) bool (default all False).
    surface : Surface-like, optional
        Needs ``distance_to_boundary(points (N, 3)) -> (N,)`` [m] (inf without a boundary) and
        ``closest_point(points) -> (closest, distance, face)``. Without it the interior is
        measured from the grid's own open boundary and ``max_surface_distance`` is None.
    R : float, optional
        The specified rod length [m]; default ``grid.R``. It sets the interior margin.
    tolerances : sequence of float, keyword-only
        The tolerances mu [m] of the rod length shares (Tables 2 and 4): a rod is within mu when
        |l - rod_rest| <= mu.
    device : str or wp.Device, keyword-only, optional
        Warp device for the kernels; default ``wp.get_device()``.
    coverage_samples : int, keyword-only
        Surface samples of the ``coverage`` figure (needs a surface with ``vertices`` and
        ``faces``, e.g. a :class:`warpgrid.Surface`); 0 skips it.

    Returns
    -------
    QualityReport
        ``report.full`` and ``report.interior`` hold the figures; ``report.table()`` prints them.

    Notes
    -----
    The interior (the paper's numbers in parentheses, "excluding the rods near the boundary"):

    - interior faces: faces all of whose nodes lie at least R from the boundary. The boundary is
      the surface's (``surface.distance_to_boundary``), or without a surface the grid's own open
      boundary: the polyline of face edges used by exactly one face, with the Euclidean distance
      from each node to its nearest segment. A surface without boundary (distance inf) makes
      every face interior;
    - interior rods: the rods along the edges of interior faces (a grid without faces: the rods
      with both nodes at least R from the boundary);
    - interior nodes: nodes of interior faces that are not on the grid's open boundary.

    The valence of a node counts its rods in the whole grid. The full grid's valence share is
    over the nodes of all faces that are not on the open boundary, whose valence is naturally
    lower.

    Raises
    ------
    ValueError
        R <= 0 or missing, nodes not (N, 3) or not finite, rods or faces of the wrong shape or
        indexing outside the nodes, rod_rest or boundary_rods not (E,), a negative tolerance, or
        a surface answer of the wrong shape.

    Examples
    --------
    >>> report = evaluate(grid, surface)                      # doctest: +SKIP
    >>> print(report)                                         # doctest: +SKIP
    >>> report.interior.alpha_prime, report.full.tolerance_shares[0.01]  # doctest: +SKIP
    """
    where = "evaluate"
    where = "evaluate"
    device = wp.get_device(device)
    m = _measure(grid, R, tolerances, device, where)
    edge_keys, open_edges, on_open_boundary = _open_boundary(m.faces, len(m.nodes))
    reference, to_boundary = _boundary_distance(surface, m, open_edges, device, where)
    interior_faces, interior_rods, interior_nodes = _interior(
        m, to_boundary >= INTERIOR_MARGIN * m.R, edge_keys, on_open_boundary)
    in_face = np.zeros(len(m.nodes), dtype=bool)
    in_face[m.faces.ravel()] = True
    has_faces = len(m.faces) > 0
    regular = _REGULAR_VALENCE[m.width] if has_faces else None

    def figures(rod_mask, face_mask, node_mask, valence_mask) -> QualityFigures:
        return selection_figures(
            m.lengths[rod_mask], m.rest[rod_mask], int(node_mask.sum()), m.face_q[face_mask],
            m.face_extra[face_mask], m.width, m.valence[valence_mask], regular, m.tolerances,
        )

    full = figures(np.ones(len(m.rods), dtype=bool), np.ones(len(m.faces), dtype=bool),
                   np.ones(len(m.nodes), dtype=bool), in_face & ~on_open_boundary)
    boundary_lengths = m.lengths[m.flagged]
    return QualityReport(
        R=m.R,
        face_kind=_FACE_KIND[m.width] if has_faces else None,
        tolerances=m.tolerances,
        interior_reference=reference,
        full=full,
        interior=figures(interior_rods, interior_faces, interior_nodes, interior_nodes),
        max_surface_distance=_max_surface_distance(surface, m.nodes, where),
        boundary_rods=int(m.flagged.sum()),
        boundary_rod_min=float(boundary_lengths.min()) if len(boundary_lengths) else None,
        boundary_rod_max=float(boundary_lengths.max()) if len(boundary_lengths) else None,
        coverage=_coverage(grid, surface, m.nodes, coverage_samples, device),
    )
