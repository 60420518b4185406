"""Write grids to USD: :class:`UsdRecorder` records a growing grid as a time-sampled stage,
:func:`write_grid` and :func:`write_final_grid` write one grid as a static stage (default values
only), all in the layout and look of :mod:`~warpgrid.usd.layout`.

A grid grows round by round (new fronts of nodes, rods and faces are added) and is relaxed for
many iterations in between. :class:`UsdRecorder` writes one integer time code per recorded
iteration, so the whole history can be scrubbed in any USD viewer (usdview, Omniverse, Blender).
What a time code costs, and so the file's size: the node points, exactly, every time; the
topology (rods, faces, ids, states, rounds, rest lengths) only when it changes, because USD holds
a sample until the next one; the rods' end points only at keys, between which a viewer's linear
interpolation keeps every rod end within a tolerance of its node (:mod:`~warpgrid.usd.keys`). The
final grid is also every attribute's default value, for readers that ignore time.
"""

from __future__ import annotations

import gc
import operator
import os
import warnings
from dataclasses import replace

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from .. import checks
from ..errors import GridError
from ..grid import rod_lengths
from .frame import Frame, author_surface, extent, frame, grid_frame
from .keys import RodKeys
from .layout import EXTENSIONS, ITERATION_ATTR, METADATA_KEY, ROD_INDICES_ATTR, TIME_CODES_PER_SECOND, new_stage
from .style import DEVIATION_SCALE, NODE_WIDTH, ROD_WIDTH, STATE_NAMES, SURFACE_OFFSET, rod_color_index, rod_deviation

__all__ = ["FrameWriter", "UsdRecorder", "write_final_grid", "write_grid"]

ROD_TOLERANCE = 0.02
"""Default rod tolerance, times the scale: a rod end strays at most 2 % of R from its node, a
quarter of the node's drawn radius, so it never leaves the node's sphere (and the roof demo's
recording is under 30 % of what writing the rods at every time code costs)."""
_DEFAULT = Usd.TimeCode.Default()


def _check_path(path):
    path = os.path.abspath(os.fspath(path))
    if not path.lower().endswith(EXTENSIONS):
        raise GridError(f"USD path must end in one of {EXTENSIONS}, got {path!r}")
    return path


