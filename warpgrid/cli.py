"""The `warpgrid` command: run a scene file or the built-in roof demo, redraw a report, export a grid.

    warpgrid demo -o out/
    warpgrid run scenes/roof.toml -o out/ -R 2 --alpha 30 --method cbpm --no-record --quiet
    warpgrid report out/grid.json
    warpgrid export out/grid.json --to 3dm

A user mistake (a bad scene, file, flag or folder) prints one line, ``warpgrid: error: ...``, and
exits with 2; an interruption (Ctrl-C) keeps the recording so far in OUT/partial/ and exits with
130; a full disk or another write failure exits with 1 and leaves OUT as it was. ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import re
import sys
import traceback
import warnings
from importlib import resources
from pathlib import Path

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = _parser().parse_args(argv)
    _quiet_warp(verbose=args.verbose)
    from .errors import GridError

    bar = []  # the progress bar of the running command, so a warning can break its line
    with warnings.catch_warnings():
        warnings.showwarning = lambda message, category, *rest: _show_warning(message, bar)
        try:
            return _dispatch(args, bar)
        except GridError as err:
            return _fail(args, f"error: {err}", EXIT_USAGE, bar)
        except KeyboardInterrupt:
            return _fail(args, "interrupted; the earlier files in the output folder are as they were, the "
                         "recording so far (if any) is in OUT/partial/", EXIT_INTERRUPTED, bar)
        except OSError as err:
            return _fail(args, f"error: cannot write {err.filename or ''} ({err.strerror or err}); the earlier "
                         "files in the output folder are as they were", EXIT_FAILED, bar)
        except RuntimeError as err:  # pxr raises Tf.ErrorException (a RuntimeError) for a failed save
            return _fail(args, f"error: {_usd_reason(err)}; the earlier files in the output folder are as they "
                         "were (--debug for the traceback)", EXIT_FAILED, bar)
        except Exception as err:  # a bug of warpgrid's: still one line, the traceback on demand
            return _fail(args, f"internal error: {type(err).__name__}: {err} (--debug for the traceback)",
                         EXIT_FAILED, bar)


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show the traceback of an error")
    common.add_argument("--verbose", action="store_true", help="show Warp's messages (banner, module loads)")
    parser = argparse.ArgumentParser(prog="warpgrid", description="Progressive grids on free-form surfaces.")
    parser.add_argument("--version", action="version", version=f"warpgrid {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", parents=[common], help="grow the grid of a scene file")
    run.add_argument("scene", type=Path, help="scene file (TOML)")
    run.add_argument("--variant", default=None, help="run this named variant of the scene")
    run.add_argument("--all", action="store_true", help="run the scene and all its variants, into OUT/<name>/")
    demo = sub.add_parser("demo", parents=[common], help="grow the built-in roof scene (the paper's case 3.3)")
    for p in (run, demo):
        p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
        p.add_argument("--device", default=None, help="Warp device, e.g. cpu or cuda:0 (default: Warp's)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        p.add_argument("-R", type=float, default=None, help="rod length R [m] (overrides the scene's)")
        p.add_argument("--alpha", type=float, default=None,
                       help="grid direction [degrees]: PBPM's alpha, CBPM's plane-section direction")
        p.add_argument("--method", choices=("pbpm", "cbpm"), default=None,
                       help="grow with this method (CBPM on plane sections crossing at 90 degrees if the scene "
                            "names no curves)")
        p.add_argument("--max-nodes", type=int, default=None, help="node budget (default about 2 million)")
        p.add_argument("--no-record", action="store_true", help="write no grid.usdc (the growth's recording)")
        p.add_argument("--record-every", type=int, default=None, metavar="N",
                       help="record every N-th relaxation iteration (overrides record.every)")
    report = sub.add_parser("report", parents=[common], help="write report.md and pictures for a saved grid")
    report.add_argument("grid", type=Path, help="grid.json written by `warpgrid run`")
    report.add_argument("--surface", type=Path, default=None,
                        help="the surface mesh (default: surface.obj next to the grid)")
    report.add_argument("-o", "--out", type=Path, default=None, help="output folder (default: the grid's)")
    export = sub.add_parser("export", parents=[common], help="write a saved grid for other tools")
    export.add_argument("grid", type=Path, help="grid.json written by `warpgrid run`")
    export.add_argument("--to", required=True, choices=("3dm", "csv", "obj", "usd", "json"),
                        help="Rhino .3dm, a folder of CSV tables, .obj, static .usdc, or .json")
    export.add_argument("-o", "--out", type=Path, default=None,
                        help="the file (for csv: the folder) to write (default: beside the grid)")
    export.add_argument("--surface", type=Path, default=None, help="surface mesh written into a .usdc")
    return parser


def _dispatch(args, bar: list) -> int:
    from . import runs

    if args.command == "report":
        path = runs.report_grid(args.grid, surface=args.surface, out=args.out)
        print(f"warpgrid: wrote {path}")
        return EXIT_OK
    if args.command == "export":
        print(f"warpgrid: wrote {runs.export_grid(args.grid, to=args.to, out=args.out, surface=args.surface)}")
        return EXIT_OK
    device = _device(args.device, verbose=args.verbose)
    if args.command == "demo":
        with resources.as_file(resources.files("warpgrid.scenes") / "roof.toml") as path:
            _run_one(args, path, None, args.out, device, bar)
        return EXIT_OK
    from .scene import Scene

    if not args.all:
        _run_one(args, args.scene, args.variant, args.out, device, bar)
        return EXIT_OK
    for variant in [None, *Scene.variants(args.scene)]:
        out = args.out / (variant or "base")
        if out.is_symlink():
            from .errors import GridError

            raise GridError(f"{out} is a symbolic link; warpgrid does not write through links: remove it")
        _run_one(args, args.scene, variant, out, device, bar)
    return EXIT_OK


def _run_one(args, path, variant, out: Path, device, bar: list):
    """One scene (or variant) into ``out``, with the command's overrides; the summary on stdout."""
    from .runs import ProgressBar, run_scene
    from .scene import Scene

    scene = Scene.load(path, variant=variant).overridden(
        R=args.R, alpha=args.alpha, method=args.method, max_nodes=args.max_nodes, record_every=args.record_every)
    bar[:] = [] if args.quiet else [ProgressBar(scene.name, word="front" if scene.method == "cbpm" else "ring")]
    result = run_scene(scene, out, device=device, record=not args.no_record, progress=bar[0] if bar else None)
    bar[:] = []
    print(f"{scene.name}: {result['grid']} in {result['seconds']:.1f} s -> {Path(out)}/")


