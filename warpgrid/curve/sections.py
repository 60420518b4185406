"""Plane sections of a surface as base curves: the mesh cut by a plane (vertical, or through the
surface normal at a point), chained."""

from __future__ import annotations

import math

import numpy as np
import trimesh

from ..errors import GridError
from ..geometry.distance import point_segment_distance
from ..geometry.merging import merge_close

__all__ = ["section", "vertical_section"]

_WELD_REL = 1e-9  # plane-section endpoints closer than this fraction of the surface diagonal are one node


def vertical_section(surface, point: np.ndarray, heading: float, who: str) -> np.ndarray:
    """The section polyline (K, 3) of the vertical plane at `heading` degrees through point."""
    rad = math.radians(heading)
    along = np.array([math.cos(rad), math.sin(rad), 0.0])
    try:
        return section(surface, point, along, np.array([0.0, 0.0, 1.0]))
    except ValueError:
        raise GridError(
            f"{who}: the vertical plane at {heading:g} deg through {point.tolist()} misses the surface"
        ) from None


def section(surface, point: np.ndarray, along: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The section polyline (K, 3) of the plane through `point` spanned by the directions `along`
    and `up` (unit (3,) vectors, not parallel): the piece passing nearest `point`, oriented so that
    it runs along `along` there; a closed one cut open at its vertex farthest from `point`.
    Raises ValueError where the plane misses the surface. Computed once per surface and plane
    (``Surface.derived``): the default base curves try each plane of a heading pair twice."""
    key = f"section {point.tobytes().hex()} {along.tobytes().hex()} {up.tobytes().hex()}"
    return surface.derived(key, lambda: _section(surface, point, along, up)).copy()


def _section(surface, point: np.ndarray, along: np.ndarray, up: np.ndarray) -> np.ndarray:
    """:func:`section`, computed."""
    plane_normal = np.cross(along, up)
    plane_normal /= np.linalg.norm(plane_normal)
    segments = _mesh_plane(surface.mesh, plane_normal, point)
    if len(segments) == 0:
        raise ValueError("the plane misses the surface")
    chains = _chains(np.asarray(segments, dtype=np.float64) - surface.origin, _WELD_REL * surface.diagonal)
    chains = [c + surface.origin for c in chains]
    gaps = [point_segment_distance(point, c[:-1], c[1:]) for c in chains]
    best = int(np.argmin([g.min() for g in gaps]))
    chain, nearest = chains[best], int(np.argmin(gaps[best]))
    if len(chain) > 2 and np.array_equal(
        chain[0], chain[-1]
    ):  # closed: cut at the vertex farthest from point
        far = int(np.argmax(np.linalg.norm(chain[:-1] - point, axis=1)))
        nearest = (nearest - far) % (len(chain) - 1)
        chain = np.roll(chain[:-1], -far, axis=0)
        chain = np.vstack([chain, chain[:1]])
    return chain if np.dot(chain[nearest + 1] - chain[nearest], along) >= 0 else chain[::-1]


def _mesh_plane(mesh: trimesh.Trimesh, normal: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """``trimesh.intersections.mesh_plane(mesh, normal, origin)``, the same segments in the same
    order, given only the faces the plane can cut (a vertex on it or on each side, with trimesh's
    own dot products and tolerance): the rest cost it a sort per face."""
    dots = np.dot(mesh.vertices - origin, normal)  # as mesh_plane computes them
    signs = np.zeros(len(dots), dtype=np.int8)
    signs[dots < -trimesh.tol.merge] = -1
    signs[dots > trimesh.tol.merge] = 1
    f = signs[mesh.faces].T
    cut = np.flatnonzero((f[0] != f[1]) | (f[1] != f[2]) | (f[0] == 0))
    return trimesh.intersections.mesh_plane(mesh, normal, origin, local_faces=cut, cached_dots=dots)


def _chains(segments: np.ndarray, tol: float) -> list[np.ndarray]:
    """Chain segments (S, 2, 3) into polylines; endpoints within ~tol are welded.

    Chains end where a node has one or more than two segments; a closed
    chain repeats its first point at the end.
    """
    flat = segments.reshape(-1, 3)
    node = merge_close(flat, tol).reshape(-1, 2)
    edges = np.unique(np.sort(node[node[:, 0] != node[:, 1]], axis=1), axis=0).tolist()
    incident: dict[int, list[int]] = {}
    for e, (a, b) in enumerate(edges):
        incident.setdefault(a, []).append(e)
        incident.setdefault(b, []).append(e)
    used = [False] * len(edges)
    ends = [v for v, es in incident.items() if len(es) != 2]
    paths = []
    for v0 in ends + list(incident):  # open chains from their ends first, then the loops
        for e0 in incident[v0]:
            if used[e0]:
                continue
            path, v, e = [v0], v0, e0
            while True:
                used[e] = True
                v = edges[e][0] + edges[e][1] - v
                path.append(v)
                if len(incident[v]) != 2:
                    break
                e = next((f for f in incident[v] if not used[f]), None)
                if e is None:
                    break
            paths.append(flat[path])
    return paths

