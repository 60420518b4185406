"""Read warpgrid USD files back: the grid at a time code, the time codes, the rounds; and the
stage opener and world transform that surfaces and curves read their prims with."""

from __future__ import annotations

import os

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..errors import GridError
from .layout import FACES_PATH, METADATA_KEY, NODES_PATH, ROD_INDICES_ATTR, RODS_PATH

__all__ = ["open_stage", "read_frame", "read_metadata", "read_node_ids", "read_rounds", "read_time_codes",
           "to_world_metres"]


def open_stage(path, who: str = "warpgrid.usd"):
    """Open a USD stage for reading; GridError (a ValueError) naming `who` if it cannot be opened."""
    from pxr import Tf

    path = os.path.abspath(os.fspath(path))
    try:
        stage = Usd.Stage.Open(path)
    except Tf.ErrorException as err:
        raise GridError(f"{who}: cannot open USD stage {path}: {err}") from None
    if stage is None:
        raise GridError(f"{who}: cannot open USD stage {path}")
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


def read_metadata(path) -> dict:
    """The recording's facts in its layer metadata (``customLayerData["warpgrid"]``): round labels
    and starts, ``iterations`` (relaxation iterations), ``frames`` (time codes), ``every``,
    ``final_frame`` (time code of the final grid, -1 none), ``scale`` and ``rod_tolerance`` [m],
    ``deviation_scale``, ``states``; empty for a static file."""
    layer = Sdf.Layer.FindOrOpen(os.path.abspath(os.fspath(path)))
    if layer is None:
        raise OSError(f"cannot open USD layer {os.fspath(path)!r}")
    return {key: (list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value)
            for key, value in dict(layer.customLayerData.get(METADATA_KEY, {})).items()}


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
    meta = read_metadata(path)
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


def _time(points_attr, time):
    """``time`` as a Usd.TimeCode; None means the last sample, or the default of a static file."""
    if time is None:
        samples = points_attr.GetTimeSamples()
        return Usd.TimeCode(samples[-1]) if samples else Usd.TimeCode.Default()
    return time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(float(time))


def read_node_ids(path, time=None) -> np.ndarray:
    """(N,) int64 stable node ids at a time code (``time`` as for :func:`read_frame`); 0..N-1 for
    a file without ids."""
    stage = open_stage(path)
    nodes = UsdGeom.Points.Get(stage, NODES_PATH)
    time = _time(nodes.GetPointsAttr(), time)
    ids = nodes.GetIdsAttr().Get(time)
    if ids is None:
        return np.arange(len(nodes.GetPointsAttr().Get(time) or []), dtype=np.int64)
    return np.asarray(ids, dtype=np.int64)


def read_frame(path, time=None):
    """Read the grid shown at one time code.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :class:`UsdRecorder` or :func:`write_grid`.
    time : int, float or Usd.TimeCode, optional
        Time code; ``None`` means the last sampled one (the final grid), or the
        default values of a single-frame file; ``Usd.TimeCode.Default()`` the default values
        (a recording's final grid).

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
    time = _time(points_attr, time)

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
