"""CBPM on the paper's case studies beside its Tables 4-7 (random surface, Admirant shell,
parabolic shell), quads and triangulated, base curves at 90 and 60 degrees.

    python benchmarks/cbpm_tables.py           # prints the tables and appends them to RESULTS.md
"""

from __future__ import annotations

import time

import numpy as np
from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg

# The paper's figures: mean rod (m), alpha', Q mean, Q std (interior in parentheses where given)
# and tolerance shares (%, mu = 1/3/5/8 cm). Table 7 gives only alpha' and Q std for 90 degrees.
PAPER = {
    ("random_surface", 90, "quad"): ("2.48 (2.50)", "0.13 (0.0001)", "0.96 (0.99)", "0.11 (0.006)", "72.0 / 73.2 / 74.4 / 75.5"),
    ("random_surface", 90, "tri"): ("2.70 (2.81)", "0.21 (0.16)", "0.84 (0.89)", "0.11 (0.037)", "48.9 / 49.7 / 50.8 / 53.2"),
    ("random_surface", 60, "quad"): ("2.49 (2.50)", "0.12 (0.004)", "0.88 (0.89)", "0.05 (0.041)", "52.4 / 68.0 / 70.5 / 71.5"),
    ("random_surface", 60, "tri"): ("2.47 (2.51)", "0.14 (0.04)", "0.96 (0.99)", "0.09 (0.009)", "43.6 / 51.7 / 54.6 / 59.7"),
    ("admirant", 90, "quad"): ("2.10", "0.077", "0.99", "0.033", "88.5 (mu = 1 cm)"),
    ("admirant", 90, "tri"): ("2.34", "0.167", "0.89", "0.151", "> 60 (mu = 1 cm)"),
    ("admirant", 60, "quad"): ("2.09", "0.082", "0.89", "0.059", ""),
    ("admirant", 60, "tri"): ("2.11", "0.099", "0.97", "0.064", ""),
    ("parabolic", 90, "quad"): ("", "0.084", "", "0.021", ""),
    ("parabolic", 90, "tri"): ("", "", "", "", ""),
    ("parabolic", 60, "quad"): ("", "", "", "", ""),
    ("parabolic", 60, "tri"): ("", "", "", "", ""),
}
SCENES = (("random_surface", 2.5, "Table 4/5"), ("admirant", 2.1, "Table 6"), ("parabolic", 2.5, "Table 7"))


def interior_quad_share(grid, surface, R, mm=0.001):
    """Share of the quad rods of interior faces within 1 mm of their target."""
    interior = surface.distance_to_boundary(grid.nodes)[grid.faces].min(axis=1) >= R
    edges = np.unique(np.sort(np.concatenate([grid.faces[interior][:, [k, (k + 1) % 4]] for k in range(4)]),
                              axis=1), axis=0)
    lengths = np.linalg.norm(grid.nodes[edges[:, 1]] - grid.nodes[edges[:, 0]], axis=1)
    return float(np.mean(np.abs(lengths - R) <= mm)) if len(edges) else float("nan")


def fmt(full, interior, spec):
    if full is None:
        return ""
    return f"{spec.format(full)} ({spec.format(interior)})" if interior is not None else spec.format(full)


def main():
    args = arguments(__doc__)
    rows = ["| scene | alpha | grid | source | nodes | faces | mean rod (m) | alpha' | Q mean | Q std | "
            "within 1 / 3 / 5 / 8 cm (%) | interior quad rods within 1 mm | time (s) |",
            "| :--- | ---: | :--- | :--- | ---: | ---: | ---: | ---: | ---: | ---: | :--- | ---: | ---: |"]
    for name, R, table in SCENES:
        surface = builders.build(name)
        for angle in (90, 60):
            curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=angle)
            quads = None
            for kind in ("quad", "tri"):
                p = PAPER[(name, angle, kind)]
                rows.append(f"| {name} | {angle} | {kind} | paper {table} | | | {p[0]} | {p[1]} | {p[2]} | {p[3]} "
                            f"| {p[4]} | | |")
                start = time.perf_counter()
                grid = wg.cbpm(surface, R, curves=curves, triangulate=kind == "tri", device=args.device)
                seconds = time.perf_counter() - start
                quads = grid if kind == "quad" else quads
                r = wg.evaluate(grid, surface)
                f, i = r.full, r.interior
                q_mean = (f.qq_mean, i.qq_mean) if kind == "quad" else (f.qt_mean, i.qt_mean)
                q_std = (f.qq_std, i.qq_std) if kind == "quad" else (f.qt_std, i.qt_std)
                shares = " / ".join(f"{100 * f.tolerance_shares[mu]:.1f}" for mu in (0.01, 0.03, 0.05, 0.08))
                share = f"{100 * interior_quad_share(quads, surface, R):.1f}%"
                rows.append(
                    f"| {name} | {angle} | {kind} | warpgrid | {f.nodes} | {f.faces} "
                    f"| {fmt(f.rod_mean, i.rod_mean, '{:.3f}')} | {fmt(f.alpha_prime, i.alpha_prime, '{:.4f}')} "
                    f"| {fmt(*q_mean, '{:.4f}')} | {fmt(*q_std, '{:.4f}')} | {shares} | {share} | {seconds:.1f} |")
                print(rows[-1], flush=True)
    body = ("CBPM, default settings, plane-section base curves through the surface point nearest the "
            "centroid, grown on the extended surface and trimmed at the true boundary (the paper "
            "extended and trimmed by hand); full grid with boundary rods, interior in parentheses "
            "(faces whose nodes are all >= R from the boundary). Triangulated grids split each quad along the consistent diagonal that is "
            "shorter over the grid; their shares count the diagonals against R, as the paper does. "
            "Paper Table 6 row 15 says alpha = 60 for its first triangular grid; the text reads it as "
            "the 90-degree pair triangulated, and we list it there.\n\n" + "\n".join(rows))
    print(body)
    if not args.no_append:
        append("CBPM case studies vs paper Tables 4-7 (benchmarks/cbpm_tables.py)", body, device=args.device)


if __name__ == "__main__":
    main()
