"""What pbpm and cbpm check before they grow: that the run can end well and in bounded time.

A design tool is fed whatever comes out of a CAD program or a scanner. Before a single node moves,
a run checks that the surface is one piece, that R fits the surface, that the grid fits the node
budget (with the estimate in the message) and that the units look like metres; CBPM checks that
its base curves cross at an angle that can make quads and that the band they need stays bounded.
Each refusal is a :class:`~warpgrid.errors.GridError` saying what is wrong and what to do; a
surface that looks like millimetres gets a :class:`~warpgrid.errors.GrowthWarning`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..checks import boolean, integer, number, positive
from ..errors import GridError, GrowthWarning
from ..geometry.merging import connected_components
from ..growth import RelaxSettings
from ..sizing import Schedule, as_schedule
from ..surface import Surface

__all__ = [
    "MAX_NODES",
    "MIN_BASE_ANGLE",
    "Hole",
    "check_base_angle",
    "check_budget",
    "check_device",
    "check_margin",
    "check_R_fits",
    "check_options",
    "check_schedule",
    "check_surface_and_R",
    "estimate_nodes",
    "front_estimate",
    "holes",
    "name_fold_nodes",
    "near_hole",
    "report_quadrants",
    "round_cap",
]

MAX_NODES = 2_000_000
"""Default node budget of a run: about 2 million nodes (~1 GB of node buffers and neighbour
lists); pass ``max_nodes`` to go beyond."""

HEX_CELL = math.sqrt(3.0) / 2.0
"""Surface area per node of a triangular (hex) lattice, in R^2."""

DEBRIS = 0.01
"""Pieces of a surface smaller than this share of its area are debris (warned about, not refused)."""

MM_REACH = 2000.0
"""A surface at least this many R across and over a kilometre wide looks like millimetres."""

MIN_BASE_ANGLE = 15.0
"""CBPM refuses base curves crossing at a smaller angle [degrees]: the quads would be slivers."""

MAX_MARGIN = 2.0
"""CBPM's covering band may reach at most this many surface diagonals beyond the boundary."""


def check_device(device, where: str):
    """``device`` as a Warp device (None stays None), else GridError naming the devices there are."""
    if device is None:
        return None
    try:
        return wp.get_device(device)
    except (RuntimeError, ValueError, TypeError):
        there = ", ".join(d.alias for d in wp.get_devices())
        raise GridError(f"{where}: no Warp device {device!r} on this machine (devices: {there})") from None


def check_surface_and_R(surface, R, where: str, device=None) -> tuple[Surface, float]:
    """The two arguments every method takes, checked: a Surface, on `device` when one is given
    (else on its own device: the device comes from the data), and a rod length R > 0 [m]."""
    if not isinstance(surface, Surface):
        raise GridError(f"{where}: surface must be a warpgrid.Surface (Surface.load(path), Surface.height_field(...)), "
                        f"got {type(surface).__name__}")
    R = positive(R, "R", where)
    device = check_device(device, where)
    return (surface if device is None else surface.on(device)), R


def check_R_fits(surface: Surface, R: float, where: str):
    """GridError unless R [m] fits the surface: under half its largest extent, with room for a
    few nodes (a larger R gives a grid of one to four nodes)."""
    extent = surface.bounds[1] - surface.bounds[0]
    size = float(extent.max())
    if R > 0.5 * size or surface.area < 3.0 * HEX_CELL * R * R:
        raise GridError(f"{where}: R = {R:g} m is too large for this surface ({_size_text(extent)}, "
                        f"{surface.area:.4g} m^2): a grid needs R below about half the surface's size; "
                        f"try R <= {_fitting_R(surface, size):.3g} m")


@dataclass(frozen=True)
class Options:
    """The run options both methods share, checked."""

    seed: int
    settings: RelaxSettings
    trim: bool
    merge: float
    extension: float


