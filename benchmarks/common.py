"""Shared by the benchmark scripts: what machine this is, and appending to RESULTS.md."""

from __future__ import annotations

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
