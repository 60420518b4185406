"""Shared by the benchmark scripts: what machine this is, and appending to RESULTS.md."""

from __future__ import annotations

import argparse
import datetime
import os
import platform
from pathlib import Path

import warp as wp

# WARPGRID_RESULTS redirects the output (e.g. on the GPU machine, whose files come back separately).
RESULTS = Path(os.environ.get("WARPGRID_RESULTS", Path(__file__).with_name("RESULTS.md")))


def machine(device=None) -> str:
    """One line naming the machine and the Warp device."""
    wp.init()
    device = wp.get_device(device)
    name = device.name if device.is_cuda else platform.processor() or platform.machine()
    return (f"{platform.node()} ({os.cpu_count()} cores, {platform.system()} {platform.machine()}), "
            f"Warp {wp.__version__} on {device} [{name}], Python {platform.python_version()}")


def append(title: str, body: str, *, device=None) -> None:
    """Append a dated section to benchmarks/RESULTS.md."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    with RESULTS.open("a") as f:
        f.write(f"\n## {title}\n\n{stamp}, {machine(device)}\n\n{body.rstrip()}\n")


def arguments(description: str, **extra) -> argparse.Namespace:
    """The options every benchmark takes (--device, --no-append) plus `extra` (name -> add_argument
    keywords), parsed; Warp is set to print warnings and errors only."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--device", default=None)
    parser.add_argument("--no-append", action="store_true")
    for name, options in extra.items():
        parser.add_argument(name, **options)
    wp.config.log_level = 30
    return parser.parse_args()