def check_options(where: str, *, seed, settings, default: RelaxSettings, trim, merge, extension, progress,
                  recorder) -> Options:
    """The options pbpm and cbpm share, checked once (GridError naming the argument)."""
    if settings is not None and not isinstance(settings, RelaxSettings):
        raise GridError(f"{where}: settings must be a warpgrid.RelaxSettings, got {type(settings).__name__}")
    if progress is not None and not callable(progress):
        raise GridError(f"{where}: progress must be a function taking a dict, got {type(progress).__name__}")
    for method in ("begin_round", "record") if recorder is not None else ():
        if not callable(getattr(recorder, method, None)):
            raise GridError(f"{where}: recorder must be a warpgrid.UsdRecorder, got {type(recorder).__name__}")
    return Options(seed=integer(seed, "seed", where, minimum=0), settings=settings or default,
                   trim=boolean(trim, "trim", where), merge=number(merge, "merge", where, minimum=0.0),
                   extension=positive(extension, "extension", where))


def check_schedule(value, name: str, where: str) -> Schedule:
    """A size schedule (``warpgrid.sizing``) from ``value``, else GridError naming the argument."""
    try:
        return as_schedule(value)
    except (TypeError, ValueError) as err:
        raise GridError(f"{where}: {name}: {err}") from None


def check_budget(surface: Surface, R: float, where: str, *, max_nodes, margin: float, angle: float = 60.0) -> int:
    """The node estimate of a run (see :func:`estimate_nodes`), checked against ``max_nodes``; also
    refuses an R too large for the surface (:func:`check_R_fits`) and a surface of several pieces,
    and warns when the surface looks like millimetres.

    Returns the estimate. Raises GridError when the estimate passes ``max_nodes``, naming the
    estimate and the R that would fit.
    """
    max_nodes = integer(max_nodes, "max_nodes", where, minimum=1)
    check_R_fits(surface, R, where)
    _check_pieces(surface, where)
    looks_mm = _looks_like_mm(surface, R)
    units = (f"; the surface is {_size_text(surface.bounds[1] - surface.bounds[0])}: if its units are "
             "millimetres, load it with Surface.load(path, units='mm') (units = \"mm\" in a scene's [surface])")
    if looks_mm:
        warnings.warn(f"{where}: the surface is {surface.diagonal:.4g} m across for R = {R:g} m; "
                      f"{units.split(': ', 1)[1]}", GrowthWarning, stacklevel=3)
    estimate = estimate_nodes(surface, R, margin=margin, angle=angle)
    if estimate > max_nodes:
        fits = R * math.sqrt(estimate / max_nodes)
        raise GridError(f"{where}: about {estimate:,} nodes at R = {R:g} m on {surface.area:.4g} m^2 (with the "
                        f"growth band), over max_nodes = {max_nodes:,}; use R >= {fits:.3g} m or pass a larger "
                        f"max_nodes{units if looks_mm else ''}")
    return estimate


def estimate_nodes(surface: Surface, R: float, *, margin: float = 0.0, angle: float = 60.0) -> int:
    """Nodes a grid of rod length R [m] grows on ``surface`` and a band ``margin`` [m] beyond its
    boundary: the area over the area of one lattice cell, R^2 sin(angle) (a triangular lattice's
    node holds sqrt(3)/2 R^2; a CBPM quad with base curves ``angle`` degrees apart R^2 sin(angle))."""
    perimeter = float(np.linalg.norm(surface.boundary_segments[:, 1] - surface.boundary_segments[:, 0], axis=1).sum())
    area = surface.area + perimeter * margin + math.pi * margin * margin * (perimeter > 0)
    cell = R * R * max(math.sin(math.radians(angle)), 1e-6)
    return int(math.ceil(area / cell)) + 1


def round_cap(estimate: int) -> int:
    """The cap on rings (fronts) of a run without ``max_rings``: well past the estimate, so only a
    runaway growth meets it."""
    return 4 * int(estimate) + 20


