"""Base curves read from USD: NurbsCurves and BasisCurves prims (linear and cubic)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GridError

__all__ = ["read_usd_curve"]

_CUBIC_SAMPLES = 64  # samples per segment of a cubic USD BasisCurves

# cubic segment basis matrices: point(t) = [1, t, t^2, t^3] @ M @ (P0, P1, P2, P3)
_CUBIC_BASIS = {
    "bezier": np.array([[1, 0, 0, 0], [-3, 3, 0, 0], [3, -6, 3, 0], [-1, 3, -3, 1]]) / 1.0,
    "bspline": np.array([[1, 4, 1, 0], [-3, 0, 3, 0], [3, -6, 3, 0], [-1, 3, -3, 1]]) / 6.0,
    "catmullRom": np.array([[0, 2, 0, 0], [-1, 0, 1, 0], [2, -5, 4, -1], [-1, 3, -3, 1]]) / 2.0,
}


def read_usd_curve(path, prim: str | None, who: str) -> np.ndarray:
    """Points (K, 3) world [m] of the first curve of a curve prim (see :meth:`Curve.from_usd
    <warpgrid.curve.Curve.from_usd>`); FileNotFoundError or GridError naming ``who``."""
    from pxr import Usd, UsdGeom

    from ..usd import open_stage, to_world_metres

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{who}: no such file: {path}")
    stage = open_stage(path, who)
    curve_prim = _curve_prim(stage, path, prim, who)
    time = Usd.TimeCode.Default()
    if curve_prim.IsA(UsdGeom.NurbsCurves):
        local = _usd_nurbs(UsdGeom.NurbsCurves(curve_prim), time, f"{who}: {curve_prim.GetPath()}")
    else:
        local = _usd_basis(UsdGeom.BasisCurves(curve_prim), time, f"{who}: {curve_prim.GetPath()}")
    return to_world_metres(stage, curve_prim, local, time)


def _curve_prim(stage, path: Path, prim_path: str | None, who: str):
    from pxr import UsdGeom

    def is_curve(p):
        return p.IsValid() and (p.IsA(UsdGeom.NurbsCurves) or p.IsA(UsdGeom.BasisCurves))

    if prim_path is not None:
        prim = stage.GetPrimAtPath(prim_path)
        if not is_curve(prim):
            raise GridError(f"{who}: {path} has no UsdGeom.NurbsCurves or BasisCurves prim at {prim_path}")
        return prim
    prim = next((p for p in stage.Traverse() if is_curve(p)), None)
    if prim is None:
        raise GridError(f"{who}: {path} holds no UsdGeom.NurbsCurves or BasisCurves prim")
    return prim


def _first_curve(curves, time, where: str) -> tuple[np.ndarray, int]:
    """Points (all curves of the prim) and the vertex count of its first curve."""
    points = np.asarray(curves.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    counts = list(curves.GetCurveVertexCountsAttr().Get(time) or [])
    if not counts or counts[0] < 2 or counts[0] > len(points):
        raise GridError(f"{where}: curveVertexCounts {counts[:4]} do not fit its {len(points)} points")
    return points, int(counts[0])


def _usd_nurbs(curves, time, where: str) -> np.ndarray:
    points, count = _first_curve(curves, time, where)
    order = list(curves.GetOrderAttr().Get(time) or [])
    knots = np.asarray(curves.GetKnotsAttr().Get(time) or [], dtype=np.float64)
    weights = np.asarray(curves.GetPointWeightsAttr().Get(time) or [], dtype=np.float64)
    if not order:
        raise GridError(f"{where}: NurbsCurves has no order")
    if len(knots) < count + order[0]:
        raise GridError(f"{where}: needs {count + order[0]} knots for its first curve, has {len(knots)}")
    from .curve import Curve  # the polyline the NURBS samples make (duplicates dropped)

    try:
        return Curve.from_nurbs(
            points[:count], order[0] - 1, knots[: count + order[0]], weights[:count] if len(weights) else None
        ).points
    except ValueError as err:
        raise GridError(f"{where}: {err}") from None


def _usd_basis(curves, time, where: str) -> np.ndarray:
    points, count = _first_curve(curves, time, where)
    points = points[:count]
    kind, basis, wrap = (
        str(a.Get(time)) for a in (curves.GetTypeAttr(), curves.GetBasisAttr(), curves.GetWrapAttr())
    )
    if kind == "linear":
        return np.vstack([points, points[:1]]) if wrap == "periodic" else points
    if basis not in _CUBIC_BASIS:
        raise GridError(f"{where}: unsupported cubic basis {basis!r}")
    windows = _cubic_windows(points, basis, wrap)
    if not len(windows):
        raise GridError(f"{where}: too few points ({count}) for a {wrap} cubic {basis} curve")
    t = np.linspace(0.0, 1.0, _CUBIC_SAMPLES + 1)
    powers = t[:, None] ** np.arange(4)  # (S, 4)
    samples = np.einsum("sa,ab,wbk->wsk", powers, _CUBIC_BASIS[basis], windows)  # (W, S, 3)
    return np.vstack([samples[:, :-1].reshape(-1, 3), samples[-1, -1]])


def _cubic_windows(points: np.ndarray, basis: str, wrap: str) -> np.ndarray:
    """The four control points of each cubic segment, (W, 4, 3), following the USD wrap rules."""
    if basis == "bezier":
        p = np.vstack([points, points[:1]]) if wrap == "periodic" else points
        starts = np.arange(0, len(p) - 3, 3)
    else:
        if wrap == "periodic":
            p = np.vstack([points, points[:3]])
        elif wrap == "pinned":
            p = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
        else:
            p = points
        starts = np.arange(len(p) - 3)
    return p[starts[:, None] + np.arange(4)]

