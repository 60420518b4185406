"""Shared test set-up: the installed package, Warp quiet, a `device` fixture.

`python -m pytest` puts the repository root on sys.path: where warpgrid is installed, drop the
root so the tests import warpgrid as a user gets it from `pip install .` (with its package data);
a bare checkout (the GPU machine, with the clone on PYTHONPATH) imports the source tree. The
tests folder itself goes on the path for the shared helpers (`meshes`, `golden`).

Tests run on Warp's CPU device by default. Kernel and growth tests take the `device` fixture
instead, which runs them on the CPU and, where Warp sees one, on the first CUDA device too.
"""

import importlib.util
import os
import sys

import pytest

_TESTS = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.dirname(_TESTS)
_others = [p for p in sys.path if os.path.abspath(p or os.curdir) != _ROOT]
_saved, sys.path[:] = list(sys.path), _others
if importlib.util.find_spec("warpgrid") is None:  # not installed: the checkout it is
    sys.path[:] = _saved
sys.path.insert(0, _TESTS)

import warp as wp  # noqa: E402

wp.config.log_level = 30  # warnings and errors only
wp.init()
DEVICES = (["cpu"] if wp.is_cpu_available() else []) + (["cuda:0"] if wp.get_cuda_device_count() > 0 else [])
wp.set_device(DEVICES[0])


@pytest.fixture(params=DEVICES)
def device(request):
    """A Warp device alias: "cpu", then "cuda:0" where a GPU is present."""
    return request.param
