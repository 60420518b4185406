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
``warpgrid.kernels.quality``; reductions are numpy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .kernels import coverage as _coverage_kernels
from .kernels import quality as _kernels

__all__ = [
    "QualityFigures",
    "QualityReport",
    "coverage",
    "evaluate",
    "quad_quality",
    "rod_lengths",
    "triangle_quality",
]

# A rod counts as within mu when |l - rest| <= mu + this slack [m]: a nanometre, far below any
# fabrication tolerance, so a rod built exactly mu off is not lost to float rounding.
TOLERANCE_SLACK = 1.0e-9

_REGULAR_VALENCE = {3: 6, 4: 4}
_FACE_KIND = {3: "triangle", 4: "quad"}


# ---- result types ------------------------------------------------------------------------------


@dataclass(frozen=True)
class QualityFigures:
    """The quality figures of one selection of a grid (the full grid, or its interior).

    Lengths are in metres. Figures that need something the selection lacks (rods, triangles,
    quads, regular nodes) are None. Standard deviations are population ones (divide by n), as
    eq. 11.

    Attributes
    ----------
    nodes, rods, faces : int
        Counts in the selection. For the interior, ``nodes`` counts the interior nodes (see
        ``evaluate``), ``rods`` the rods of interior faces.
    total_rod_length : float
        Sum of rod lengths [m].
    rod_mean, rod_min, rod_max : float or None
        Rod length statistics [m].
    alpha_l : float or None
        Standard deviation of rod length [m], eq. 11.
    alpha_prime : float or None
        Equivalent standard deviation alpha_l / mean rod length, eq. 12 (dimensionless).
    qt_mean, qt_std : float or None
        Triangle shape quality Qt (eq. 13); None without triangles.
    qq_mean, qq_std : float or None
        Quad shape quality Qq (eq. 14); None without quads.
    planarity_mean, planarity_max : float or None
        Quad planarity (diagonal distance / mean side length); None without quads.
    tolerance_shares : dict of float -> float or None
        For each tolerance mu [m], the fraction of rods with |l - rod_rest| <= mu.
    regular_valence : int or None
        6 for a triangle grid, 4 for a quad grid, None without faces.
    regular_valence_share : float or None
        Fraction of the selection's nodes off the grid boundary that have ``regular_valence``
        rods (counted in the whole grid).
    """

    nodes: int
    rods: int
    faces: int
    total_rod_length: float
    rod_mean: float | None
    rod_min: float | None
    rod_max: float | None
    alpha_l: float | None
    alpha_prime: float | None
    qt_mean: float | None
    qt_std: float | None
    qq_mean: float | None
    qq_std: float | None
    planarity_mean: float | None
    planarity_max: float | None
    tolerance_shares: dict = field(default_factory=dict)
    regular_valence: int | None = None
    regular_valence_share: float | None = None


