"""Growth speed of PBPM and CBPM as the grid grows, beside pymeshlab and a serial reference.

    python benchmarks/speed.py                                 # this CPU: 1k, 10k, 100k nodes
    python benchmarks/speed.py --device cuda:0 --nodes 1e3 1e4 1e5 1e6

One large gently curved surface (a sphere cap of radius 400 m over a 100 m footprint radius,
rise 12.7 m), gridded at the rod length R that gives about the asked number of nodes. Every row
is a complete, trimmed run (extension, growth, trimming), warm: kernels compiled by a small run
first; graph captures of new round sizes count. Columns: wall time, and its split into the
relaxation on the device (graph launches and the wait for them), trimming and the rest on the
host; nodes per second; mean iterations and active node-iterations per round; peak host memory
(RSS) and, on CUDA, peak device memory of Warp's pool. pymeshlab's isotropic remeshing of the
same surface to the same R runs in the same process, where pymeshlab is installed (CPU only);
the serial reference (`RelaxSettings(one_at_a_time=True)`: one launch per mover) at the sizes
given by --serial. Appends its table to RESULTS.md.
"""

from __future__ import annotations

import math
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp
from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg

CAP_RADIUS, FOOTPRINT = 400.0, 100.0


def rod_length(surface, nodes: float) -> float:
    """R giving about `nodes` nodes of an equilateral grid over the surface's area."""
    return math.sqrt(surface.area / (math.sqrt(3.0) / 2.0 * nodes))


def peak_host_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def peak_device_mb(device) -> float | None:
    if not device.is_cuda:
        return None
    try:
        return wp.get_mempool_used_mem_high(device) / 2**20
    except (AttributeError, RuntimeError):
        return None


def cap():
    """The benchmark surface, new: every timed run extends its own (the extension is cached per
    surface, so a reused one would hide its cost from later rows)."""
    return builders.sphere_cap(radius=CAP_RADIUS, footprint_radius=FOOTPRINT, chord_tol=0.005)


def grow(method: str, surface, R: float, device, settings=None, record_every: int | None = None):
    """One trimmed run, recorded to a temporary USD file every `record_every` iterations if given;
    returns (grid, seconds)."""
    with tempfile.TemporaryDirectory() as folder:
        recorder = None if record_every is None else wg.UsdRecorder(Path(folder) / "grid.usdc", every=record_every)
        wp.synchronize_device(device)
        start = time.perf_counter()
        if method == "pbpm":
            grid = wg.pbpm(surface, R, device=device, settings=settings, recorder=recorder)
        else:
            curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=90.0)
            grid = wg.cbpm(surface, R, curves=curves, device=device, settings=settings, recorder=recorder)
        if recorder is not None:
            recorder.close()
        wp.synchronize_device(device)
        return grid, time.perf_counter() - start


def pymeshlab_seconds(surface, R: float) -> float | None:
    """pymeshlab's isotropic explicit remeshing of the surface to edge length R (3 iterations, no
    surface-distance check: its fast setting), or None without pymeshlab."""
    try:
        import pymeshlab
    except ImportError:
        return None
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(np.asarray(surface.vertices), np.asarray(surface.faces)))
    start = time.perf_counter()
    ms.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(R), iterations=3, checksurfdist=False)
    return time.perf_counter() - start


def row(method, target, grid, seconds, surface, device, *, label="parallel", reference=None):
    meta = grid.meta
    rounds = meta["rings"] if method == "pbpm" else meta["fronts"]
    relax, trim, record = meta["relax_seconds"], meta.get("trim_seconds", 0.0), meta.get("record_seconds", 0.0)
    host = seconds - relax - trim - record
    alpha = wg.evaluate(grid, surface).interior.alpha_prime
    iters = np.mean([r["iterations"] for r in rounds]) if rounds else 0.0
    node_its = meta["node_iterations"] / max(len(rounds), 1)
    device_mb = peak_device_mb(device)
    ratio = "" if reference is None else f"{seconds / reference:.1f}x"
    return (f"| {method} | {label} | {target:.0e} | {meta['R']:.3f} | {len(grid.nodes)} | {len(rounds)} | {seconds:.2f} | "
            f"{relax:.2f} | {trim:.2f} | {record:.2f} | {host:.2f} | {len(grid.nodes) / seconds:,.0f} | {iters:.1f} | "
            f"{node_its:,.0f} | {alpha:.4f} | {peak_host_mb():,.0f} | "
            f"{'' if device_mb is None else f'{device_mb:,.0f}'} | {ratio} |")


