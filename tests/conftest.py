"""Shared test set-up: the installed package, Warp quiet, a `device` fixture.

`python -m pytest` puts the repository root on sys.path, where `warpgrid/` lacks its kernels
(they install from the top-level `kernels/` as `warpgrid.kernels`): drop the root so the tests
import warpgrid as a user gets it from `pip install .`. The tests folder itself goes on the path
for the shared helpers (`meshes`, `golden`).

Tests run on Warp's CPU device by default. Kernel and growth tests take the `device` fixture
instead, which runs them on the CPU and, where Warp sees one, on the first CUDA device too.
"""

import os
import sys

import pytest

_TESTS = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.dirname(_TESTS)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _ROOT]
sys.path.insert(0, _TESTS)

import warp as wp  # noqa: E402

wp.config.log_level = 30  # warnings and errors only
wp.init()
wp.set_device("cpu")

DEVICES = ["cpu"] + (["cuda:0"] if wp.get_cuda_device_count() > 0 else [])


@pytest.fixture(params=DEVICES)
def device(request):
    """A Warp device alias: "cpu", then "cuda:0" where a GPU is present."""
    return request.param
