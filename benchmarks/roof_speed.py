"""Paper scale on the CPU: PBPM and CBPM on the roof beside pymeshlab's isotropic remeshing.

    python benchmarks/roof_speed.py                 # R = 1.5, 2, 3 m; best of 5
    python benchmarks/roof_speed.py --R 2 --repeat 9

The paper's roof (`builders.roof()`, 40 m x 26 m, rise 4 m), gridded trimmed with defaults (PBPM
default and paper mode, CBPM with its default base curves), warm (kernels compiled, the surface's
extension and default centre cached: a user's second run on one Surface), in one process beside pymeshlab's isotropic explicit
remeshing of the same mesh to the same target edge length: with its defaults (10 iterations,
surface-distance check: what a user gets) and its fast setting (3 iterations, no check). Each figure
is the best of --repeat runs, interleaved; ratios are pymeshlab's time over ours (above 1: we are
faster). Appends its table to RESULTS.md.
"""

from __future__ import annotations

import time

import numpy as np
from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg

RUNS = {
    "pbpm": lambda surface, R: wg.pbpm(surface, R),
    "pbpm paper mode": lambda surface, R: wg.pbpm(surface, R, mode="paper"),
    "cbpm": lambda surface, R: wg.cbpm(surface, R),
}


def pymeshlab_run(surface, R: float, *, fast: bool):
    """A function remeshing the surface to edge length R with pymeshlab, or None without it."""
    try:
        import pymeshlab
    except ImportError:
        return None
    options = {"iterations": 3, "checksurfdist": False} if fast else {}

    def run():
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(np.asarray(surface.vertices), np.asarray(surface.faces)))
        ms.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(R), **options)
        return ms.current_mesh().vertex_number()

    return run


def best_of(runs: dict, repeat: int) -> tuple[dict, dict]:
    """Best seconds of each run over `repeat` interleaved rounds, and each run's last result."""
    best, last = dict.fromkeys(runs, float("inf")), {}
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            last[name] = run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best, last


def main():
    args = arguments(__doc__, **{"--R": {"type": float, "nargs": "+", "default": [1.5, 2.0, 3.0]},
                                 "--repeat": {"type": int, "default": 5}})
    surface = builders.roof()
    lines = ["| R (m) | run | nodes | best (s) | pymeshlab default / ours | pymeshlab fast / ours |",
             "| ---: | :--- | ---: | ---: | ---: | ---: |"]
    for R in args.R:
        runs = {name: (lambda run=run, R=R: run(surface, R)) for name, run in RUNS.items()}
        peers = {"pymeshlab default": pymeshlab_run(surface, R, fast=False),
                 "pymeshlab fast": pymeshlab_run(surface, R, fast=True)}
        runs.update({name: run for name, run in peers.items() if run is not None})
        for run in runs.values():  # compile kernels, extend and cache the surface
            run()
        best, last = best_of(runs, args.repeat)
        for name in runs:
            nodes = last[name] if name.startswith("pymeshlab") else len(last[name].nodes)
            ratios = ["" if (p not in best or name.startswith("pymeshlab")) else f"{best[p] / best[name]:.2f}"
                      for p in peers]
            lines.append(f"| {R:g} | {name} | {nodes} | {best[name]:.3f} | {ratios[0]} | {ratios[1]} |")
            print(lines[-1], flush=True)
    body = (f"`python benchmarks/roof_speed.py --R {' '.join(f'{r:g}' for r in args.R)} --repeat {args.repeat}`: "
            "the roof, trimmed, warm, best of the runs, interleaved in one process; pymeshlab's isotropic "
            "explicit remeshing of the same mesh to the same target edge length with its defaults and its "
            "fast setting (iterations=3, checksurfdist=False); ratios above 1: warpgrid is faster.\n\n"
            + "\n".join(lines))
    print(body)
    if not args.no_append:
        append("Paper scale on the CPU: the roof beside pymeshlab (benchmarks/roof_speed.py)", body, device=args.device)


if __name__ == "__main__":
    main()
