"""Tests run on Warp's CPU device, whatever the machine has, against the installed package.

`python -m pytest` puts the repository root on sys.path, where `warpgrid/` lacks its kernels
(they install from the top-level `kernels/` as `warpgrid.kernels`): drop the root so the tests
import warpgrid as a user gets it from `pip install .`.
"""

import os
import sys

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _ROOT]

import warp as wp  # noqa: E402

wp.config.log_level = 30  # warnings and errors only
wp.init()
wp.set_device("cpu")
