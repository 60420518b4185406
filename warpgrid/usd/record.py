"""Write grids to USD: :class:`UsdRecorder` records a growing grid as a time-sampled stage,
:func:`write_grid` writes one grid as a single-frame stage (the layout of :mod:`~warpgrid.usd.layout`).

A grid grows round by round (new fronts of nodes, rods and faces are added) and is relaxed for
many iterations in between. :class:`UsdRecorder` writes one integer time code per recorded
iteration, so the whole history can be scrubbed in any USD viewer (usdview, Omniverse, Blender).
Point counts and topology change over time, so every attribute that can change is written as a
time sample; topology samples are only written when the topology actually changed, because USD
holds a sample until the next one.
"""

from __future__ import annotations

import operator
import os

import numpy as np
from pxr import Gf, Sdf, Usd, Vt

from .. import checks
from ..errors import GridError
from ..grid import rod_lengths
from .layout import EXTENSIONS, ITERATION_ATTR, METADATA_KEY, ROD_INDICES_ATTR, TIME_CODES_PER_SECOND, new_stage

__all__ = ["UsdRecorder", "write_grid"]

_DEFAULT_WIDTH = 0.1  # metres, node/rod display width when there is no rod to scale by
_WIDTH_FRACTION = 0.05  # display width as a fraction of the median rod length


# --------------------------------------------------------------------------- input checks


def _check_path(path):
    path = os.path.abspath(os.fspath(path))
    if not path.lower().endswith(EXTENSIONS):
        raise GridError(f"USD path must end in one of {EXTENSIONS}, got {path!r}")
    return path


def _check_grid(where, nodes, rods, faces):
    """Nodes (N, 3) float32, rods (E, 2) int32 and faces as flat (counts, indices)."""
    n = checks.point_array(nodes, where, name="nodes", dtype=np.float32)
    r = checks.index_array(rods, "rods", where, count=len(n), widths=(2,))
    return n, r, _check_faces(where, faces, len(n))


def _check_faces(where, faces, n_points):
    """Faces as flat (counts, indices): an (F, k) array, or a tuple of such blocks (a trimmed
    grid's quads and its boundary triangles)."""
    blocks = faces if isinstance(faces, tuple) else (faces,)
    checked = [checks.index_array(b, "faces", where, count=n_points, min_width=3) for b in blocks]
    counts = np.concatenate([np.full(len(b), b.shape[1], np.int32) for b in checked])
    indices = np.concatenate([b.reshape(-1) for b in checked]).astype(np.int32)
    return counts, indices


# --------------------------------------------------------------------------- authoring


def _extent(points, pad=0.0):
    """Axis-aligned bounds of (N, 3) points, grown by ``pad`` metres; zeros when empty."""
    if len(points) == 0:
        lo = hi = np.zeros(3, np.float32)
    else:
        lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    return Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


def _display_width(nodes, rods):
    """Node/rod display width in metres: a fraction of the median rod length."""
    if len(rods) == 0:
        return _DEFAULT_WIDTH
    med = float(np.median(rod_lengths(nodes, rods)))
    return _WIDTH_FRACTION * med if med > 0.0 else _DEFAULT_WIDTH


def _author_surface(mesh, vertices, faces):
    where = "set_surface"
    v = checks.point_array(vertices, where, name="vertices", dtype=np.float32)
    f = checks.index_array(faces, "faces", where, count=len(v), min_width=3)
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(v))
    mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(len(f), f.shape[1], np.int32)))
    mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(f.reshape(-1)))
    mesh.GetExtentAttr().Set(_extent(v))


class _GridWriter:
    """Authors the grid prims at one time code, skipping unchanged topology.

    ``last`` caches the topology arrays written at the previous frame; with
    ``time = Usd.TimeCode.Default()`` and a fresh writer everything is written once.
    """

    def __init__(self, prims):
        nodes, rods, faces = prims["nodes"], prims["rods"], prims["faces"]
        # Attribute handles, fetched once: record() is called every iteration.
        self._node_points = nodes.GetPointsAttr()
        self._node_widths = nodes.GetWidthsAttr()
        self._node_extent = nodes.GetExtentAttr()
        self._rod_points = rods.GetPointsAttr()
        self._rod_widths = rods.GetWidthsAttr()
        self._rod_extent = rods.GetExtentAttr()
        self._rod_counts = rods.GetCurveVertexCountsAttr()
        self._rod_indices = rods.GetPrim().GetAttribute(ROD_INDICES_ATTR)
        self._face_points = faces.GetPointsAttr()
        self._face_extent = faces.GetExtentAttr()
        self._face_counts = faces.GetFaceVertexCountsAttr()
        self._face_indices = faces.GetFaceVertexIndicesAttr()
        self._last = {}

    def _set_if_changed(self, key, attr, value, time):
        """Write a topology sample only when it differs from the last written one."""
        prev = self._last.get(key)
        if prev is not None and np.array_equal(prev, value):
            return
        attr.Set(Vt.IntArray.FromNumpy(value), time)
        self._last[key] = value.copy()

    def write(self, nodes, rods, faces, time):
        """Author one frame; ``nodes`` (N, 3) float32, ``rods`` (E, 2), ``faces`` (counts, indices)."""
        width = _display_width(nodes, rods)
        node_extent = _extent(nodes)
        widths = Vt.FloatArray([width])

        # Points change every iteration: always written.
        vt_nodes = Vt.Vec3fArray.FromNumpy(nodes)
        self._node_points.Set(vt_nodes, time)
        self._node_widths.Set(widths, time)
        self._node_extent.Set(_extent(nodes, 0.5 * width), time)

        rod_points = nodes[rods.reshape(-1)] if len(rods) else np.zeros((0, 3), np.float32)
        self._rod_points.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(rod_points)), time)
        self._rod_widths.Set(widths, time)
        self._rod_extent.Set(_extent(rod_points, 0.5 * width), time)
        self._set_if_changed("rod_counts", self._rod_counts, np.full(len(rods), 2, np.int32), time)
        self._set_if_changed("rod_indices", self._rod_indices, rods.reshape(-1), time)

        self._face_points.Set(vt_nodes, time)
        self._face_extent.Set(node_extent, time)
        counts, indices = faces
        self._set_if_changed("face_counts", self._face_counts, counts, time)
        self._set_if_changed("face_indices", self._face_indices, indices, time)



