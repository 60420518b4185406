"""OpenUSD output: record a growing grid as a time-sampled stage.

A grid grows round by round (new fronts of nodes, rods and faces are added) and
is relaxed for many iterations in between.  :class:`UsdRecorder` writes one
integer time code per recorded iteration, so the whole history can be scrubbed
in any USD viewer (usdview, Omniverse, Blender).  Point counts and topology
change over time, so every attribute that can change is written as a time
sample; topology samples are only written when the topology actually changed,
because USD holds a sample until the next one.

Prim layout (identical for :class:`UsdRecorder` and :func:`write_grid`)::

    /World                 Xform, the stage's defaultPrim
    /World/Surface         Mesh, static (the free-form surface)
    /World/Grid            Xform
    /World/Grid/Nodes      Points        (nodes, constant width)
    /World/Grid/Rods       BasisCurves   (linear, one 2-point curve per rod,
                                          plus int[] ``warpgrid:rodIndices``)
    /World/Grid/Faces      Mesh          (points = nodes)

The stage is Z-up with ``metersPerUnit = 1``: all coordinates are metres.
Round metadata lives in the root layer's ``customLayerData["warpgrid"]``; use
:func:`read_rounds`, :func:`read_frame` and :func:`read_time_codes` to read a
file back without knowing pxr.
"""

from __future__ import annotations

import operator
import os

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

__all__ = [
    "UsdRecorder",
    "write_grid",
    "read_rounds",
    "read_frame",
    "read_time_codes",
    "open_stage",
    "to_world_metres",
]

_EXTENSIONS = (".usdc", ".usda", ".usd")

WORLD_PATH = "/World"
SURFACE_PATH = "/World/Surface"
GRID_PATH = "/World/Grid"
NODES_PATH = "/World/Grid/Nodes"
RODS_PATH = "/World/Grid/Rods"
FACES_PATH = "/World/Grid/Faces"

ROD_INDICES_ATTR = "warpgrid:rodIndices"
ITERATION_ATTR = "warpgrid:iteration"
METADATA_KEY = "warpgrid"

_DEFAULT_WIDTH = 0.1  # metres, node/rod display width when there is no rod to scale by
_WIDTH_FRACTION = 0.05  # display width as a fraction of the median rod length
_TIME_CODES_PER_SECOND = 24.0

_SURFACE_COLOR = (0.8, 0.8, 0.8)  # light grey
_NODES_COLOR = (0.9, 0.35, 0.1)
_RODS_COLOR = (0.15, 0.2, 0.3)
_FACES_COLOR = (0.3, 0.6, 0.9)
_FACES_OPACITY = 0.6  # see-through, so the surface under the grid stays visible


# --------------------------------------------------------------------------- input checks


def _to_numpy(x):
    """Array-like (numpy, list, ``wp.array`` on any device) -> numpy, ``None`` stays ``None``."""
    if x is None:
        return None
    if not isinstance(x, np.ndarray) and hasattr(x, "numpy"):
        # warp arrays (also on CUDA) and CPU torch tensors copy out through .numpy()
        x = x.numpy()
    return np.asarray(x)


def _check_points(where, name, x):
    """Validate an (N, 3) float array and return it as contiguous float32."""
    a = _to_numpy(x)
    if a is None:
        raise ValueError(f"{where}: {name} must be (N, 3), got None")
    if a.size == 0 and a.ndim == 1:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{where}: {name} must be (N, 3), got {tuple(a.shape)}")
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{where}: {name} must be numeric, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.all(np.isfinite(a)):
        # a diverged relaxation would otherwise silently produce a file with NaN extents
        raise ValueError(f"{where}: {name} contains non-finite values")
    return a