def main():
    args = arguments(__doc__, **{
        "--nodes": {"type": float, "nargs": "+", "default": [1e3, 1e4, 1e5]},
        "--serial": {"type": float, "nargs": "*", "default": [1e3, 1e4]},
        "--methods": {"nargs": "+", "default": ["pbpm", "cbpm"]},
        "--record": {"type": float, "nargs": "*", "default": [1e3, 1e4]},
    })
    wp.init()
    device = wp.get_device(args.device)
    surface = cap()
    warm = builders.sphere_cap(radius=20.0, footprint_radius=4.0, chord_tol=0.01)
    for method in args.methods:  # compile every kernel before timing
        grow(method, warm, 1.0, device)
        grow(method, warm, 1.0, device, wg.RelaxSettings(one_at_a_time=True))
    header = ["| method | fronts | nodes asked | R (m) | nodes | rounds | total (s) | relax (s) | trim (s) | "
              "record (s) | other host (s) | nodes / s | iterations / round | node-iterations / round | "
              "interior alpha' | peak host (MB) | peak device (MB) | vs parallel |",
              "| :--- | :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
              "| ---: | ---: | ---: |"]
    rows, peers = list(header), []
    for target in args.nodes:
        R = rod_length(surface, target)
        for method in args.methods:
            grid, seconds = grow(method, cap(), R, device)
            rows.append(row(method, target, grid, seconds, surface, device))
            print(rows[-1], flush=True)
            if target in args.serial:
                serial, serial_seconds = grow(method, cap(), R, device, wg.RelaxSettings(one_at_a_time=True))
                rows.append(row(method, target, serial, serial_seconds, surface, device, label="serial",
                                reference=seconds))
                print(rows[-1], flush=True)
            if target in args.record:
                recorded, recorded_seconds = grow(method, cap(), R, device, record_every=10)
                rows.append(row(method, target, recorded, recorded_seconds, surface, device,
                                label="parallel, recorded every 10", reference=seconds))
                print(rows[-1], flush=True)
        if not device.is_cuda:
            peer = pymeshlab_seconds(surface, R)
            if peer is not None:
                peers.append(f"| {target:.0e} | {R:.3f} | {peer:.2f} |")
                print(peers[-1], flush=True)
    body = (f"`python benchmarks/speed.py --device {device} --nodes {' '.join(f'{n:g}' for n in args.nodes)}`: "
            f"PBPM (default mode) and CBPM (base curves at 90 degrees through the centre) on a sphere cap of "
            f"radius {CAP_RADIUS:g} m over a {FOOTPRINT:g} m footprint radius, trimmed, warm (kernels compiled; "
            "each run extends its own new surface). relax: the rounds on the device (one graph launch each, and the wait); other host: extension, prediction, checks, "
            "bookkeeping; record: writing the USD recording. Serial rows relax one mover per launch (the "
            "paper's one point at a time); recorded rows write every 10th iteration to a USD file; 'vs "
            "parallel' is their time over the parallel row's.\n\n" + "\n".join(rows))
    if peers:
        body += ("\n\npymeshlab isotropic explicit remeshing of the same surface to the same target edge length "
                 "(iterations=3, checksurfdist=False), same process:\n\n| nodes asked | R (m) | seconds |\n"
                 "| ---: | ---: | ---: |\n" + "\n".join(peers))
    print(body)
    if not args.no_append:
        append(f"Growth speed on {device} (benchmarks/speed.py)", body, device=device)


if __name__ == "__main__":
    main()