def _first_error(err: Exception) -> str:
    """The message of the first error pxr reports (``Error in '...' at line ... : 'message'``; the
    ones after it are consequences, a reread of the truncated file)."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    if not lines:
        return type(err).__name__
    _, sep, message = lines[0].rpartition(" : '")
    return message.rstrip("'") if sep else lines[0]


def _median_rod(fr: Frame) -> float | None:
    """Median rod length of a frame [m], None without rods (or all of zero length)."""
    if not len(fr.rods):
        return None
    median = float(np.median(rod_lengths(fr.nodes, fr.rods)))
    return median if median > 0.0 else None


class FrameWriter:
    """Authors frames on the prims of :func:`~warpgrid.usd.layout.new_stage`: positions at every
    time code, the topology when it changes, the rods at keys (:class:`~warpgrid.usd.keys.RodKeys`).

    Parameters
    ----------
    prims : dict
        From ``new_stage``.
    Until :meth:`set_scale` gives the rod tolerance, rods are written at every time code.
    """

    def __init__(self, prims):
        nodes, rods, faces = prims["nodes"], prims["rods"], prims["faces"]
        self._prims = prims
        # attribute handles, fetched once: write() runs every iteration
        self._node_points, self._node_extent = nodes.GetPointsAttr(), nodes.GetExtentAttr()
        self._ids, self._node_color = nodes.GetIdsAttr(), prims["node_color"].GetIndicesAttr()
        self._rod_points, self._rod_extent = rods.GetPointsAttr(), rods.GetExtentAttr()
        self._rod_counts, self._rod_indices = rods.GetCurveVertexCountsAttr(), rods.GetPrim().GetAttribute(
            ROD_INDICES_ATTR)
        self._rod_color = prims["rod_color"].GetIndicesAttr()
        self._face_points, self._face_extent = faces.GetPointsAttr(), faces.GetExtentAttr()
        self._face_counts, self._face_indices = faces.GetFaceVertexCountsAttr(), faces.GetFaceVertexIndicesAttr()
        self._keys = None
        self._topology: Frame | None = None
        self.widths = (0.0, 0.0)  # (node, rod) drawn diameters [m], for the extents

    def set_scale(self, scale: float, tolerance: float = 0.0):
        """Node and rod widths for rods of about ``scale`` metres (default values, so they hold at
        every time code), and the rod tolerance [m] (0: rods at every time code) from now on."""
        self.widths = (NODE_WIDTH * scale, ROD_WIDTH * scale)
        self._keys = RodKeys(tolerance) if tolerance > 0.0 else None
        self._prims["nodes"].GetWidthsAttr().Set(Vt.FloatArray([self.widths[0]]))
        self._prims["rods"].GetWidthsAttr().Set(Vt.FloatArray([self.widths[1]]))

    def write(self, fr: Frame, time: int):
        """Author frame ``fr`` at integer time code ``time`` (later than any written before)."""
        if not fr.same_topology(self._topology):
            self.flush()
            self._write_topology(fr, Usd.TimeCode(time))
            self._topology = fr
        self._write_positions(fr, Usd.TimeCode(time))
        for t, nodes in self._keys.add(time, fr.nodes) if self._keys else [(time, fr.nodes)]:
            self._write_rods(self._topology, nodes, Usd.TimeCode(t))

    def flush(self):
        """Write the key the current topology still owes (before a change, and at the end)."""
        if self._keys is not None and self._topology is not None:
            for t, nodes in self._keys.flush():
                self._write_rods(self._topology, nodes, Usd.TimeCode(t))

    def write_default(self, fr: Frame):
        """Author ``fr`` as every attribute's default value (what a reader ignoring time sees)."""
        self._write_topology(fr, _DEFAULT)
        self._write_positions(fr, _DEFAULT)
        self._write_rods(fr, fr.nodes, _DEFAULT)

    def _write_topology(self, fr: Frame, time):
        self._ids.Set(Vt.Int64Array.FromNumpy(fr.ids), time)
        self._node_color.Set(Vt.IntArray.FromNumpy(fr.state), time)
        self._prims["node_state"].Set(Vt.IntArray.FromNumpy(fr.state), time)
        self._prims["node_round"].Set(Vt.IntArray.FromNumpy(fr.rounds), time)
        self._rod_counts.Set(Vt.IntArray.FromNumpy(np.full(len(fr.rods), 2, np.int32)), time)
        self._rod_indices.Set(Vt.IntArray.FromNumpy(fr.rods.reshape(-1)), time)
        self._prims["rod_rest"].Set(Vt.FloatArray.FromNumpy(fr.rest), time)
        self._face_counts.Set(Vt.IntArray.FromNumpy(fr.face_counts), time)
        self._face_indices.Set(Vt.IntArray.FromNumpy(fr.face_indices), time)

    def _write_positions(self, fr: Frame, time):
        points = Vt.Vec3fArray.FromNumpy(fr.nodes)  # one array for both prims: the crate stores it once
        self._node_points.Set(points, time)
        self._node_extent.Set(extent(fr.nodes, 0.5 * self.widths[0]), time)
        self._face_points.Set(points, time)
        self._face_extent.Set(extent(fr.nodes), time)

    def _write_rods(self, topology: Frame, nodes: np.ndarray, time):
        ends = np.ascontiguousarray(nodes[topology.rods.reshape(-1)])
        self._rod_points.Set(Vt.Vec3fArray.FromNumpy(ends), time)
        # the extent of two keys, interpolated, still bounds the interpolated points
        self._rod_extent.Set(extent(ends, 0.5 * self.widths[1]), time)
        colors = rod_color_index(rod_deviation(nodes, topology.rods, topology.rest))
        self._rod_color.Set(Vt.IntArray.FromNumpy(colors), time)


def _read_only(name: str, doc: str) -> property:
    """A read-only property returning the private attribute ``name``."""
    return property(operator.attrgetter(name), doc=doc)