def check_base_angle(b1, b2, s1: float, s2: float, origin, where: str, *, minimum: float = MIN_BASE_ANGLE) -> float:
    """The angle [degrees, 0-90] between the base curves at their crossing O; GridError when it is
    under ``minimum`` (nearly parallel curves, a curve and itself or its reverse): their quads
    would be slivers and the band covering the quadrants would run far away."""
    t1, t2 = b1.tangent_at(s1), b2.tangent_at(s2)
    cos = abs(float(np.dot(t1, t2)) / (np.linalg.norm(t1) * np.linalg.norm(t2)))
    angle = math.degrees(math.acos(min(1.0, cos)))
    if angle < minimum:
        at = ", ".join(f"{v:.3g}" for v in origin)
        raise GridError(f"{where}: the base curves cross at {angle:.1f} degrees at O = ({at}), nearly parallel; "
                        f"CBPM needs them at least {minimum:g} degrees apart (60-90 works best): "
                        "pick two curves that cross at a wider angle")
    return angle


def check_margin(margin: float, surface: Surface, angle: float, where: str) -> float:
    """CBPM's covering band [m], bounded: GridError when it runs past :data:`MAX_MARGIN` surface
    diagonals (base curves too short or too slanted to span the surface)."""
    if not math.isfinite(margin) or margin > MAX_MARGIN * surface.diagonal:
        raise GridError(f"{where}: the base curves (crossing at {angle:.1f} degrees) would have to run "
                        f"{margin:.4g} m past the boundary to span the surface ({surface.diagonal:.4g} m across); "
                        "use base curves that cross nearer the middle, at a wider angle, or trim=False")
    return margin


def front_estimate(surface: Surface, b1, b2, s1: float, s2: float, origin, R: float, margin: float) -> int:
    """Fronts |i| + |j| = k a CBPM run needs to reach the farthest surface point and the growth
    band ``margin`` [m] beyond it, measured in the tangent plane at O along the two base curves: a
    length for progress bars."""
    axes = np.stack([b1.tangent_at(s1), b2.tangent_at(s2)], axis=1)  # (3, 2)
    ab = np.linalg.lstsq(axes, (surface.vertices - origin).T, rcond=None)[0].T
    return max(2, int(math.ceil((np.abs(ab).sum(axis=1).max() + margin) / R)) + 1)


EMPTY_QUADRANT = 0.1
"""A CBPM quadrant with fewer nodes than this share of the fullest one's is reported."""


def report_quadrants(coords: np.ndarray, stops: list, base_points: dict, where: str) -> dict:
    """Nodes per CBPM quadrant (lattice ``coords`` (N, 2) of the grown nodes); a GrowthWarning for
    each quadrant left empty or nearly so, saying where its branches stopped and why (the stops'
    reasons, a base curve ending at O). Returns {"+i+j": count, ...}."""
    counts = {}
    for si in (1, -1):
        for sj in (1, -1):
            counts[(si, sj)] = int(np.sum((np.sign(coords[:, 0]) == si) & (np.sign(coords[:, 1]) == sj)))
    most = max(counts.values())
    name = {1: "+", -1: "-"}
    said = []
    for (si, sj), count in counts.items():
        if count >= EMPTY_QUADRANT * most or most == 0:
            continue
        halves = (("B1", "i", si), ("B2", "j", sj))
        why = [f"the base curve {curve} ends at O on its {name[sign]}{axis} side"
               for curve, axis, sign in halves if not base_points.get(f"{axis}{name[sign]}")]
        mine = [st for st in stops if np.sign(st["node"][0]) in (0, si) and np.sign(st["node"][1]) in (0, sj)]
        if mine:
            first = min(mine, key=lambda st: st["front"])
            why.append(f"its branches stopped ({', '.join(sorted({st['reason'] for st in mine}))}), first at node "
                       f"{tuple(first['node'])} in front {first['front']}")
        said.append(f"quadrant ({name[si]}i, {name[sj]}j) holds {count} nodes: {'; '.join(why) or 'no room'}")
    if said:
        warnings.warn(f"{where}: {len(said)} quadrant(s) nearly empty against {most} nodes in the fullest: "
                      f"{' | '.join(said)} (grid.meta['stops'])", GrowthWarning, stacklevel=4)
    return {f"{name[si]}i{name[sj]}j": count for (si, sj), count in counts.items()}


