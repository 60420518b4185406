"""Size and cost of the USD recordings of the shipped scenes, by rod tolerance.

    python benchmarks/recording.py                    # roof (PBPM) and Admirant (CBPM), every iteration

Each scene is grown once per tolerance with a recorder writing every iteration (`[record] every =
1`), as `warpgrid run` does. Columns: the rod tolerance (times R; 0 writes the rods at every time
code), time codes, time codes with rod points (keys), file size, its share of the same scene's
file with the rods at every time code, and the wall time spent recording
(``grid.meta["record_seconds"]``). Below the table: the roof against its grid.usdc before the viewer
work (9,533,653 bytes at commit 565413b: rods at every time code, no colours, ids or growth
surface). Appends both to RESULTS.md.
"""

from __future__ import annotations

import tempfile
from importlib import resources
from pathlib import Path

from common import append, arguments
from pxr import Usd

import warpgrid as wg
from warpgrid.scene import Scene

BEFORE_BYTES = 9_533_653
SCENES = ("roof.toml", "admirant.toml")
TOLERANCES = (0.0, 0.01, 0.02, 0.03)


def record(scene_file: str, tolerance: float, folder: Path, device=None) -> dict:
    with resources.as_file(resources.files("warpgrid.scenes") / scene_file) as path:
        scene = Scene.load(path)
    out = folder / f"{Path(scene_file).stem}-{tolerance:g}.usdc"
    with wg.UsdRecorder(out, every=scene.record_every, rod_tolerance=tolerance) as recorder:
        grid, _ = scene.run(recorder=recorder, device=device)
    stage = Usd.Stage.Open(str(out))
    keys = stage.GetPrimAtPath("/World/Grid/Rods").GetAttribute("points").GetNumTimeSamples()
    return {"scene": scene.name, "tolerance": tolerance, "frames": recorder.frames, "keys": keys,
            "bytes": out.stat().st_size, "seconds": grid.meta["record_seconds"]}


def main():
    args = arguments(__doc__.splitlines()[0])
    rows = ["| scene | rod tolerance (R) | time codes | rod keys | size (MB) | of rods at every time code | record (s) |",
            "| :--- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    roof = {}
    with tempfile.TemporaryDirectory() as folder:
        for scene_file in SCENES:
            every = None
            for tolerance in TOLERANCES:
                r = record(scene_file, tolerance, Path(folder), args.device)
                every = every or r["bytes"]
                rows.append(f"| {r['scene']} | {r['tolerance']:g} | {r['frames']} | {r['keys']} | "
                            f"{r['bytes'] / 1e6:.2f} | {r['bytes'] / every:.1%} | {r['seconds']:.2f} |")
                print(rows[-1], flush=True)
                if r["scene"] == "roof":
                    roof[tolerance] = r["bytes"]
    default = wg.usd.record.ROD_TOLERANCE
    note = (f"\nThe roof demo at the default tolerance ({default:g} R): {roof[default] / 1e6:.2f} MB, "
            f"{roof[default] / BEFORE_BYTES:.1%} of its {BEFORE_BYTES / 1e6:.2f} MB before the viewer work.")
    print(note)
    if not args.no_append:
        append("USD recording size by rod tolerance (benchmarks/recording.py)", "\n".join(rows) + "\n" + note,
               device=args.device)


if __name__ == "__main__":
    main()