def _check_indices(where, name, x, n_points, *, width=None, min_width=1):
    """Validate an (M, k) integer index array into ``n_points`` points.

    ``width`` fixes k (rods: 2); otherwise any k >= ``min_width`` (faces: 3).
    ``None`` and empty inputs become an empty (0, k) array.
    """
    k_empty = width if width is not None else min_width
    a = _to_numpy(x)
    if a is None or (a.size == 0 and a.ndim <= 2):
        # [] arrives as float64 of shape (0,): emptiness is all that matters, not dtype.
        # Keep k from a (0, k) array so empty quad faces stay (0, 4).
        if a is not None and a.ndim == 2 and a.shape[1] >= min_width and width is None:
            k_empty = a.shape[1]
        return np.zeros((0, k_empty), np.int32)
    expect = f"(M, {width})" if width is not None else f"(M, k) with k >= {min_width}"
    if a.ndim != 2 or (width is not None and a.shape[1] != width) or a.shape[1] < min_width:
        raise ValueError(f"{where}: {name} must be {expect}, got {tuple(a.shape)}")
    if a.dtype.kind not in "iu":
        raise ValueError(f"{where}: {name} must be an integer array, got dtype {a.dtype}")
    lo, hi = int(a.min()), int(a.max())
    if lo < 0 or hi >= n_points:
        raise ValueError(
            f"{where}: {name} index out of range: indices span [{lo}, {hi}] but there are {n_points} points"
        )
    return np.ascontiguousarray(a, dtype=np.int32)


def _check_path(path):
    path = os.path.abspath(os.fspath(path))
    if not path.lower().endswith(_EXTENSIONS):
        raise ValueError(f"USD path must end in one of {_EXTENSIONS}, got {path!r}")
    return path


# --------------------------------------------------------------------------- stage layout


def _color(rgb):
    return Vt.Vec3fArray([Gf.Vec3f(*rgb)])


def _new_stage(path):
    """Create (overwriting) a stage at ``path`` with the warpgrid prim layout.

    Returns
    -------
    stage : Usd.Stage
    prims : dict
        Schema objects keyed ``"surface" | "grid" | "nodes" | "rods" | "faces"``.
    """
    layer = Sdf.Layer.Find(path)
    if os.path.exists(path):
        os.remove(path)
    if layer is not None:
        # A layer with this identifier is still alive in this process (e.g. a previous
        # recorder or a stage opened for reading); CreateNew would refuse, so reuse it.
        layer.Clear()
        stage = Usd.Stage.Open(layer)
    else:
        stage = Usd.Stage.CreateNew(path)

    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, WORLD_PATH)
    stage.SetDefaultPrim(world.GetPrim())

    surface = UsdGeom.Mesh.Define(stage, SURFACE_PATH)
    grid = UsdGeom.Xform.Define(stage, GRID_PATH)
    nodes = UsdGeom.Points.Define(stage, NODES_PATH)
    rods = UsdGeom.BasisCurves.Define(stage, RODS_PATH)
    faces = UsdGeom.Mesh.Define(stage, FACES_PATH)

    # Polygonal meshes: the USD default (catmullClark) would round off a structural grid.
    surface.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    surface.CreateDoubleSidedAttr(True)
    surface.CreateDisplayColorAttr(_color(_SURFACE_COLOR))

    nodes.CreateWidthsAttr()
    # One width for all nodes: a single value per frame instead of N.
    nodes.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    nodes.CreateDisplayColorAttr(_color(_NODES_COLOR))

    rods.CreateTypeAttr(UsdGeom.Tokens.linear)
    rods.CreateWrapAttr(UsdGeom.Tokens.nonperiodic)
    rods.CreateWidthsAttr()
    rods.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    rods.CreateDisplayColorAttr(_color(_RODS_COLOR))
    rods.GetPrim().CreateAttribute(ROD_INDICES_ATTR, Sdf.ValueTypeNames.IntArray, custom=True)

    faces.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    faces.CreateDoubleSidedAttr(True)
    faces.CreateDisplayColorAttr(_color(_FACES_COLOR))
    faces.CreateDisplayOpacityAttr(Vt.FloatArray([_FACES_OPACITY]))

    prims = {"surface": surface, "grid": grid, "nodes": nodes, "rods": rods, "faces": faces}
    return stage, prims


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
    lengths = np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)
    med = float(np.median(lengths))
    return _WIDTH_FRACTION * med if med > 0.0 else _DEFAULT_WIDTH