@dataclass(frozen=True)
class QualityReport:
    """Quality of a grid: the full grid and its interior, as the paper's tables report them.

    Attributes
    ----------
    R : float
        The specified rod length [m]; also the interior's distance from the boundary.
    face_kind : str or None
        "triangle", "quad", or None for a grid without faces.
    tolerances : tuple of float
        The tolerances mu [m] of ``tolerance_shares``.
    interior_reference : str
        "surface" when the interior was measured from the surface boundary, "grid" when from the
        grid's own open boundary (no surface given).
    full, interior : QualityFigures
        The figures of the whole grid and of its interior.
    max_surface_distance : float or None
        Largest node-to-surface distance [m]; None without a surface.
    boundary_rods : int
        Number of rods flagged in ``grid.boundary_rods`` (rods along the trimmed boundary).
    boundary_rod_min, boundary_rod_max : float or None
        Their length range [m]; None when there are none.
    coverage : float or None
        Share of the surface's area covered by the grid's faces and boundary faces (see
        :func:`coverage`); None without a surface mesh (a Surface-like without ``vertices`` and
        ``faces``) or without faces.
    """

    R: float
    face_kind: str | None
    tolerances: tuple
    interior_reference: str
    full: QualityFigures
    interior: QualityFigures
    max_surface_distance: float | None = None
    boundary_rods: int = 0
    boundary_rod_min: float | None = None
    boundary_rod_max: float | None = None
    coverage: float | None = None

    def table(self) -> str:
        """The figures as a Markdown table in the paper's style: one row a figure, columns full
        and interior. Rows with no value in either column (e.g. Qq of a triangle grid) are left
        out."""
        rows = []

        def add(label, key, fmt):
            full, interior = getattr(self.full, key), getattr(self.interior, key)
            if full is None and interior is None:
                return
            rows.append((label, fmt(full), fmt(interior)))

        add("nodes", "nodes", _fmt_int)
        add("rods", "rods", _fmt_int)
        add("faces", "faces", _fmt_int)
        add("total rod length (m)", "total_rod_length", _fmt(1))
        add("mean rod length (m)", "rod_mean", _fmt(3))
        add("min rod length (m)", "rod_min", _fmt(3))
        add("max rod length (m)", "rod_max", _fmt(3))
        add("rod length std alpha_l (m)", "alpha_l", _fmt(4))
        add("equivalent std alpha'", "alpha_prime", _fmt(4))
        add("Qt mean", "qt_mean", _fmt(4))
        add("Qt std", "qt_std", _fmt(4))
        add("Qq mean", "qq_mean", _fmt(4))
        add("Qq std", "qq_std", _fmt(4))
        add("planarity mean", "planarity_mean", _fmt(4))
        add("planarity max", "planarity_max", _fmt(4))
        for mu in self.tolerances:
            rows.append(
                (
                    f"rods within mu = {mu:g} m",
                    _fmt_pct(self.full.tolerance_shares.get(mu)),
                    _fmt_pct(self.interior.tolerance_shares.get(mu)),
                )
            )
        if self.full.regular_valence is not None:
            rows.append(
                (
                    f"nodes of valence {self.full.regular_valence}",
                    _fmt_pct(self.full.regular_valence_share),
                    _fmt_pct(self.interior.regular_valence_share),
                )
            )
        # grid-wide figures: one value, in the full column
        if self.max_surface_distance is not None:
            rows.append(("max node-surface distance (m)", _fmt(4)(self.max_surface_distance), ""))
        if self.coverage is not None:
            rows.append(("surface area covered", _fmt_pct(self.coverage), ""))
        if self.boundary_rods:
            rows.append(("boundary rods", _fmt_int(self.boundary_rods), ""))
            rows.append(
                (
                    "boundary rod length (m)",
                    f"{_fmt(3)(self.boundary_rod_min)} - {_fmt(3)(self.boundary_rod_max)}",
                    "",
                )
            )

        head = f"R = {self.R:g} m"
        interior = f"interior (>= R from {self.interior_reference} boundary)"
        lines = [f"| {head} | full | {interior} |", "| :--- | ---: | ---: |"]
        lines += [f"| {label} | {full} | {inner} |" for label, full, inner in rows]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def as_dict(self) -> dict:
        """The report as plain Python ints, floats, None, str, lists and dicts (JSON-serialisable;
        ``tolerance_shares`` keys are the float tolerances, which ``json.dumps`` writes as
        strings)."""
        out = dataclasses.asdict(self)
        out["tolerances"] = list(self.tolerances)
        return out


def _fmt(decimals):
    return lambda v: "-" if v is None else f"{v:.{decimals}f}"


def _fmt_int(v):
    return "-" if v is None else str(int(v))


def _fmt_pct(v):
    return "-" if v is None else f"{100.0 * v:.1f}%"


# ---- input checks (once, at the public entry points) -------------------------------------------


def _check_nodes(nodes, where: str) -> np.ndarray:
    nodes = np.asarray(nodes, dtype=np.float64)
    if nodes.ndim != 2 or nodes.shape[1] != 3:
        raise ValueError(f"{where}: nodes must have shape (N, 3), got {nodes.shape}")
    if not np.all(np.isfinite(nodes)):
        raise ValueError(f"{where}: nodes contain non-finite coordinates")
    return nodes


def _check_index(array, name: str, widths: tuple, count: int, where: str) -> np.ndarray:
    array = np.asarray(array)
    if array.size == 0 and array.ndim == 1:
        # an empty list carries no width: take the first allowed one
        return np.zeros((0, widths[0]), dtype=np.int32)
    if array.ndim != 2 or array.shape[1] not in widths:
        want = " or ".join(f"(n, {w})" for w in widths)
        raise ValueError(f"{where}: {name} must have shape {want}, got {array.shape}")
    if array.size == 0:
        return np.zeros(array.shape, dtype=np.int32)
    if not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"{where}: {name} must hold integer node indices, got dtype {array.dtype}")
    if array.min() < 0 or array.max() >= count:
        raise ValueError(
            f"{where}: {name} index nodes outside 0..{count - 1} "
            f"(found {int(array.min())}..{int(array.max())})"
        )
    # the kernels take 32-bit indices (wp.vec2i/3i/4i); the range check above keeps them exact
    return array.astype(np.int32)