def name_fold_nodes(grid, folds: list) -> None:
    """Give each fold report the indices of its nodes in the returned ``grid`` (``"grid_nodes"``,
    -1 for a node the grid no longer has: a ring dropped on a fold, a node merged by trimming),
    found by lattice coordinates among the grown nodes (``rounds`` >= 0)."""
    where = {}
    if any(fold.get("coords") for fold in folds):  # the table only where a fold names a node
        grown = np.flatnonzero(grid.rounds >= 0)
        where = {tuple(c): int(i) for c, i in zip(grid.lattice[grown].tolist(), grown)}
    for fold in folds:
        fold["grid_nodes"] = [where.get(tuple(c), -1) for c in fold.get("coords", [])]


@dataclass(frozen=True)
class Hole:
    """A hole of a surface: an inner boundary loop."""

    centre: np.ndarray
    """(3,) the centroid of its loop [m]."""
    width: float
    """Its largest extent [m]."""
    loop: np.ndarray
    """(K, 3) the loop [m]."""


def holes(surface: Surface) -> list[Hole]:
    """The holes of a one-piece surface: every boundary loop but the longest (the outer edge)."""
    loops = surface.boundary_loops
    if len(loops) < 2:
        return []
    lengths = [float(np.linalg.norm(np.roll(lp, -1, axis=0) - lp, axis=1).sum()) for lp in loops]
    outer = int(np.argmax(lengths))
    return [Hole(lp.mean(axis=0), float(np.ptp(lp, axis=0).max()), lp) for k, lp in enumerate(loops) if k != outer]


def near_hole(surface: Surface, points: np.ndarray, reach: float) -> Hole | None:
    """The hole nearest to any of ``points`` (M, 3) [m] if one comes within ``reach`` [m]."""
    best, best_d = None, reach
    for hole in holes(surface):
        d = np.linalg.norm(points[:, None, :] - hole.loop[None, :, :], axis=2).min() if len(points) else np.inf
        if d <= best_d:
            best, best_d = hole, d
    return best


def _check_pieces(surface: Surface, where: str):
    """GridError for a surface of several pieces (a grid grows on one); debris is only warned of."""
    areas = surface.derived("piece areas", lambda: _piece_areas(surface))  # 1.2 ms on the roof: once
    if len(areas) < 2:
        return
    if areas[1] >= DEBRIS * surface.area:
        shown = ", ".join(f"{a:.4g}" for a in areas[:4]) + (", ..." if len(areas) > 4 else "")
        raise GridError(f"{where}: the surface has {len(areas)} separate pieces ({shown} m^2); a grid grows on one "
                        "piece: split the mesh (trimesh's mesh.split()) and grid each piece on its own")
    warnings.warn(f"{where}: the surface has {len(areas) - 1} tiny loose pieces ({areas[1:].sum():.3g} m^2 in all) "
                  "that the grid ignores", GrowthWarning, stacklevel=4)


def _piece_areas(surface: Surface) -> np.ndarray:
    """The areas [m^2] of the surface's connected pieces, largest first."""
    faces = surface.faces.astype(np.int64)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    component = connected_components(len(surface.vertices), edges)[faces[:, 0]]
    _, piece = np.unique(component, return_inverse=True)
    return np.sort(np.bincount(piece, weights=surface.face_areas))[::-1]


def _looks_like_mm(surface: Surface, R: float) -> bool:
    return surface.diagonal >= 1000.0 and surface.diagonal >= MM_REACH * R


def _size_text(extent: np.ndarray) -> str:
    return " x ".join(f"{v:.4g}" for v in extent) + " m"


def _fitting_R(surface: Surface, size: float) -> float:
    return min(0.5 * size, math.sqrt(surface.area / (3.0 * HEX_CELL)))