class UsdRecorder:
    """Record a growing, relaxing grid into a time-sampled USD stage.

    Each written :meth:`record` call becomes one integer time code (0, 1, 2, ...); :meth:`show`
    adds a labelled time code that is no relaxation iteration (a placement), and
    :meth:`record_final` the final grid (the trimmed one), which also becomes every attribute's
    default value. Rounds are marked with :meth:`begin_round`; their labels and start time codes
    are stored in the layer metadata (see :func:`~warpgrid.usd.read_rounds`).

    Parameters
    ----------
    path : str or os.PathLike
        Output file ending in ``.usdc`` (binary crate, recommended for long recordings),
        ``.usda`` (text; every save rewrites the whole file) or ``.usd`` (crate). An existing
        file is overwritten.
    every : int, optional
        Write only every ``every``-th :meth:`record` call, counted from the last written frame.
        The first call, the first call after :meth:`begin_round` and forced calls are always
        written. Must be >= 1.
    save_every : int or None, optional
        Save the stage to disk every that many written frames, so a crate layer's time samples
        move from memory to the file; ``None`` saves only on :meth:`close`.
    scale : float, optional
        The grid's rod length R [m]: node and rod widths, the surfaces' offset and the rod
        tolerance are relative to it. Default: :meth:`set_scale`, else the median rod length of
        the first frame with rods.
    rod_tolerance : float, optional
        Times ``scale``: at every time code each rod end lies within this distance of its node
        (:mod:`~warpgrid.usd.keys`); 0 writes the rods at every time code (a file about 3.5
        times larger). Default 0.02.

    Raises
    ------
    OSError
        From :meth:`record` or :meth:`close` when saving fails (a full disk): the recording stops,
        the recorder closes and removes the incomplete file; closing again is safe.

    Examples
    --------
    >>> with UsdRecorder("grow.usdc", every=5) as rec:          # doctest: +SKIP
    ...     rec.set_surface(verts, tris)
    ...     for k, front in enumerate(fronts):
    ...         rec.begin_round(f"round {k}")
    ...         for _ in range(iters):
    ...             relax(); rec.record(nodes, rods, faces)
    ...     rec.record_final(grid, label="trim")  # the final grid
    """

    def __init__(self, path, *, every=1, save_every=100, scale=None, rod_tolerance=ROD_TOLERANCE):
        where = "UsdRecorder"
        self._every = checks.integer(every, "every", where, minimum=1)
        self._save_every = None if save_every is None else checks.integer(save_every, "save_every", where, minimum=1)
        self._rod_tolerance = float(rod_tolerance)
        if not (0.0 <= self._rod_tolerance < 0.5):
            raise GridError(f"{where}: rod_tolerance must be in [0, 0.5) (a fraction of R), got {rod_tolerance!r}")
        self._path = _check_path(path)
        self._stage, self._prims = new_stage(self._path)
        # maps each time code back to the relaxation iteration it shows
        self._iteration_attr = self._prims["grid"].GetPrim().CreateAttribute(ITERATION_ATTR, Sdf.ValueTypeNames.Int,
                                                                             custom=True)
        self._writer = FrameWriter(self._prims)
        self._scale = None
        self._surfaces = []  # (prim key, vertices, faces, normals) waiting for the scale
        self._iterations = self._frames = self._since_written = 0
        self._pending_labels, self._rounds = [], []
        self._final_frame = -1
        self._closed = False
        self._failure = None
        if scale is not None:
            self.set_scale(scale)

    # ------------------------------------------------------------------ properties

    path = _read_only("_path", "Absolute path of the output file (str).")
    stage = _read_only("_stage", "The underlying ``Usd.Stage`` (for callers who want to add prims); None once "
                                 "saving failed.")
    every = _read_only("_every", "Write cadence in :meth:`record` calls (int).")
    iterations = _read_only("_iterations", "Relaxation iterations so far: :meth:`record` and :meth:`skip` calls "
                                           "(int).")
    frames = _read_only("_frames", "Number of time codes written so far (int); the last one is ``frames - 1``.")
    closed = _read_only("_closed", "Whether :meth:`close` has run, or saving failed (bool).")
    scale = _read_only("_scale", "The rod length the display is scaled to [m], None until known.")

    @property
    def rounds(self):
        """Rounds started so far, ``[(label, start_time_code), ...]``."""
        return list(self._rounds)

    @property
    def due(self) -> bool:
        """Whether the next :meth:`record` call will be written (so a caller can skip reading the
        nodes back for an iteration that :meth:`skip` counts instead)."""
        return self._frames == 0 or bool(self._pending_labels) or self._since_written + 1 >= self._every

    # ------------------------------------------------------------------ set-up

    def _check_open(self, where):
        if self._closed:
            why = f" (saving failed: {self._failure})" if self._failure else ""
            raise RuntimeError(f"UsdRecorder.{where}: recorder is closed{why}")

    def set_scale(self, scale):
        """Fix the display scale: the grid's rod length R [m] (widths, surface offset, rod
        tolerance). Once: a second call is ignored, so a recording's look never changes."""
        self._check_open("set_scale")
        if self._scale is not None:
            return
        self._scale = checks.positive(scale, "scale", "UsdRecorder.set_scale")
        self._writer.set_scale(self._scale, self._rod_tolerance * self._scale)
        self._draw_surfaces(SURFACE_OFFSET * self._scale)

    def set_surface(self, vertices, faces, *, normals=None):
        """The static true surface ``/World/Surface`` (no time samples), drawn a rod width behind
        its true place (see :func:`~warpgrid.usd.frame.author_surface`).

        Parameters
        ----------
        vertices : array_like, shape (V, 3), float
            Surface vertex positions in metres.
        faces : array_like, shape (F, 3), int
            Triangle vertex indices, counter-clockwise about the surface normal.
        normals : array_like, shape (V, 3), float, keyword-only, optional
            Unit vertex normals; default computed from the triangles.
        """
        self._add_surface("surface", vertices, faces, normals)

    def set_growth_surface(self, vertices, faces, *, normals=None):
        """The static band ``/World/GrowthSurface`` the grid grows on beyond the true edge (the
        extended surface less the true one), shown until :meth:`record_final`; arguments as for
        :meth:`set_surface`."""
        self._add_surface("growth_surface", vertices, faces, normals)
        visibility = self._prims["growth_surface"].GetVisibilityAttr()
        visibility.Set(UsdGeom.Tokens.inherited, Usd.TimeCode(0))
        visibility.Set(UsdGeom.Tokens.inherited)

    def _add_surface(self, key, vertices, faces, normals):
        self._check_open(f"set_{key}")
        v = checks.point_array(vertices, f"UsdRecorder.set_{key}", name="vertices")
        f = checks.index_array(faces, "faces", f"UsdRecorder.set_{key}", count=len(v), min_width=3)
        self._surfaces.append((key, v, f, normals))
        if self._scale is not None:  # else drawn once the scale (and so the offset) is known
            self._draw_surfaces(SURFACE_OFFSET * self._scale)

    def _draw_surfaces(self, offset: float):
        """Author the surfaces given so far, ``offset`` metres behind their true place."""
        for key, vertices, faces, normals in self._surfaces:
            author_surface(self._prims[key], vertices, faces, offset=offset, normals=normals,
                           where=f"UsdRecorder.set_{key}")
        self._surfaces.clear()

    def begin_round(self, label):
        """Mark that the next written frame starts a new round called ``label``.

        The next :meth:`record` call is written whatever ``every`` says, so each round's start
        has its own time code. Calling this twice without a frame in between gives two rounds
        with the same start.
        """
        self._check_open("begin_round")
        if not isinstance(label, str):
            raise TypeError(f"UsdRecorder.begin_round: label must be str, got {type(label).__name__}")
        self._pending_labels.append(label)

    # ------------------------------------------------------------------ frames

    def skip(self):
        """Count one relaxation iteration that is not due, without its nodes (see :attr:`due`)."""
        self._check_open("skip")
        self._iterations += 1
        self._since_written += 1

    def record(self, nodes, rods, faces, *, ids=None, state=None, rounds=None, rest=None, force=False):
        """Record one relaxation iteration; write it as a new time code if due.

        Parameters
        ----------
        nodes : array_like, shape (N, 3), float
            Node positions in metres (numpy, list or ``wp.array``).
        rods : array_like, shape (E, 2), int
            Node index pairs; ``None`` or empty for no rods.
        faces : (F, k) int array, or a tuple / list of such arrays and of single polygons
            Node indices per face; ``None`` or empty for no faces.
        ids, state, rounds : array_like, shape (N,), int, keyword-only, optional
            Stable node ids (default 0..N-1), state (``warpgrid.usd.style.STATE_*``, default
            fixed) and round of birth (default 0) of each node.
        rest : array_like, shape (E,), float, keyword-only, optional
            Rest length of each rod [m] (default the scale).
        force : bool, keyword-only
            Write this call even if ``every`` would skip it.

        Returns
        -------
        int or None
            The time code written, or ``None`` if this call was skipped.

        Raises
        ------
        ValueError
            On wrong shapes, non-integer or out-of-range indices, non-finite nodes.
        OSError
            When a periodic save fails (see the class).
        """
        self._check_open("record")
        # validate every call, written or not: a bad array should fail where it appears
        fr = self._frame(nodes, rods, faces, ids, state, rounds, rest, "UsdRecorder.record")
        self._iterations += 1
        self._since_written += 1
        if not (force or self._frames == 0 or self._pending_labels or self._since_written >= self._every):
            return None
        return self._write(fr, self._iterations - 1)

    def show(self, nodes, rods, faces, *, label, ids=None, state=None, rounds=None, rest=None):
        """Write a labelled time code that is no relaxation iteration (the base curves placed, a
        grid before its trimming); arguments as for :meth:`record`. Returns the time code."""
        self._check_open("show")
        fr = self._frame(nodes, rods, faces, ids, state, rounds, rest, "UsdRecorder.show")
        self.begin_round(label)
        return self._write(fr, max(self._iterations - 1, 0))

    def record_final(self, grid, *, label="final grid"):
        """Write the finished grid (a :class:`~warpgrid.grid.Grid`: its node ids, boundary nodes,
        boundary panels) as the last, labelled time code and as every attribute's default value;
        the growth surface is hidden from this time code on. Not a relaxation iteration. Returns
        the time code; the recorder takes no frame after it."""
        self._check_open("record_final")
        if self._final_frame >= 0:
            raise RuntimeError("UsdRecorder.record_final: the final grid is recorded already")
        self.set_scale(grid.R)  # ignored when known
        fr = grid_frame(grid)
        self.begin_round(label)
        self._final_frame = t = self._write(fr, max(self._iterations - 1, 0))
        self._writer.flush()
        self._writer.write_default(fr)
        self._prims["growth_surface"].GetVisibilityAttr().Set(UsdGeom.Tokens.invisible, Usd.TimeCode(t))
        self._prims["growth_surface"].GetVisibilityAttr().Set(UsdGeom.Tokens.invisible)
        self._iteration_attr.Set(max(self._iterations - 1, 0))
        return t

    def _frame(self, nodes, rods, faces, ids, state, rounds, rest, where) -> Frame:
        fr = frame(nodes, rods, faces, ids=ids, state=state, rounds=rounds, rest=rest, where=where)
        if self._final_frame >= 0:
            raise RuntimeError(f"{where}: the final grid is recorded; no frame comes after it")
        if self._scale is None and _median_rod(fr) is not None:
            self.set_scale(_median_rod(fr) if rest is None else float(np.median(fr.rest)))
        if rest is None and self._scale is not None:
            fr = replace(fr, rest=np.full(len(fr.rods), self._scale, np.float32))
        return fr

    def _write(self, fr: Frame, iteration: int) -> int:
        t = self._frames
        self._writer.write(fr, t)
        self._iteration_attr.Set(int(iteration), Usd.TimeCode(t))
        self._rounds += [(label, t) for label in self._pending_labels]
        self._pending_labels.clear()
        self._frames += 1
        self._since_written = 0
        if self._save_every is not None and self._frames % self._save_every == 0:
            self._save()
        return t

    # ------------------------------------------------------------------ saving

    def _metadata(self) -> dict:
        return {
            "round_labels": Vt.StringArray([label for label, _ in self._rounds]),
            "round_starts": Vt.IntArray([start for _, start in self._rounds]),
            "iterations": int(self._iterations),
            "frames": int(self._frames),
            "every": int(self._every),
            "final_frame": int(self._final_frame),
            "scale": float(self._scale or 0.0),
            "rod_tolerance": float(self._rod_tolerance * (self._scale or 0.0)),
            "deviation_scale": float(DEVIATION_SCALE),
            "states": Vt.StringArray(list(STATE_NAMES)),
        }

    def _save(self):
        """Write time range + metadata and save, so a partial file is already usable. A failed
        save (a full disk) leaves the layer unusable (reading or saving it again crashes), so the
        recorder lets go of it at once, removes the file and raises OSError."""
        stage = self._stage
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(max(self._frames - 1, 0))
        stage.SetTimeCodesPerSecond(TIME_CODES_PER_SECOND)
        stage.SetFramesPerSecond(TIME_CODES_PER_SECOND)
        layer = stage.GetRootLayer()
        data = dict(layer.customLayerData)
        data[METADATA_KEY] = self._metadata()
        layer.customLayerData = data
        del stage, layer  # no handle on the layer may outlive a failed save (see _fail)
        try:
            self._write_layer()
        except RuntimeError as err:  # pxr's Tf.ErrorException
            self._fail(_first_error(err))
            raise OSError(f"UsdRecorder: saving {self._path} failed ({self._failure}); the recording stopped "
                          f"and the incomplete file was removed") from None

    def _write_layer(self):
        """Save the stage (one seam, so a test can make it fail)."""
        self._stage.Save()

    def _fail(self, why: str):
        """Let go of the stage after a failed save without touching it again, and remove the file."""
        self._failure = why
        self._closed = True
        self._stage = self._prims = self._writer = self._iteration_attr = None
        gc.collect()  # the layer goes with its last handle
        if os.path.exists(self._path):
            os.remove(self._path)

    def close(self):
        """Write the key the rods still owe, the time range and the round metadata, and save.
        Idempotent; after a failed save it does nothing."""
        if self._closed:
            return
        self._draw_surfaces(0.0)  # surfaces of a recording that never learnt its scale: where they are
        self._writer.flush()
        self._save()
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        # close on errors too: a partial recording is what one wants to inspect; but a failed
        # save must not hide the error already on its way
        if exc_type is None:
            self.close()
            return False
        try:
            self.close()
        except OSError as err:
            warnings.warn(str(err), RuntimeWarning, stacklevel=2)
        return False

    def __repr__(self):
        state = "closed" if self._closed else "open"
        return (f"UsdRecorder({self._path!r}, every={self._every}, iterations={self._iterations}, "
                f"frames={self._frames}, rounds={len(self._rounds)}, {state})")


