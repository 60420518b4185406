"""What the `warpgrid` commands do, apart from parsing: run a scene into an output folder, redraw a
report, export a saved grid; the progress line and the recording's budget.

Every file goes through :class:`~warpgrid.outputs.OutputFolder`, so a failure, an interruption or a
full disk never leaves half a run in OUT.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from pathlib import Path

from .errors import GridError, GrowthWarning
from .outputs import OutputFolder
from .usd import UsdRecorder

__all__ = ["BudgetRecorder", "ProgressBar", "SCHEDULE_MU", "export_grid", "frame_bytes", "report_grid", "run_scene"]

SCHEDULE_MU = 0.01
"""Tolerance [m] of the rod schedule a run writes (rods.csv, types.csv): 1 cm."""

EXPORT_SUFFIXES = {"3dm": ".3dm", "obj": ".obj", "usd": ".usdc", "json": ".json"}


def run_scene(scene, out, *, device=None, record: bool = True, progress=None) -> dict:
    """Grow the grid of ``scene`` (a :class:`~warpgrid.scene.Scene`) and write OUT: grid.json,
    grid.obj, grid.usdc (the growth) and grid_final.usdc (the final grid), rods.csv and types.csv
    (the rod schedule at 1 cm), report.md with its pictures, surface.obj.

    ``progress`` is a :class:`ProgressBar` or None. Returns {"grid", "surface", "seconds", "files",
    "recorder"}. An interruption (KeyboardInterrupt) keeps the recording so far in OUT/partial/,
    marked partial, and raises again; any other failure leaves OUT as it was.
    """
    with OutputFolder(out) as folder:  # an unwritable OUT fails here, before the run
        surface = scene.build_surface()
        recorder = None
        if record:
            recorder = BudgetRecorder(folder.path("grid.usdc"), every=scene.record_every,
                                      max_bytes=scene.record_mb * 1e6)
        start = time.perf_counter()
        try:
            grid, surface = scene.run(device=device, recorder=recorder, progress=_feed(progress, recorder),
                                      surface=surface)
        except KeyboardInterrupt:
            _keep_partial(folder, recorder, scene)
            raise
        seconds = time.perf_counter() - start
        if progress is not None:
            progress.close()
        if recorder is not None:
            recorder.close()
        _write_outputs(folder, grid, surface, scene, seconds, recorder)
        files = folder.commit()
    return {"grid": grid, "surface": surface, "seconds": seconds, "files": files, "recorder": recorder}


def _write_outputs(folder: OutputFolder, grid, surface, scene, seconds: float, recorder):
    """Every file of a finished run, into the staging folder."""
    from .io import export
    from .quality.report import write_report
    from .quality.schedule import rod_schedule

    grid.save(folder.path("grid.json"))
    grid.save(folder.path("grid.obj"))
    export(grid, folder.path("grid_final.usdc"), surface=surface)
    rod_schedule(grid, SCHEDULE_MU).write_csv(folder.staging)
    surface.mesh.export(folder.path("surface.obj"))
    write_report(grid, surface, folder.staging, name=scene.name, title=f"warpgrid report: {scene.name}",
                 extra=_run_notes(scene, seconds, recorder))


def _keep_partial(folder: OutputFolder, recorder, scene):
    """On an interruption: the recording so far, saved and marked partial, into OUT/partial/."""
    if recorder is None or recorder.frames == 0:
        folder.abandon()
        return
    recorder.close()
    recorder.mark_partial()
    folder.keep_partial(f"warpgrid: the run of {scene.path} was interrupted after {recorder.frames} recorded "
                        f"iterations ({len(recorder.rounds)} rounds); grid.usdc holds the growth so far and is "
                        "marked partial (customLayerData warpgrid.partial). The files beside this folder are "
                        "an earlier run's.")


def _feed(progress, recorder):
    """The progress callback of a run: the bar, and the recorder's expected number of rounds."""
    if progress is None and recorder is None:
        return None

    def feed(info: dict):
        if recorder is not None:
            recorder.rounds_expected = max(int(info.get("estimate", 1)), int(info["ring"]))
        if progress is not None:
            progress(info)

    return feed


