"""The `warpgrid` command: run a scene file, or the built-in roof demo."""

from __future__ import annotations

import argparse
import sys
import time
from importlib import resources
from pathlib import Path

__all__ = ["main", "run_scene"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="warpgrid", description="Progressive grids on free-form surfaces.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="grow the grid of a scene file")
    run.add_argument("scene", type=Path, help="scene file (TOML)")
    run.add_argument("--variant", default=None, help="run this named variant of the scene")
    run.add_argument("--all", action="store_true", help="run the scene and all its variants, into OUT/<name>/")
    demo = sub.add_parser("demo", help="grow the built-in roof scene (the paper's case 3.3)")
    for p in (run, demo):
        p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
        p.add_argument("--device", default=None, help="Warp device, e.g. cpu or cuda:0 (default: Warp's)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)

    from .scene import SceneError

    try:
        if args.command == "demo":
            with resources.as_file(resources.files("warpgrid.scenes") / "roof.toml") as path:
                run_scene(path, args.out, device=args.device, quiet=args.quiet)
        elif args.all:
            from .scene import Scene

            for variant in [None, *Scene.variants(args.scene)]:
                run_scene(args.scene, args.out / (variant or "base"), device=args.device, quiet=args.quiet,
                          variant=variant)
        else:
            run_scene(args.scene, args.out, device=args.device, quiet=args.quiet, variant=args.variant)
    except SceneError as err:
        print(f"warpgrid: {err}", file=sys.stderr)
        return 2
    return 0


def run_scene(scene_path, out: Path, *, device=None, quiet: bool = False, variant: str | None = None) -> dict:
    """Run a scene and write OUT/grid.json, grid.obj, grid.usdc and report.md; returns their paths."""
    import warp as wp

    wp.config.log_level = 30
    from .metrics import evaluate
    from .scene import Scene
    from .usd import UsdRecorder

    scene = Scene.load(scene_path, variant=variant)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bar = None if quiet else ProgressBar(scene.name)
    surface = scene.build_surface()
    start = time.perf_counter()
    with UsdRecorder(out / "grid.usdc", every=scene.record_every) as recorder:
        grid, surface = scene.run(device=device, recorder=recorder, progress=bar, surface=surface)
    seconds = time.perf_counter() - start
    if bar:
        bar.close()
    report = evaluate(grid, surface=surface)
    files = {"json": out / "grid.json", "obj": out / "grid.obj", "usd": out / "grid.usdc", "report": out / "report.md"}
    grid.save(files["json"])
    grid.save(files["obj"])
    files["report"].write_text(_report_markdown(scene, grid, report, seconds))
    if not quiet:
        print(f"{grid} in {seconds:.1f} s -> {out}/", file=sys.stderr)
    return files


class ProgressBar:
    """A one-line bar over rounds on stderr (the total is an estimate, so it may end early)."""

    def __init__(self, label: str, width: int = 30):
        self.label, self.width = label, width

    def __call__(self, info: dict):
        total = max(info.get("estimate", 1), info["ring"])
        filled = int(self.width * info["ring"] / total)
        sys.stderr.write(f"\r{self.label}: ring {info['ring']:>3}/~{total} [{'#' * filled}{'.' * (self.width - filled)}] "
                         f"{info['total_nodes']} nodes, {info['iterations']} it ")
        sys.stderr.flush()

    def close(self):
        sys.stderr.write("\n")


def _report_markdown(scene, grid, report, seconds: float) -> str:
    meta = grid.meta
    lines = [
        f"# warpgrid report: {scene.name}",
        "",
        scene.description,
        "",
        f"- method: {grid.method}, R = {grid.R:g} m, seed = {meta.get('seed')}, parameters: "
        + ", ".join(f"{k} = {v}" for k, v in scene.params.items() if k not in ("R", "seed")),
        f"- rounds: {len(meta.get('rings', []))}, relaxation iterations: {meta.get('iterations')}, "
        f"stopped by: {meta.get('stop')}, time: {seconds:.1f} s on {meta.get('device')}",
        "",
        "## Quality (interior = faces whose nodes are all at least R from the surface boundary)",
        "",
        report.table(),
        "",
    ]
    if meta.get("folds"):
        lines += ["## Folds", ""] + [f"- ring {f['ring']}: {f['flipped']} flipped triangles, {f['overlaps']} overlaps"
                                     for f in meta["folds"]] + [""]
    lines += ["## Files", "",
              "- `grid.json`: the grid (nodes, rods, faces, lattice coordinates, rounds, run facts); "
              "`warpgrid.Grid.load` reads it",
              "- `grid.obj`: nodes, faces and rods (as lines) for any CAD tool",
              "- `grid.usdc`: the growth, one time code per relaxation iteration (open in usdview or Omniverse)",
              "- `report.md`: this report", ""]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