# ---- kernel wrappers (numpy in, numpy out) ------------------------------------------------------


def _points(nodes: np.ndarray, device) -> wp.array:
    return wp.array(np.ascontiguousarray(nodes), dtype=wp.vec3d, device=device)


def _rod_lengths(points: wp.array, rods: np.ndarray, device) -> np.ndarray:
    if len(rods) == 0:
        return np.zeros(0)
    rods_wp = wp.array(rods, dtype=wp.vec2i, device=device)
    lengths = wp.empty(len(rods), dtype=wp.float64, device=device)
    wp.launch(_kernels.rod_length_kernel, dim=len(rods), inputs=[points, rods_wp], outputs=[lengths],
              device=device)
    # on the CPU device .numpy() is a view of Warp's buffer: copy so the result owns its memory
    return lengths.numpy().copy()


def _face_quality(points: wp.array, faces: np.ndarray, device) -> tuple[np.ndarray, np.ndarray]:
    if len(faces) == 0:
        return np.zeros(0), np.zeros(0)
    tri = faces.shape[1] == 3
    kernel = _kernels.triangle_quality_kernel if tri else _kernels.quad_quality_kernel
    faces_wp = wp.array(faces, dtype=wp.vec3i if tri else wp.vec4i, device=device)
    first = wp.empty(len(faces), dtype=wp.float64, device=device)
    second = wp.empty(len(faces), dtype=wp.float64, device=device)
    wp.launch(kernel, dim=len(faces), inputs=[points, faces_wp], outputs=[first, second], device=device)
    return first.numpy().copy(), second.numpy().copy()


def _edge_distance(points: wp.array, count: int, edges: np.ndarray, device) -> np.ndarray:
    if count == 0:
        return np.zeros(0)
    if len(edges) == 0:
        return np.full(count, np.inf)
    edges_wp = wp.array(edges.astype(np.int32), dtype=wp.vec2i, device=device)
    distance = wp.empty(count, dtype=wp.float64, device=device)
    wp.launch(_kernels.point_edge_distance_kernel, dim=count, inputs=[points, edges_wp, len(edges)],
              outputs=[distance], device=device)
    return distance.numpy().copy()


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
    """
    device = wp.get_device(device)
    nodes = _check_nodes(grid.nodes, "rod_lengths")
    rods = _check_index(grid.rods, "rods", (2,), len(nodes), "rod_lengths")
    return _rod_lengths(_points(nodes, device), rods, device)


def triangle_quality(nodes, tris, *, device=None) -> tuple[np.ndarray, np.ndarray]:
    """Area and eq. 13 shape quality of triangles.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m].
    tris : (F, 3) int
        Node indices of each triangle.
    device : str or wp.Device, optional
        Warp device to compute on; default ``wp.get_device()``.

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
    nodes = _check_nodes(nodes, "triangle_quality")
    tris = _check_index(tris, "tris", (3,), len(nodes), "triangle_quality")
    return _face_quality(_points(nodes, device), tris, device)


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
    nodes = _check_nodes(nodes, "quad_quality")
    quads = _check_index(quads, "quads", (4,), len(nodes), "quad_quality")
    return _face_quality(_points(nodes, device), quads, device)