def _author_surface(mesh, vertices, faces):
    where = "set_surface"
    v = _check_points(where, "vertices", vertices)
    f = _check_indices(where, "faces", faces, len(v), min_width=3)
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


def _check_grid(where, nodes, rods, faces):
    n = _check_points(where, "nodes", nodes)
    r = _check_indices(where, "rods", rods, len(n), width=2)
    return n, r, _check_faces(where, faces, len(n))


def _check_faces(where, faces, n_points):
    """Faces as flat (counts, indices): an (F, k) array, or a tuple of such blocks (a trimmed
    grid's quads and its boundary triangles)."""
    blocks = faces if isinstance(faces, tuple) else (faces,)
    checked = [_check_indices(where, "faces", b, n_points, min_width=3) for b in blocks]
    counts = np.concatenate([np.full(len(b), b.shape[1], np.int32) for b in checked])
    indices = np.concatenate([b.reshape(-1) for b in checked]).astype(np.int32)
    return counts, indices


# --------------------------------------------------------------------------- recorder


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
        every = operator.index(every)
        if every < 1:
            raise ValueError(f"UsdRecorder: every must be >= 1, got {every}")
        if save_every is not None:
            save_every = operator.index(save_every)
            if save_every < 1:
                raise ValueError(f"UsdRecorder: save_every must be >= 1 or None, got {save_every}")
        self._path = _check_path(path)
        self._every = every
        self._save_every = save_every
        self._stage, self._prims = _new_stage(self._path)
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

    @property
    def path(self):
        """Absolute path of the output file (str)."""
        return self._path

    @property
    def stage(self):
        """The underlying ``Usd.Stage`` (for callers who want to add prims)."""
        return self._stage

    @property
    def every(self):
        """Write cadence in :meth:`record` calls (int)."""
        return self._every

    @property
    def iterations(self):
        """Number of :meth:`record` calls so far, written or not (int)."""
        return self._iterations

    @property
    def frames(self):
        """Number of time codes written so far (int); the last one is ``frames - 1``."""
        return self._frames

    @property
    def rounds(self):
        """Rounds started so far, ``[(label, start_time_code), ...]``."""
        return list(self._rounds)

    @property
    def closed(self):
        """Whether :meth:`close` has run (bool)."""
        return self._closed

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
        stage.SetTimeCodesPerSecond(_TIME_CODES_PER_SECOND)
        stage.SetFramesPerSecond(_TIME_CODES_PER_SECOND)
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
    stage, prims = _new_stage(path)
    if surface is not None:
        vertices, tris = surface
        _author_surface(prims["surface"], vertices, tris)
    _GridWriter(prims).write(n, r, f, Usd.TimeCode.Default())
    stage.Save()
    return path


# --------------------------------------------------------------------------- reading back


def open_stage(path, who: str = "warpgrid.usd"):
    """Open a USD stage for reading; ValueError naming `who` if it cannot be opened."""
    from pxr import Tf

    path = os.path.abspath(os.fspath(path))
    try:
        stage = Usd.Stage.Open(path)
    except Tf.ErrorException as err:
        raise ValueError(f"{who}: cannot open USD stage {path}: {err}") from None
    if stage is None:
        raise ValueError(f"{who}: cannot open USD stage {path}")
    return stage


def to_world_metres(stage, prim, points, time) -> np.ndarray:
    """A prim's local points (K, 3) in world metres, Z up: its local-to-world transform, the
    stage's authored metersPerUnit, and a turn to Z up when the authored upAxis is Y (unauthored
    metadata reads as metres, Z up)."""
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=np.float64)
    points = np.asarray(points, dtype=np.float64) @ m[:3, :3] + m[3, :3]  # USD row-vector convention
    if UsdGeom.StageHasAuthoredMetersPerUnit(stage):
        points = points * UsdGeom.GetStageMetersPerUnit(stage)
    if stage.HasAuthoredMetadata(UsdGeom.Tokens.upAxis) and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y:
        points = np.stack([points[:, 0], -points[:, 2], points[:, 1]], axis=1)
    return points


