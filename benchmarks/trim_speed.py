"""Trimming's speed: the band near the boundary (`trim`) beside the whole-grid pass (`_trim_all`).

    python benchmarks/trim_speed.py                        # 1e4 and 1e5 nodes, best of 5
    python benchmarks/trim_speed.py --nodes 1e6 --repeat 3

The grid is the one PBPM hands to trimming on speed.py's sphere cap (radius 400 m over a 100 m
footprint radius), at the R that gives about the asked number of nodes: grown on the extended
surface (on --device), caught before trimming. Both trims run on the host (NumPy; surface queries
on Warp's CPU device) in one process, interleaved, --repeat rounds after one untimed round; each
figure is the best. They must give the same grid (checked on every run's nodes, rods and faces).
The band column is the share of the nodes trimming works on. Appends its table to RESULTS.md.
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp
from common import append, arguments
from speed import cap, rod_length

import warpgrid as wg
import warpgrid.methods.run as run_module
from warpgrid.boundary.band import node_bounds, select_band
from warpgrid.boundary.classify import Tolerances
from warpgrid.boundary.trimming import _trim_all, _with_seam_faces, trim

TRIMS = {"band": trim, "whole grid": _trim_all}


def untrimmed(surface, R: float, device):
    """(grid, true surface, merge) as PBPM hands them to trimming (which is skipped here, as is the
    boundary fit after it)."""
    seen = {}

    def keep(grid, truth, *, merge):
        seen.update(grid=grid, surface=truth, merge=merge)
        return grid

    real, run_module.trim_grid = run_module.trim_grid, keep
    try:
        wg.pbpm(surface, R, device=device, rod_tolerance=None)
    finally:
        run_module.trim_grid = real
    return seen["grid"], seen["surface"], seen["merge"]


def band_share(grid, surface) -> float:
    """The share of the grid's nodes in the band trimming works on (``band.select_band``)."""
    full = _with_seam_faces(grid)
    tol = Tolerances.of(surface, grid.R)
    bounds = node_bounds(full.nodes, surface, grid.R, tol)
    return len(select_band(full.nodes, full.rods, full.faces, bounds, grid.R, tol).nodes) / len(grid.nodes)


def best_of(grid, surface, merge: float, repeat: int) -> dict:
    """Best seconds of each trim over ``repeat`` interleaved rounds, after one untimed round; the
    outputs compared each time."""
    best = dict.fromkeys(TRIMS, float("inf"))
    for k in range(repeat + 1):
        out = {}
        for name, run in TRIMS.items():
            start = time.perf_counter()
            out[name] = run(grid, surface, merge=merge)
            if k:
                best[name] = min(best[name], time.perf_counter() - start)
        a, b = out.values()
        assert all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("nodes", "rods", "faces")), "outputs differ"
    return best


def main():
    args = arguments(__doc__, **{"--nodes": {"type": float, "nargs": "+", "default": [1e4, 1e5]},
                                 "--repeat": {"type": int, "default": 5}})
    wp.init()
    device = wp.get_device(args.device)
    lines = ["| nodes asked | R (m) | nodes | band | trimmed nodes | band (s) | whole grid (s) | whole / band |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for target in args.nodes:
        surface = cap()
        R = rod_length(surface, target)
        grid, truth, merge = untrimmed(surface, R, device)
        best = best_of(grid, truth, merge, args.repeat)
        lines.append(f"| {target:.0e} | {R:.3f} | {len(grid.nodes)} | {band_share(grid, truth):.0%} | "
                     f"{len(trim(grid, truth, merge=merge).nodes)} | {best['band']:.3f} | {best['whole grid']:.3f} | "
                     f"{best['whole grid'] / best['band']:.2f} |")
        print(lines[-1], flush=True)
    body = (f"`python benchmarks/trim_speed.py --device {device} --nodes {' '.join(f'{n:g}' for n in args.nodes)} "
            f"--repeat {args.repeat}`: the grid PBPM hands to trimming on speed.py's sphere cap (grown on "
            f"{device}), trimmed on the host at merge {run_module.MERGE:g} by `trim` (the band near the boundary, the interior "
            "spliced back) and `_trim_all` (every node, rod and face: the reference), interleaved in one process, "
            f"best of {args.repeat} after one untimed round; the same output each time. band: the share of the "
            "nodes trimming works on.\n\n" + "\n".join(lines))
    print(body)
    if not args.no_append:
        append("Trimming on the band vs the whole grid (benchmarks/trim_speed.py)", body, device="cpu")


if __name__ == "__main__":
    main()