def _device(name, *, verbose: bool):
    """The --device flag as a Warp device, checked before the scene is read."""
    from .methods.entry import check_device

    with _native_quiet(not verbose):  # asking for CUDA without a driver prints native errors
        return check_device(name, "--device")


def _quiet_warp(*, verbose: bool):
    """Warp's banner, module loads and native warnings (a missing CUDA driver) only with --verbose."""
    import warp as wp

    wp.config.log_level = logging.INFO if verbose else logging.WARNING
    with _native_quiet(not verbose):
        wp.init()


@contextlib.contextmanager
def _native_quiet(quiet: bool):
    """Standard error closed at the file descriptor, for what Warp's native library prints."""
    if not quiet:
        yield
        return
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _usd_reason(err: Exception) -> str:
    """The reason a pxr error gives (the quoted text of its first line), without the C++ location."""
    lines = [line.strip() for line in str(err).strip().splitlines() if line.strip()]
    first = next((line for line in lines if "No space" in line), lines[0] if lines else type(err).__name__)
    quoted = re.findall(r"'([^']*)'", first)
    return (quoted[-1] if quoted else first)[:300]


def _show_warning(message, bar: list):
    """A warning on a line of its own, without the source line that Python adds."""
    if bar:
        bar[0].break_line()
    print(f"warpgrid: warning: {message}", file=sys.stderr)


def _fail(args, message: str, status: int, bar: list) -> int:
    if bar:
        bar[0].break_line()
    if getattr(args, "debug", False):
        traceback.print_exc()
    print(f"warpgrid: {message}", file=sys.stderr)
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