def read_rounds(path):
    """Rounds stored in a recording.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :class:`UsdRecorder`.

    Returns
    -------
    list of (str, int)
        ``[(label, start_time_code), ...]`` in recording order; empty when the
        file has no round metadata (e.g. from :func:`write_grid`).
    """
    layer = Sdf.Layer.FindOrOpen(os.path.abspath(os.fspath(path)))
    if layer is None:
        raise OSError(f"cannot open USD layer {os.fspath(path)!r}")
    meta = layer.customLayerData.get(METADATA_KEY, {})
    labels = list(meta.get("round_labels", []))
    starts = [int(s) for s in meta.get("round_starts", [])]
    return list(zip(labels, starts, strict=True))


def read_time_codes(path):
    """Time codes at which the node points were sampled.

    Returns
    -------
    list of int
        Sorted time codes; empty for a single-frame file from :func:`write_grid`.
    """
    stage = open_stage(path)
    attr = UsdGeom.Points.Get(stage, NODES_PATH).GetPointsAttr()
    return [int(round(t)) for t in attr.GetTimeSamples()]


def read_frame(path, time=None):
    """Read the grid shown at one time code.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :class:`UsdRecorder` or :func:`write_grid`.
    time : int or float, optional
        Time code; ``None`` means the last sampled one (the final grid), or the
        default values of a single-frame file.

    Returns
    -------
    nodes : numpy.ndarray, shape (N, 3), float32
        Node positions in metres.
    rods : numpy.ndarray, shape (E, 2), int32
        Node index pairs.
    faces : numpy.ndarray, shape (F, k), int32, or list of numpy.ndarray
        Node indices per face; a list of 1-D arrays when face sizes are mixed.
    """
    stage = open_stage(path)
    nodes_prim = UsdGeom.Points.Get(stage, NODES_PATH)
    points_attr = nodes_prim.GetPointsAttr()
    if time is None:
        samples = points_attr.GetTimeSamples()
        time = Usd.TimeCode(samples[-1]) if samples else Usd.TimeCode.Default()
    elif not isinstance(time, Usd.TimeCode):
        time = Usd.TimeCode(float(time))

    def _array(attr, dtype, shape):
        value = attr.Get(time) if attr and attr.IsValid() else None
        if value is None or len(value) == 0:
            return np.zeros(shape, dtype)
        return np.asarray(value, dtype=dtype)

    nodes = _array(points_attr, np.float32, (0, 3)).reshape(-1, 3)

    rods_prim = UsdGeom.BasisCurves.Get(stage, RODS_PATH)
    idx_attr = rods_prim.GetPrim().GetAttribute(ROD_INDICES_ATTR)
    if idx_attr and idx_attr.HasAuthoredValue():
        rods = _array(idx_attr, np.int32, (0,)).reshape(-1, 2)
    else:
        # Files without the index attribute: map endpoints back to nodes by exact coordinates.
        ends = _array(rods_prim.GetPointsAttr(), np.float32, (0, 3)).reshape(-1, 3)
        lookup = {tuple(p): i for i, p in enumerate(nodes.tolist())}
        rods = np.array([lookup[tuple(p)] for p in ends.tolist()], np.int32).reshape(-1, 2)

    faces_prim = UsdGeom.Mesh.Get(stage, FACES_PATH)
    counts = _array(faces_prim.GetFaceVertexCountsAttr(), np.int32, (0,))
    flat = _array(faces_prim.GetFaceVertexIndicesAttr(), np.int32, (0,))
    if len(counts) == 0:
        faces = np.zeros((0, 3), np.int32)
    elif np.all(counts == counts[0]):
        faces = flat.reshape(-1, int(counts[0]))
    else:
        faces = np.split(flat, np.cumsum(counts)[:-1])
    return nodes, rods, faces