# --------------------------------------------------------------------------- static files


def _write_static(path, fr: Frame, scale: float | None, surface) -> str:
    stage, prims = new_stage(path)
    writer = FrameWriter(prims)
    scale = scale or _median_rod(fr)
    if scale:
        writer.set_scale(scale)
    if surface is not None:
        vertices, tris = surface[:2]
        author_surface(prims["surface"], vertices, tris, offset=SURFACE_OFFSET * (scale or 0.0), where="write_grid",
                       normals=surface[2] if len(surface) > 2 else None)
    writer.write_default(fr)
    stage.Save()
    return path


def write_grid(path, nodes, rods, faces, *, surface=None, ids=None, state=None, rounds=None, rest=None):
    """Write one grid as a static stage (default values, no time samples).

    Parameters
    ----------
    path : str or os.PathLike
        Output file ending in ``.usdc``, ``.usda`` or ``.usd``; overwritten.
    nodes : array_like, shape (N, 3), float
        Node positions in metres.
    rods : array_like, shape (E, 2), int
        Node index pairs; ``None`` or empty for none.
    faces : (F, k) int array, or a tuple / list of such arrays and of single polygons
        Node indices per face; ``None`` or empty for none.
    surface : tuple (vertices (V, 3), triangles (F, 3)[, normals (V, 3)]), optional
        The surface for ``/World/Surface``.
    ids, state, rounds, rest : keyword-only, optional
        As for :meth:`UsdRecorder.record` (rest default: the median rod length).

    Returns
    -------
    str
        The absolute path written.
    """
    path = _check_path(path)
    fr = frame(nodes, rods, faces, ids=ids, state=state, rounds=rounds, rest=rest, where="write_grid")
    if rest is None and _median_rod(fr) is not None:
        fr = replace(fr, rest=np.full(len(fr.rods), _median_rod(fr), np.float32))
    return _write_static(path, fr, None, surface)