def frame_bytes(nodes, rods, faces) -> int:
    """Bytes one recorded frame adds to a .usdc file, about: node points twice (points, faces)
    and two points a rod, 12 bytes each; node ids, states and rounds and rod rest lengths, 4 bytes
    each; topology arrays, 4 bytes an index."""
    n = len(nodes)
    e = 0 if rods is None else len(rods)
    blocks = faces if isinstance(faces, tuple) else (faces,)
    f = sum(0 if b is None else int(getattr(b, "size", len(b))) for b in blocks)
    return 36 * n + 24 * e + 12 * e + 4 * f + 256


class BudgetRecorder(UsdRecorder):
    """A :class:`~warpgrid.usd.UsdRecorder` that keeps its file under ``max_bytes``.

    When the next frame (and room for the final one) would pass the budget, it warns once with an
    ``every`` that would fit, and records no more iterations; the final grid (a forced frame) is
    still recorded, so the file ends with the grid the run returns.
    """

    def __init__(self, path, *, every: int = 1, max_bytes: float):
        super().__init__(path, every=every)
        self.max_bytes = float(max_bytes)
        self.bytes = 0  # bytes written so far, by frame_bytes
        self.full = False
        self.rounds_expected = 1  # set from the progress callback

    @property
    def due(self) -> bool:
        return not self.full and super().due

    def record(self, nodes, rods, faces, *, force=False, **attributes):
        size = frame_bytes(nodes, rods, faces)
        if not force and (self.full or self.bytes + 2 * size > self.max_bytes):
            if not self.full:
                self.full = True
                warnings.warn(self._budget_message(), GrowthWarning, stacklevel=2)
            self.skip()
            return None
        t = super().record(nodes, rods, faces, force=force, **attributes)
        if t is not None:
            self.bytes += size
        return t

    def _budget_message(self) -> str:
        done = max(1, len(self.rounds))
        ratio = max(1.0, self.rounds_expected / done) ** 2  # fronts grow: frames get larger as it goes
        every = max(self.every + 1, math.ceil(self.every * ratio))
        return (f"the recording reached its budget of {self.max_bytes / 1e6:.3g} MB after {self.frames} frames "
                f"({done} of about {self.rounds_expected} rounds); the rest of the growth is not recorded, the final "
                f"grid is: record every {every}th iteration (--record-every {every}, record.every in the scene) or "
                "raise record.max_mb")

    def mark_partial(self):
        """Mark the saved file as an interrupted run's (``customLayerData["warpgrid"]["partial"]``)."""
        from .usd.layout import METADATA_KEY

        layer = self.stage.GetRootLayer()
        data = dict(layer.customLayerData)
        data[METADATA_KEY] = dict(data.get(METADATA_KEY, {}), partial=True)
        layer.customLayerData = data
        self.stage.Save()


class ProgressBar:
    """A one-line bar over rounds on stderr; ``word`` names a round ("ring" for PBPM, "front" for
    CBPM). The total is the method's estimate, so the bar may end early."""

    def __init__(self, label: str, *, word: str = "ring", width: int = 30, stream=None):
        self.label, self.word, self.width = label, word, width
        self.stream = stream or sys.stderr
        self.open = False

    def __call__(self, info: dict):
        total = max(int(info.get("estimate", 1)), int(info["ring"]))
        filled = int(self.width * info["ring"] / total)
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(f"\r{self.label}: {self.word} {info['ring']:>3}/~{total} [{bar}] "
                          f"{info['total_nodes']} nodes, {info['iterations']} it ")
        self.stream.flush()
        self.open = True

    def break_line(self):
        """End the bar's line, so a message printed now gets a line of its own."""
        if self.open:
            self.stream.write("\n")
            self.stream.flush()
            self.open = False

    def close(self):
        self.break_line()


