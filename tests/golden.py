"""Reference grids of the shipped scenes, stored as node/rod/face arrays with their quality.

`python tests/golden.py` rewrites tests/data/golden_<scene>.npz from the current code on the CPU
device; `test_golden.py` checks that the code still grows exactly these grids, and
`methods/test_cuda.py` that a CUDA run grows grids of the same size and quality. Rewrite them only
for a change that is meant to move the grids, and say so in the commit.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
# (scene file, variant): the roof (PBPM, default mode), Admirant and random shells (CBPM quads).
SCENES = {"roof": ("roof.toml", None), "admirant": ("admirant.toml", None), "random": ("random.toml", None)}


def grow(name: str, device: str = "cpu"):
    """(grid, surface) of scene `name`, grown without recording."""
    from warpgrid.scene import Scene

    file, variant = SCENES[name]
    with resources.as_file(resources.files("warpgrid.scenes") / file) as path:
        scene = Scene.load(path, variant=variant)
        return scene.run(device=device)


def arrays(grid) -> dict:
    return {"nodes": np.asarray(grid.nodes, dtype=np.float64), "rods": np.asarray(grid.rods, dtype=np.int64),
            "faces": np.asarray(grid.faces, dtype=np.int64)}


def quality(grid, surface) -> dict:
    """The figures a grid of another device must match: interior alpha' and the coverage."""
    import warpgrid as wg

    report = wg.evaluate(grid, surface)
    return {"interior_alpha": report.interior.alpha_prime, "coverage": report.coverage}


if __name__ == "__main__":
    import warp as wp

    wp.config.log_level = 30
    DATA.mkdir(exist_ok=True)
    for name in SCENES:
        out = DATA / f"golden_{name}.npz"
        grid, surface = grow(name)
        np.savez_compressed(out, **arrays(grid), **quality(grid, surface))
        print(f"wrote {out}")