# ---- evaluate ----------------------------------------------------------------------------------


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
    R = getattr(grid, "R", None) if R is None else R
    if R is None:
        raise ValueError(f"{where}: R is missing (grid.R is None and no R was given)")
    R = float(R)
    if not np.isfinite(R) or R <= 0.0:
        raise ValueError(f"{where}: R must be a finite length > 0, got {R}")
    tolerances = tuple(float(mu) for mu in tolerances)
    if any(not np.isfinite(mu) or mu < 0.0 for mu in tolerances):
        raise ValueError(f"{where}: tolerances must be finite lengths >= 0, got {tolerances}")

    nodes = _check_nodes(grid.nodes, where)
    count = len(nodes)
    rods = _check_index(grid.rods, "rods", (2,), count, where)
    faces_in = getattr(grid, "faces", None)
    faces = _check_index(np.zeros((0, 3), dtype=np.int64) if faces_in is None else faces_in,
                         "faces", (3, 4), count, where)
    width = faces.shape[1]
    has_faces = len(faces) > 0

    rest = getattr(grid, "rod_rest", None)
    rest = np.full(len(rods), R) if rest is None else np.asarray(rest, dtype=np.float64)
    if rest.shape != (len(rods),):
        raise ValueError(f"{where}: rod_rest must have shape ({len(rods)},), got {rest.shape}")
    flagged = getattr(grid, "boundary_rods", None)
    flagged = np.zeros(len(rods), dtype=bool) if flagged is None else np.asarray(flagged, dtype=bool)
    if flagged.shape != (len(rods),):
        raise ValueError(f"{where}: boundary_rods must have shape ({len(rods)},), got {flagged.shape}")

    # ---- per rod and per face, on the device
    device = wp.get_device(device)
    points = _points(nodes, device)
    lengths = _rod_lengths(points, rods, device)
    first, second = _face_quality(points, faces, device)
    # triangles give (area, Qt), quads (Qq, planarity): keep the shape quality in face_q
    face_q, face_extra = (second, first) if width == 3 else (first, second)
    valence = np.bincount(rods.ravel(), minlength=count)

    # ---- the grid's open boundary: face edges used by exactly one face
    face_edges = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    face_edges = np.sort(face_edges, axis=1).astype(np.int64)
    edge_keys = face_edges[:, 0] * count + face_edges[:, 1]
    unique_keys, uses = np.unique(edge_keys, return_counts=True)
    open_edges = np.stack([unique_keys[uses == 1] // count, unique_keys[uses == 1] % count], axis=1)
    on_open_boundary = np.zeros(count, dtype=bool)
    on_open_boundary[open_edges.ravel()] = True
    in_face = np.zeros(count, dtype=bool)
    in_face[faces.ravel()] = True

    # ---- distance of every node to the boundary the interior is measured from
    if surface is not None:
        reference = "surface"
        to_boundary = np.asarray(surface.distance_to_boundary(nodes), dtype=np.float64).reshape(-1)
        if to_boundary.shape != (count,):
            raise ValueError(f"{where}: surface.distance_to_boundary returned shape {to_boundary.shape}, "
                             f"expected ({count},)")
    else:
        reference = "grid"
        to_boundary = _edge_distance(points, count, open_edges, device)
    far = to_boundary >= R

    # ---- interior selection
    interior_faces = far[faces].all(axis=1) if has_faces else np.zeros(0, dtype=bool)
    if has_faces:
        # face edge -> rod index, through the same sorted (min, max) keys
        rod_keys = np.sort(rods, axis=1).astype(np.int64)
        rod_keys = rod_keys[:, 0] * count + rod_keys[:, 1]
        order = np.argsort(rod_keys, kind="stable")
        sorted_keys = rod_keys[order]
        interior_edge_keys = edge_keys[np.repeat(interior_faces, width)]
        slot = np.searchsorted(sorted_keys, interior_edge_keys)
        slot_ok = slot < len(sorted_keys)
        # face edges that are not rods (an inconsistent grid) simply select nothing
        hit = slot_ok.copy()
        hit[slot_ok] = sorted_keys[slot[slot_ok]] == interior_edge_keys[slot_ok]
        interior_rods = np.zeros(len(rods), dtype=bool)
        interior_rods[order[slot[hit]]] = True
        interior_nodes = np.zeros(count, dtype=bool)
        interior_nodes[faces[interior_faces].ravel()] = True
        interior_nodes &= ~on_open_boundary
    else:
        interior_rods = far[rods].all(axis=1) if len(rods) else np.zeros(0, dtype=bool)
        interior_nodes = far.copy()

    regular = _REGULAR_VALENCE[width] if has_faces else None
    full_regular_nodes = in_face & ~on_open_boundary

    def figures(rod_mask, face_mask, node_mask, valence_mask) -> QualityFigures:
        return _figures(
            lengths[rod_mask], rest[rod_mask], int(node_mask.sum()), face_q[face_mask],
            face_extra[face_mask], width, valence[valence_mask], regular, tolerances,
        )

    all_rods = np.ones(len(rods), dtype=bool)
    all_faces = np.ones(len(faces), dtype=bool)
    full = figures(all_rods, all_faces, np.ones(count, dtype=bool), full_regular_nodes)
    interior = figures(interior_rods, interior_faces, interior_nodes, interior_nodes)

    max_surface_distance = None
    if surface is not None and count:
        distance = np.asarray(surface.closest_point(nodes)[1], dtype=np.float64).reshape(-1)
        if distance.shape != (count,):
            raise ValueError(f"{where}: surface.closest_point returned distances of shape "
                             f"{distance.shape}, expected ({count},)")
        max_surface_distance = float(distance.max())

    covered = None
    if (surface is not None and coverage_samples and count
            and hasattr(surface, "vertices") and hasattr(surface, "faces")):
        if len(_grid_triangles(grid)):
            covered = coverage(grid, surface, samples=int(coverage_samples), device=device)

    boundary_lengths = lengths[flagged]
    return QualityReport(
        R=R,
        face_kind=_FACE_KIND[width] if has_faces else None,
        tolerances=tolerances,
        interior_reference=reference,
        full=full,
        interior=interior,
        max_surface_distance=max_surface_distance,
        boundary_rods=int(flagged.sum()),
        boundary_rod_min=float(boundary_lengths.min()) if len(boundary_lengths) else None,
        boundary_rod_max=float(boundary_lengths.max()) if len(boundary_lengths) else None,
        coverage=covered,
    )


# ---- coverage -----------------------------------------------------------------------------------


def _grid_triangles(grid) -> np.ndarray:
    """(T, 3) int triangles of a grid: its faces (quads split along the 0-2 diagonal) and its
    boundary faces."""
    parts = []
    faces = getattr(grid, "faces", None)
    if faces is not None:
        faces = np.asarray(faces, dtype=np.int64)
        if faces.size:
            faces = faces.reshape(len(faces), -1)
            parts += [faces[:, [0, k, k + 1]] for k in range(1, faces.shape[1] - 1)]
    extra = getattr(grid, "boundary_faces", None)
    if extra is not None and np.asarray(extra).size:
        parts.append(np.asarray(extra, dtype=np.int64).reshape(-1, 3))
    return np.concatenate(parts) if parts else np.zeros((0, 3), dtype=np.int64)


def _grid_offsets(points, nodes, triangles, max_dist: float, device=None):
    """Closest-point offsets of points (P, 3) from a triangle mesh (nodes (N, 3), triangles
    (T, 3)), in Warp: (|along the closest triangle's normal|, |in its plane|, triangle or -1), each
    (P,). Misses (nothing within ``max_dist``) read max_dist, max_dist, -1."""
    device = wp.get_device(device)
    nodes = np.asarray(nodes, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    origin = 0.5 * (nodes.min(axis=0) + nodes.max(axis=0))  # float32 keeps precision near the grid
    mesh_points = wp.array((nodes - origin).astype(np.float32), dtype=wp.vec3, device=device)
    indices = wp.array(np.asarray(triangles, dtype=np.int32).ravel(), dtype=wp.int32, device=device)
    mesh = wp.Mesh(points=mesh_points, indices=indices)
    query = wp.array((points - origin).astype(np.float32), dtype=wp.vec3, device=device)
    normal = wp.empty(len(points), dtype=float, device=device)
    plane = wp.empty(len(points), dtype=float, device=device)
    face = wp.empty(len(points), dtype=wp.int32, device=device)
    wp.launch(_coverage_kernels.grid_offset_kernel, dim=len(points),
              inputs=[mesh.id, query, float(max_dist)], outputs=[normal, plane, face], device=device)
    return (normal.numpy().astype(np.float64), plane.numpy().astype(np.float64),
            face.numpy().astype(np.int64))


def coverage(grid, surface, *, samples: int = 20000, seed: int = 0, device=None) -> float:
    """Share of a surface's area that a grid's faces cover.

    Parameters
    ----------
    grid : Grid-like
        ``nodes`` (N, 3), ``faces`` (F, 3) or (F, 4), ``R``; optionally ``boundary_faces`` (B, 3)
        (the triangles :func:`warpgrid.boundary.trim` leaves along the boundary).
    surface : Surface-like
        ``vertices`` (V, 3), ``faces`` (F, 3) and ``closest_point``; e.g. a :class:`warpgrid.Surface`
        (of an extended surface, its ``core``: the true surface).
    samples : int, keyword-only
        Points sampled uniformly by area on the surface.
    seed : int, keyword-only
        Seed of the sampling (``numpy.random.default_rng``); the figure is reproducible.
    device : str or wp.Device, keyword-only, optional
        Warp device of the closest-point queries.

    Returns
    -------
    float
        Covered samples / samples, in [0, 1]. Standard error about sqrt(c (1 - c) / samples).

    Notes
    -----
    A sample is covered when its closest point on the grid's triangles (quads split in two) lies
    over a triangle: the offset along that triangle's normal is within the grid's own deviation
    from the surface, ``max(0.02 R, 2 * the largest distance of a face centroid from the
    surface)`` over the faces less than R / 2 off it (a flat face of side R over a surface of
    radius rho sits about R^2 / (8 rho) off it), and the offset in the triangle's plane, which
    only a sample beyond the grid's edge has, is under ``1e-3 R`` plus half the normal offset
    (the slack lets samples over a fold between two faces count). The closest points come from
    a Warp kernel (``wp.Mesh`` of the grid faces, ``mesh_query_point_no_sign``).
    """
    samples = int(samples)
    if samples <= 0:
        raise ValueError(f"coverage: samples must be > 0, got {samples}")
    nodes = _check_nodes(grid.nodes, "coverage")
    R = float(grid.R)
    tris = _grid_triangles(grid)
    if len(tris) == 0 or len(nodes) == 0:
        return 0.0
    if tris.min() < 0 or tris.max() >= len(nodes):
        raise ValueError("coverage: faces index nodes outside the grid")
    surface = getattr(surface, "core", surface)  # an extended surface: the true one's area
    v = np.asarray(surface.vertices, dtype=np.float64)
    f = np.asarray(surface.faces, dtype=np.int64)
    corners = v[f]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    cdf = np.cumsum(area)
    pick = np.minimum(np.searchsorted(cdf, rng.random(samples) * cdf[-1], side="right"), len(f) - 1)
    r1, r2 = np.sqrt(rng.random(samples)), rng.random(samples)
    points = ((1.0 - r1)[:, None] * corners[pick, 0] + (r1 * (1.0 - r2))[:, None] * corners[pick, 1]
              + (r1 * r2)[:, None] * corners[pick, 2])

    # the grid's own deviation from the surface: its face centroids' distances, of the faces over
    # the surface (an untrimmed grid's faces beyond the boundary are far off it and say nothing)
    off_surface = np.asarray(surface.closest_point(nodes[tris].mean(axis=1))[1], dtype=np.float64)
    off_surface = off_surface[off_surface < 0.5 * R]
    sagitta = float(off_surface.max()) if len(off_surface) else 0.0
    tol_normal = max(0.02 * R, 2.0 * sagitta)
    tol_plane = 1e-3 * R
    normal, plane, face = _grid_offsets(points, nodes, tris, 2.0 * tol_normal + tol_plane, device)
    covered = (face >= 0) & (normal <= tol_normal) & (plane <= tol_plane + 0.5 * normal)
    return float(np.count_nonzero(covered)) / samples


def _figures(lengths, rest, node_count, face_q, face_extra, width, valence, regular,
             tolerances) -> QualityFigures:
    """Reduce one selection's per-rod and per-face values to its QualityFigures."""

    def stat(fn, values):
        return float(fn(values)) if len(values) else None

    mean = stat(np.mean, lengths)
    alpha_l = stat(np.std, lengths)  # population std: eq. 11 divides by n
    alpha_prime = alpha_l / mean if mean else None
    deviation = np.abs(lengths - rest)
    shares = {mu: stat(np.mean, deviation <= mu + TOLERANCE_SLACK) for mu in tolerances}
    tri = width == 3
    return QualityFigures(
        nodes=node_count,
        rods=len(lengths),
        faces=len(face_q),
        total_rod_length=float(lengths.sum()),
        rod_mean=mean,
        rod_min=stat(np.min, lengths),
        rod_max=stat(np.max, lengths),
        alpha_l=alpha_l,
        alpha_prime=alpha_prime,
        qt_mean=stat(np.mean, face_q) if tri else None,
        qt_std=stat(np.std, face_q) if tri else None,
        qq_mean=None if tri else stat(np.mean, face_q),
        qq_std=None if tri else stat(np.std, face_q),
        planarity_mean=None if tri else stat(np.mean, face_extra),
        planarity_max=None if tri else stat(np.max, face_extra),
        tolerance_shares=shares,
        regular_valence=regular,
        regular_valence_share=None if regular is None else stat(np.mean, valence == regular),
    )