def report_grid(grid_path, *, surface=None, out=None) -> Path:
    """`warpgrid report`: report.md and pictures of a saved grid, measured on its surface, written
    atomically into ``out`` (default the grid's folder). Returns the report's path."""
    from .grid import Grid
    from .quality.report import write_report
    from .surface import Surface

    grid_path = Path(grid_path)
    try:
        grid = Grid.load(_input_file(grid_path, "grid"))
    except FileNotFoundError as err:
        raise GridError(f"report: {err}") from None
    surface_path = Path(surface) if surface else grid_path.with_name("surface.obj")
    try:
        truth = Surface.load(_input_file(surface_path, "surface"))
    except FileNotFoundError:
        raise GridError(f"report: no surface mesh {surface_path} (the run writes surface.obj beside grid.json); "
                        "pass the surface mesh with --surface") from None
    with OutputFolder(out or grid_path.parent, outputs=("report.md", "grid.png", "rods.png"),
                      replaces_run=False) as folder:
        write_report(grid, truth, folder.staging, name=grid_path.stem)
        folder.commit()
    return Path(folder.out) / "report.md"


def export_grid(grid_path, *, to: str, out=None, surface=None) -> Path:
    """`warpgrid export`: a saved grid as .3dm, a folder of CSV tables, .obj, static .usdc or
    .json, beside it (or at ``out``), written to a temporary name and renamed into place."""
    from .grid import Grid
    from .io import export

    grid_path = Path(grid_path)
    try:
        grid = Grid.load(_input_file(grid_path, "grid"))
    except FileNotFoundError as err:
        raise GridError(f"export: {err}") from None
    if to not in (*EXPORT_SUFFIXES, "csv"):
        raise GridError(f"export: --to must be one of 3dm, csv, obj, usd, json; got {to!r}")
    name = "tables" if to == "csv" else grid_path.stem + EXPORT_SUFFIXES[to]
    target = Path(out) if out else grid_path.with_name(name)
    mesh = None
    if to == "usd" and (surface or grid_path.with_name("surface.obj").is_file()):
        from .surface import Surface

        mesh = Surface.load(_input_file(Path(surface) if surface else grid_path.with_name("surface.obj"), "surface"))
    with OutputFolder(target.parent, outputs=(), replaces_run=False) as folder:
        temporary = folder.path(target.name)
        export(grid, temporary, to=to, surface=mesh)
        if target.is_symlink() or target.is_file():
            target.unlink()
        elif target.is_dir() and to == "csv":
            _replace_folder(temporary, target)
            return target
        os.replace(temporary, target)
    return target


def _replace_folder(source: Path, target: Path):
    import shutil

    old = target.with_name(f".{target.name}.old-{os.getpid()}")
    os.replace(target, old)
    os.replace(source, target)
    shutil.rmtree(old, ignore_errors=True)


def _input_file(path: Path, what: str) -> Path:
    """``path`` if it is a file; FileNotFoundError naming it, or GridError for a folder."""
    if path.is_dir():
        raise GridError(f"{path} is a folder; pass the {what} file (grid.json, surface.obj)")
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    return path


def _run_notes(scene, seconds: float, recorder) -> str:
    recording = "- `grid.usdc`: the growth, one time code per relaxation iteration (usdview, Omniverse)"
    if recorder is None:
        recording = "- no `grid.usdc`: the run was not recorded (--no-record)"
    elif recorder.full:
        recording += (f"; it reached its budget of {recorder.max_bytes / 1e6:.3g} MB and holds the start of the "
                      "growth and the final grid")
    lines = ["## Scene", "", scene.description or scene.name, "",
             f"Scene file `{scene.path}`; grown in {seconds:.1f} s.", "",
             "## Files", "",
             "- `grid.json`: the grid (nodes, rods, faces, boundary faces, lattice coordinates, rounds, run "
             "facts); `warpgrid.Grid.load` reads it",
             "- `grid.obj`: nodes, faces and rods (as lines) for any CAD tool",
             recording,
             "- `grid_final.usdc`: the final grid alone, no time samples",
             f"- `rods.csv`, `types.csv`: the rod schedule, rod types within {SCHEDULE_MU * 100:g} cm",
             "- `surface.obj`: the surface, for `warpgrid report grid.json`",
             "- `report.md`, `grid.png`, `rods.png`: this report and its pictures", ""]
    return "\n".join(lines)
