"""Speed of PBPM and CBPM growth as the grid grows: wall time, relaxation time, per node-iteration.

    python benchmarks/speed.py                   # CPU sizes; appends to RESULTS.md
    python benchmarks/speed.py --device cuda:0 --sizes 20 40 80 160

A sphere cap (radius 4 x footprint) gridded at R = 1 m: footprint radius F gives about
3.6 F^2 nodes. Times exclude kernel compilation (a warm-up run first).
"""

from __future__ import annotations

import time

import warp as wp
from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg


def main():
    args = arguments(__doc__, **{"--sizes": {"type": float, "nargs": "+", "default": [5.0, 10.0, 20.0]}})
    wp.init()
    device = wp.get_device(args.device)
    warm = builders.sphere_cap(radius=20.0, footprint_radius=4.0, chord_tol=0.01)
    wg.pbpm(warm, 1.0, device=device)
    wg.cbpm(warm, 1.0, curves=wg.Curve.plane_sections(warm, warm.centroid_point()), device=device)
    rows = ["| method | footprint radius (m) | nodes | rounds | iterations | node-iterations | total (s) | "
            "relax (s) | relax us / node-iteration | launches |",
            "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for size in args.sizes:
        surface = builders.sphere_cap(radius=4.0 * size, footprint_radius=size, chord_tol=max(0.005, size / 4000))
        curves = wg.Curve.plane_sections(surface, surface.centroid_point())
        for name in ("pbpm", "cbpm"):
            start = time.perf_counter()
            if name == "pbpm":
                grid = wg.pbpm(surface, 1.0, device=device)
            else:
                grid = wg.cbpm(surface, 1.0, curves=curves, device=device)
            wp.synchronize_device(device)
            total = time.perf_counter() - start
            meta = grid.meta
            rounds = meta["rings"] if name == "pbpm" else meta["fronts"]
            node_iterations = sum(r["iterations"] * r["nodes"] for r in rounds)
            if name == "pbpm" and meta.get("final_iterations"):
                node_iterations += meta["final_iterations"] * len(grid.nodes)
            per = 1e6 * meta["relax_seconds"] / max(node_iterations, 1)
            rows.append(f"| {name} | {size:g} | {len(grid.nodes)} | {len(rounds)} | {meta['iterations']} | "
                        f"{node_iterations} | {total:.2f} | {meta['relax_seconds']:.2f} | {per:.2f} | "
                        f"{meta['launches']} |")
            print(rows[-1], flush=True)
    body = ("Growth speed on sphere caps at R = 1 m (`benchmarks/speed.py`). node-iterations: sum over "
            "rounds of movers x iterations; the rest of the total is host bookkeeping (prediction "
            "stencils, fold checks) and mesh queries.\n\n" + "\n".join(rows))
    print(body)
    if not args.no_append:
        append(f"Growth speed on {device} (benchmarks/speed.py)", body, device=device)


if __name__ == "__main__":
    main()
