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
    report = sub.add_parser("report", help="write report.md and pictures for a saved grid")
    report.add_argument("grid", type=Path, help="grid.json written by `warpgrid run`")
    report.add_argument("--surface", type=Path, default=None,
                        help="the surface mesh (default: surface.obj next to the grid)")
    report.add_argument("-o", "--out", type=Path, default=None, help="output folder (default: the grid's)")
    for p in (run, demo):
        p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
        p.add_argument("--device", default=None, help="Warp device, e.g. cpu or cuda:0 (default: Warp's)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    import warp as wp

    wp.config.log_level = 30  # warnings and errors only: the command prints its own progress
    from .scene import SceneError

    try:
        if args.command == "report":
            return report_grid(args.grid, surface=args.surface, out=args.out)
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
    from .quality.report import write_report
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
    files = {"json": out / "grid.json", "obj": out / "grid.obj", "usd": out / "grid.usdc",
             "report": out / "report.md", "surface": out / "surface.obj"}
    grid.save(files["json"])
    grid.save(files["obj"])
    surface.mesh.export(files["surface"])
    write_report(grid, surface, out, name=scene.name, title=f"warpgrid report: {scene.name}",
                 extra=_run_notes(scene, seconds))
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
        bar = "#" * filled + "." * (self.width - filled)
        sys.stderr.write(f"\r{self.label}: ring {info['ring']:>3}/~{total} [{bar}] "
                         f"{info['total_nodes']} nodes, {info['iterations']} it ")
        sys.stderr.flush()

    def close(self):
        sys.stderr.write("\n")


def report_grid(grid_path: Path, *, surface=None, out=None) -> int:
    """`warpgrid report`: the report and pictures of a saved grid, measured on its surface."""
    from .grid import Grid
    from .quality.report import write_report
    from .scene import SceneError
    from .surface import Surface

    grid_path = Path(grid_path)
    surface_path = Path(surface) if surface else grid_path.with_name("surface.obj")
    try:
        grid = Grid.load(grid_path)
        truth = Surface.load(surface_path)
    except (FileNotFoundError, ValueError) as err:
        raise SceneError(f"report: {err} (pass the surface mesh with --surface)") from None
    path = write_report(grid, truth, out or grid_path.parent, name=grid_path.stem)
    print(f"warpgrid: wrote {path}", file=sys.stderr)
    return 0


def _run_notes(scene, seconds: float) -> str:
    lines = ["## Scene", "", scene.description or scene.name, "",
             f"Scene file `{scene.path}`; grown in {seconds:.1f} s.", "",
             "## Files", "",
             "- `grid.json`: the grid (nodes, rods, faces, boundary faces, lattice coordinates, rounds, run "
             "facts); `warpgrid.Grid.load` reads it",
             "- `grid.obj`: nodes, faces and rods (as lines) for any CAD tool",
             "- `grid.usdc`: the growth, one time code per relaxation iteration (usdview, Omniverse)",
             "- `surface.obj`: the surface, for `warpgrid report grid.json`",
             "- `report.md`, `grid.png`, `rods.png`: this report and its pictures", ""]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
