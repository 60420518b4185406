"""Grid: the result of a run, nodes and rods and faces, plus how each node was born."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import checks
from .arrays import distinct
from .errors import GridError

__all__ = ["Grid", "rod_lengths"]


def rod_lengths(nodes: np.ndarray, rods: np.ndarray) -> np.ndarray:
    """Length of each rod [m], in numpy: the one host-side rod length of the package.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m]; the result has their dtype (float32 nodes give float32 lengths).
    rods : (E, 2) int
        Node indices of each rod.

    Returns
    -------
    (E,) float
        ``|nodes[j] - nodes[i]|`` for each rod (i, j).

    See Also
    --------
    warpgrid.quality.rod_lengths : the same on a Warp device, float64, for ``evaluate``.
    """
    return np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)


def _triangles(faces, name: str) -> np.ndarray:
    """(T, 3) int64 triangles from ``faces`` (None or empty: none)."""
    out = np.asarray(np.zeros((0, 3)) if faces is None else faces, dtype=np.int64)
    out = out.reshape(0, 3) if out.size == 0 else out
    if out.ndim != 2 or out.shape[1] != 3:
        raise GridError(f"Grid: {name} must have shape (T, 3), got {out.shape}")
    return out


@dataclass
class Grid:
    """A structural grid on a surface.

    Attributes
    ----------
    nodes : (N, 3) float64
        Node positions [m].
    rods : (E, 2) int64
        Node indices of each rod.
    faces : (F, 3) or (F, 4) int64
        Triangles or quads, counter-clockwise seen from the surface normal.
    R : float
        The specified rod length [m].
    rod_rest : (E,) float64
        Target length of each rod [m]: R times the size-control factors.
    lattice : (N, 2) int64
        Lattice coordinates of each node (axial (q, r) for PBPM, (i, j) for CBPM).
    rounds : (N,) int64
        Round (ring or front) in which each node was born; -1 for nodes added by trimming.
    boundary_rods : (E,) bool
        Rods that run along the trimmed surface boundary.
    method : str
        "pbpm", "cbpm" or "mapping".
    meta : dict
        JSON-serialisable facts about the run (parameters, iteration counts, warnings).
    boundary_faces : list of (k,) int64
        The faces along the trimmed boundary (``warpgrid.boundary.trim``), each the polygon of a
        regular face's inside part, k >= 3 nodes: a panel as built, every side a rod (no invented
        diagonals). Counter-clockwise seen from the surface normal like ``faces``. ``faces`` keeps
        only whole regular faces, so the shape indices Qt / Qq stay meaningful; ``faces`` and
        ``boundary_faces`` together cover the grid's part of the surface. Empty for an untrimmed
        grid. ``warpgrid.quality.grid_triangles`` splits them for areas and coverage.
    node_ids : (N,) int64
        A stable id for each node: the growth's node id (its slot, fixed from birth, whatever
        renumbering the rows see), kept through trimming; nodes the trimming adds get new ids above
        the grid's. Unique. Default ``0..N-1``.
    seam_faces : (S, 3) int64
        Triangles of the seams (``warpgrid.growth.seams``): where parts of a front met, the gap
        between them closed by a band of triangles, counter-clockwise like ``faces``; their nodes
        and rods are the grid's. ``faces``, ``boundary_faces`` and ``seam_faces`` together cover
        the grid's part of the surface; ``meta["seams"]`` describes each seam. Empty without seams.
    """

    nodes: np.ndarray
    rods: np.ndarray
    faces: np.ndarray
    R: float
    rod_rest: np.ndarray | None = None
    lattice: np.ndarray | None = None
    rounds: np.ndarray | None = None
    boundary_rods: np.ndarray | None = None
    method: str = ""
    meta: dict = field(default_factory=dict)
    boundary_faces: list | None = None
    seam_faces: np.ndarray | None = None
    node_ids: np.ndarray | None = None

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, dtype=np.float64).reshape(-1, 3)
        self.rods = np.asarray(self.rods, dtype=np.int64).reshape(-1, 2)
        faces = np.asarray(self.faces, dtype=np.int64)
        self.faces = faces.reshape(-1, faces.shape[-1] if faces.ndim == 2 and faces.size else 3)
        n, e = len(self.nodes), len(self.rods)
        self.rod_rest = checks.shaped(self.rod_rest, "rod_rest", "Grid", shape=(e,), dtype=np.float64,
                                      fill=float(self.R))
        self.lattice = checks.shaped(self.lattice, "lattice", "Grid", shape=(n, 2), dtype=np.int64, fill=0)
        self.rounds = checks.shaped(self.rounds, "rounds", "Grid", shape=(n,), dtype=np.int64, fill=0)
        self.boundary_rods = checks.shaped(self.boundary_rods, "boundary_rods", "Grid", shape=(e,), dtype=bool,
                                           fill=False)
        self.boundary_faces = checks.polygons(self.boundary_faces, "boundary_faces", "Grid", count=n)
        self.seam_faces = _triangles(self.seam_faces, "seam_faces")
        self.node_ids = (np.arange(n, dtype=np.int64) if self.node_ids is None
                         else checks.shaped(self.node_ids, "node_ids", "Grid", shape=(n,), dtype=np.int64, fill=0))
        if len(distinct(self.node_ids)) != n:
            raise GridError("Grid: node_ids must be unique (one stable id per node)")
        checks.positive(self.R, "R", "Grid")
        for name, idx in (("rods", self.rods), ("faces", self.faces), ("seam_faces", self.seam_faces)):
            checks.index_range(idx, name, "Grid", count=n)

    @property
    def rod_lengths(self) -> np.ndarray:
        """(E,) float64 rod lengths [m]."""
        return rod_lengths(self.nodes, self.rods)

    def polygons(self) -> list[np.ndarray]:
        """Every face as a polygon of node indices, in order: ``faces``, ``boundary_faces``,
        ``seam_faces``; what an exporter writes as one mesh (counter-clockwise, k >= 3 each)."""
        return [*self.faces, *self.boundary_faces, *self.seam_faces]

    def face_edges(self) -> np.ndarray:
        """(K, 2) int64 the distinct sides of all faces (regular, boundary and seam), each as (low,
        high) node index, sorted; in a consistent grid every one is a rod."""
        faces = (self.faces, *self.boundary_faces, self.seam_faces)
        sides = [np.stack([f, np.roll(f, -1, axis=-1)], axis=-1).reshape(-1, 2) for f in faces]
        return np.unique(np.sort(np.concatenate(sides), axis=1), axis=0)

    def valence(self) -> np.ndarray:
        """(N,) int64 number of rods at each node."""
        return np.bincount(self.rods.ravel(), minlength=len(self.nodes))

    def __repr__(self) -> str:
        kind = {3: "triangles", 4: "quads"}.get(self.faces.shape[1], "faces")
        return (f"Grid({self.method or 'grid'}: {len(self.nodes)} nodes, {len(self.rods)} rods, "
                f"{len(self.faces)} {kind}"
                + (f" + {len(self.boundary_faces)} boundary faces" if len(self.boundary_faces) else "")
                + (f" + {len(self.seam_faces)} seam triangles" if len(self.seam_faces) else "")
                + f", R={self.R:g} m)")

    # ---- files -------------------------------------------------------------------------------

    def save(self, path) -> Path:
        """Write the grid in the format of the path's suffix: ``.json`` (everything, reloadable; the
        schema is in :mod:`warpgrid.io.json`), ``.obj`` (nodes, faces then boundary faces, rods as
        lines), ``.usd``/``.usda``/``.usdc`` (one frame; faces then boundary faces in one mesh) or
        ``.3dm`` (Rhino, needs rhino3dm). :func:`warpgrid.export` takes the CSV tables too."""
        from .io import export

        return export(self, path)

    @classmethod
    def load(cls, path) -> Grid:
        """Read a grid written by ``Grid.save(".json")``."""
        from .io import read_json

        return read_json(path)