def write_final_grid(path, grid, *, surface=None):
    """Write a finished :class:`~warpgrid.grid.Grid` as a static stage, the recording's final time
    code without the animation: ``grid_final.usdc`` beside a run's ``grid.usdc``.

    Default values only (no time samples), in the same layout and look as the recording: stable
    node ``ids``, nodes coloured by state (fixed, boundary), rods by (l - l0) / l0 with the rest
    lengths, rounds and states as primvars, faces and boundary panels in one mesh, widths at the
    grid's R.

    Parameters
    ----------
    path : str or os.PathLike
        Output file ending in ``.usdc``, ``.usda`` or ``.usd``; overwritten.
    grid : Grid
        The grid.
    surface : Surface, keyword-only, optional
        Its true surface (``vertices``, ``faces``, ``vertex_normals``) for ``/World/Surface``.

    Returns
    -------
    str
        The absolute path written.

    Examples
    --------
    >>> with wg.UsdRecorder(out / "grid.usdc") as rec:                      # doctest: +SKIP
    ...     grid = wg.pbpm(roof, 2.0, recorder=rec)
    >>> wg.usd.write_final_grid(out / "grid_final.usdc", grid, surface=roof)  # doctest: +SKIP
    """
    mesh = None if surface is None else (surface.vertices, surface.faces, getattr(surface, "vertex_normals", None))
    return _write_static(_check_path(path), grid_frame(grid), float(grid.R), mesh)