# --------------------------------------------------------------------------- recorder


def _read_only(name: str, doc: str) -> property:
    """A read-only property returning the private attribute ``name``."""
    return property(operator.attrgetter(name), doc=doc)


class UsdRecorder:
    """Record a growing, relaxing grid into a time-sampled USD stage.

    Each written :meth:`record` call becomes one integer time code
    (0, 1, 2, ...).  Rounds are marked with :meth:`begin_round`; their labels
    and start time codes are stored in the layer metadata (see
    :func:`read_rounds`).

    Parameters
    ----------
    path : str or os.PathLike
        Output file ending in ``.usdc`` (binary crate, recommended for long
        recordings), ``.usda`` (text; every save rewrites the whole file) or
        ``.usd`` (crate).  An existing file is overwritten.
    every : int, optional
        Write only every ``every``-th :meth:`record` call, counted from the
        last written frame.  The first call, the first call after
        :meth:`begin_round` and forced calls are always written.  Must be >= 1.
    save_every : int or None, optional
        Save the stage to disk every that many written frames, so a crate
        layer's time samples move from memory to the file; ``None`` saves only
        on :meth:`close`.

    Examples
    --------
    >>> with UsdRecorder("grow.usdc", every=5) as rec:          # doctest: +SKIP
    ...     rec.set_surface(verts, tris)
    ...     for k, front in enumerate(fronts):
    ...         rec.begin_round(f"round {k}")
    ...         for _ in range(iters):
    ...             relax(); rec.record(nodes, rods, faces)
    ...     rec.record(nodes, rods, faces, force=True)  # the final grid
    """

    def __init__(self, path, *, every=1, save_every=100):
        self._every = checks.integer(every, "every", "UsdRecorder", minimum=1)
        self._save_every = None if save_every is None else checks.integer(save_every, "save_every", "UsdRecorder",
                                                                          minimum=1)
        self._path = _check_path(path)
        self._stage, self._prims = new_stage(self._path)
        # Maps each time code back to the relaxation iteration it shows.
        self._iteration_attr = (
            self._prims["grid"].GetPrim().CreateAttribute(ITERATION_ATTR, Sdf.ValueTypeNames.Int, custom=True)
        )
        self._writer = _GridWriter(self._prims)
        self._iterations = 0
        self._frames = 0
        self._since_written = 0
        self._pending_labels = []
        self._rounds = []
        self._closed = False

    # ------------------------------------------------------------------ properties

    # read-only views of the recorder's state
    path = _read_only("_path", "Absolute path of the output file (str).")
    stage = _read_only("_stage", "The underlying ``Usd.Stage`` (for callers who want to add prims).")
    every = _read_only("_every", "Write cadence in :meth:`record` calls (int).")
    iterations = _read_only("_iterations", "Number of :meth:`record` calls so far, written or not (int).")
    frames = _read_only("_frames", "Number of time codes written so far (int); the last one is ``frames - 1``.")
    closed = _read_only("_closed", "Whether :meth:`close` has run (bool).")

    @property
    def rounds(self):
        """Rounds started so far, ``[(label, start_time_code), ...]``."""
        return list(self._rounds)

    # ------------------------------------------------------------------ authoring

    def _check_open(self, where):
        if self._closed:
            raise RuntimeError(f"UsdRecorder.{where}: recorder is closed")

    def set_surface(self, vertices, faces):
        """Author the static surface mesh (no time samples).

        Parameters
        ----------
        vertices : array_like, shape (V, 3), float
            Surface vertex positions in metres.
        faces : array_like, shape (F, 3), int
            Triangle vertex indices (polygons of any fixed size k >= 3 also work).
        """
        self._check_open("set_surface")
        _author_surface(self._prims["surface"], vertices, faces)

    def begin_round(self, label):
        """Mark that the next written frame starts a new round called ``label``.

        The next :meth:`record` call is written whatever ``every`` says, so each
        round's start has its own time code.  Calling this twice without a
        :meth:`record` in between gives two rounds with the same start.

        Parameters
        ----------
        label : str
            Name of the round / front, stored in the layer metadata.
        """
        self._check_open("begin_round")
        if not isinstance(label, str):
            raise TypeError(f"UsdRecorder.begin_round: label must be str, got {type(label).__name__}")
        self._pending_labels.append(label)

    @property
    def due(self) -> bool:
        """Whether the next :meth:`record` call will be written (so a caller can skip reading the
        nodes back for an iteration that :meth:`skip` counts instead)."""
        return self._frames == 0 or bool(self._pending_labels) or self._since_written + 1 >= self._every

    def skip(self):
        """Count one relaxation iteration that is not due, without its nodes (see :attr:`due`)."""
        self._check_open("skip")
        self._iterations += 1
        self._since_written += 1

    def record(self, nodes, rods, faces, *, force=False):
        """Record one relaxation iteration; write it as a new time code if due.

        Parameters
        ----------
        nodes : array_like, shape (N, 3), float
            Node positions in metres (numpy, list or ``wp.array``).
        rods : array_like, shape (E, 2), int
            Node index pairs; ``None`` or empty for no rods.
        faces : array_like, shape (F, 3) or (F, 4), int, or a tuple of such blocks (mixed polygons)
            Node indices per face; ``None`` or empty for no faces.
        force : bool, optional
            Write this call even if ``every`` would skip it (use it for the
            final grid before :meth:`close`).

        Returns
        -------
        int or None
            The time code written, or ``None`` if this call was skipped.

        Raises
        ------
        ValueError
            On wrong shapes, non-integer or out-of-range indices, non-finite nodes.
        """
        self._check_open("record")
        # Validate every call, written or not: a bad array should fail where it appears.
        n, r, f = _check_grid("UsdRecorder.record", nodes, rods, faces)
        self._iterations += 1
        self._since_written += 1
        due = force or self._frames == 0 or self._pending_labels or self._since_written >= self._every
        if not due:
            return None

        t = self._frames
        time = Usd.TimeCode(t)
        self._writer.write(n, r, f, time)
        self._iteration_attr.Set(self._iterations - 1, time)
        for label in self._pending_labels:
            self._rounds.append((label, t))
        self._pending_labels.clear()
        self._frames += 1
        self._since_written = 0
        if self._save_every is not None and self._frames % self._save_every == 0:
            self._save()
        return t

    def _save(self):
        """Write time range + metadata and save, so a partial file is already usable."""
        stage = self._stage
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(max(self._frames - 1, 0))
        stage.SetTimeCodesPerSecond(TIME_CODES_PER_SECOND)
        stage.SetFramesPerSecond(TIME_CODES_PER_SECOND)
        layer = stage.GetRootLayer()
        data = dict(layer.customLayerData)
        data[METADATA_KEY] = {
            "round_labels": Vt.StringArray([label for label, _ in self._rounds]),
            "round_starts": Vt.IntArray([start for _, start in self._rounds]),
            "iterations": int(self._iterations),
            "frames": int(self._frames),
            "every": int(self._every),
        }
        layer.customLayerData = data
        stage.Save()

    def close(self):
        """Set the time range, write the round metadata and save.  Idempotent."""
        if self._closed:
            return
        self._save()
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        # Close on errors too: a partial recording is what one wants to inspect.
        self.close()
        return False

    def __repr__(self):
        state = "closed" if self._closed else "open"
        return (
            f"UsdRecorder({self._path!r}, every={self._every}, iterations={self._iterations}, "
            f"frames={self._frames}, rounds={len(self._rounds)}, {state})"
        )


# --------------------------------------------------------------------------- single frame


def write_grid(path, nodes, rods, faces, *, surface=None):
    """Write one grid as a single-frame stage (default values, no time samples).

    Parameters
    ----------
    path : str or os.PathLike
        Output file ending in ``.usdc``, ``.usda`` or ``.usd``; overwritten.
    nodes : array_like, shape (N, 3), float
        Node positions in metres.
    rods : array_like, shape (E, 2), int
        Node index pairs; ``None`` or empty for none.
    faces : array_like, shape (F, 3) or (F, 4), int, or a tuple of such blocks (mixed polygons)
        Node indices per face; ``None`` or empty for none.
    surface : tuple of (array_like (V, 3), array_like (F, 3)), optional
        Surface vertices and triangles for ``/World/Surface``.

    Returns
    -------
    str
        The absolute path written.
    """
    path = _check_path(path)
    n, r, f = _check_grid("write_grid", nodes, rods, faces)
    stage, prims = new_stage(path)
    if surface is not None:
        vertices, tris = surface
        _author_surface(prims["surface"], vertices, tris)
    _GridWriter(prims).write(n, r, f, Usd.TimeCode.Default())
    stage.Save()
    return path

