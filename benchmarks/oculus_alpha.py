"""Where the oculus roof's interior alpha' comes from (issue 10): PBPM's interior rods measured by
their distance from the seam, by the slope of the surface under them and by their ring, beside
domes with the same slopes.

    python benchmarks/oculus_alpha.py          # prints the tables and appends them to RESULTS.md

alpha' = std / mean of the rod lengths (eq. 12), over the interior rods (rods of lattice faces
whose nodes all lie at least R from the boundary, as ``wg.evaluate`` takes them) in each bin. The
total Gaussian curvature of the interior (angle defects, positive for a dome, negative for a
saddle) says how much curvature the lattice must absorb: the oculus's funnel and outer slope are
saddle-shaped.
"""

from __future__ import annotations

import numpy as np
from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.growth.fronts import surface_normals

R = 2.0
SLOPES = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 90.0)  # degrees from the horizontal
SEAM_BINS = (0.0, 2.0, 4.0, 8.0, np.inf)  # distance from the nearest seam node, times R
RING_BINS = (0, 5, 10, 15, 20, 10**6)

SURFACES = {
    "oculus (60-degree wall)": lambda: builders.oculus(),
    "oculus, 30-degree wall": lambda: builders.oculus(wall=30.0),
    "oculus, 15-degree wall": lambda: builders.oculus(wall=15.0),
    "roof (plain dome)": lambda: builders.roof(),
    "sphere cap 30 m over 15 m (default, 30-degree edge)": lambda: builders.sphere_cap(),
    "sphere cap 30 m over 26 m (60-degree edge)": lambda: builders.sphere_cap(footprint_radius=26.0),
}


def interior_rods(grid, surface) -> np.ndarray:
    """(E,) bool: the rods along lattice faces whose nodes are all at least R from the boundary."""
    far = surface.distance_to_boundary(grid.nodes) >= R
    faces = grid.faces[far[grid.faces].all(axis=1)]
    sides = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1),
                      axis=0)
    count = len(grid.nodes)
    keys = np.sort(grid.rods, axis=1) @ [count, 1]
    return np.isin(keys, sides @ [count, 1])


def total_curvature(surface) -> tuple[float, float]:
    """(integral of K+, of K-) [sr] over the vertices at least R from the boundary: the angle
    defects 2 pi - sum of the corner angles, split by sign (a dome's are positive, a saddle's
    negative): how much curvature an equal-rod lattice must absorb there."""
    v, f = surface.vertices, surface.faces
    angles = np.zeros(len(v))
    for k in range(3):
        a, b = v[f[:, (k + 1) % 3]] - v[f[:, k]], v[f[:, (k + 2) % 3]] - v[f[:, k]]
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        np.add.at(angles, f[:, k], np.arccos(np.clip(cos, -1.0, 1.0)))
    defect = (2.0 * np.pi - angles)[surface.distance_to_boundary(v) >= R]
    return float(defect[defect > 0].sum()), float(-defect[defect < 0].sum()) + 0.0  # no -0.0


def alpha(lengths: np.ndarray) -> str:
    return f"{np.std(lengths) / np.mean(lengths):.4f} ({len(lengths)})" if len(lengths) >= 20 else "-"


def binned(values, lengths, edges) -> list[str]:
    return [alpha(lengths[(values >= lo) & (values < hi)]) for lo, hi in zip(edges[:-1], edges[1:])]


def measure(name, surface):
    grid = wg.pbpm(surface, R)
    report = wg.evaluate(grid, surface)
    rods = interior_rods(grid, surface)
    a, b = grid.nodes[grid.rods[rods, 0]], grid.nodes[grid.rods[rods, 1]]
    lengths = np.linalg.norm(b - a, axis=1)
    middle = 0.5 * (a + b)
    slope = np.degrees(np.arccos(np.abs(surface_normals(surface, middle)[:, 2])))
    ring = grid.rounds[grid.rods[rods]].max(axis=1)
    seam_nodes = grid.nodes[np.unique(grid.seam_faces)] if len(grid.seam_faces) else np.zeros((0, 3))
    to_seam = (np.linalg.norm(middle[:, None] - seam_nodes[None], axis=2).min(axis=1) / R
               if len(seam_nodes) else np.full(len(middle), np.inf))
    return {"name": name, "report": report.interior.alpha_prime, "all": alpha(lengths),
            "away": alpha(lengths[to_seam >= 2.0]), "steepest": float(slope.max()),
            "curvature": total_curvature(surface),
            "slope": binned(slope, lengths, SLOPES), "seam": binned(to_seam, lengths, SEAM_BINS),
            "ring": binned(ring, lengths, RING_BINS), "rings": int(grid.rounds.max()),
            "seams": len(grid.meta["seams"])}


def tables(rows) -> str:
    def table(title, key, edges, unit):
        head = [f"{lo:g}-{hi:g}{unit}" if np.isfinite(hi) and hi < 10**5 else f">= {lo:g}{unit}"
                for lo, hi in zip(edges[:-1], edges[1:])]
        out = [f"alpha' of the interior rods by {title} (rods in the bin in parentheses; '-' under 20 rods)", "",
               "| surface | " + " | ".join(head) + " |", "| :--- |" + " ---: |" * len(head)]
        out += [f"| {r['name']} | " + " | ".join(r[key]) + " |" for r in rows]
        return "\n".join(out) + "\n"

    summary = ["| surface | interior alpha' (evaluate) | interior rods here | >= 2 R from a seam | steepest interior "
               "rod (deg) | int K+ / K- dA (sr) | rings | seams |", "| :--- |" + " ---: |" * 7]
    summary += [f"| {r['name']} | {r['report']:.4f} | {r['all']} | {r['away']} | {r['steepest']:.0f} | "
                f"{r['curvature'][0]:.2f} / {r['curvature'][1]:.2f} | {r['rings']} | {r['seams']} |" for r in rows]
    return "\n".join(["PBPM with defaults, R = 2 m.", "", *summary, "",
                      table("the slope of the surface under them", "slope", SLOPES, " deg"),
                      table("their distance from the nearest seam node", "seam", SEAM_BINS, " R"),
                      table("their ring (the later of their two nodes' rings)", "ring", RING_BINS, "")])


def main():
    args = arguments(__doc__.splitlines()[0])
    rows = [measure(name, build()) for name, build in SURFACES.items()]
    body = tables(rows)
    print(body)
    if not args.no_append:
        append("Interior alpha' of PBPM on the oculus roof, by slope, seam distance and ring "
               "(benchmarks/oculus_alpha.py)", body)


if __name__ == "__main__":
    main()
