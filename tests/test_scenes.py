"""Every shipped scene file runs: it loads, grows a grid that covers its surface, and says so."""

import dataclasses
from importlib import resources

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.methods.cbpm import SETTINGS as CBPM
from warpgrid.methods.pbpm import SETTINGS as PBPM
from warpgrid.scene import Scene

SCENE_FILES = sorted(p.name for p in resources.files("warpgrid.scenes").iterdir() if p.name.endswith(".toml"))


def test_the_scenes_are_shipped():
    assert {"roof.toml", "admirant.toml", "random.toml", "parabolic.toml"} <= set(SCENE_FILES)


@pytest.mark.parametrize("name", SCENE_FILES)
def test_scene_grows_a_grid_covering_its_surface(name):
    with resources.as_file(resources.files("warpgrid.scenes") / name) as path:
        scene = Scene.load(path)
        grid, surface = scene.run(device="cpu")
    report = wg.evaluate(grid, surface)
    assert len(grid.nodes) > 50
    assert report.coverage >= 0.97, f"{name}: coverage {report.coverage:.3f}"
    assert report.interior.alpha_prime < 0.05
    assert not grid.meta["folds"]


@pytest.mark.parametrize("method, relax", [("cbpm", ""), ("pbpm", ""), ("cbpm", "[relax]\nmax_iterations = 40\n")])
def test_a_scene_grows_the_grid_of_the_same_call(tmp_path, method, relax):
    """A scene without [relax] takes the method's own relaxation defaults (CBPM's are tighter
    than PBPM's); a [relax] table replaces only the fields it names."""
    path = tmp_path / "scene.toml"
    path.write_text(f'[surface]\nbuilder = "roof"\n\n[{method}]\nR = 3.0\n\n{relax}')
    grid, _ = Scene.load(path).run()
    settings = {"cbpm": CBPM, "pbpm": PBPM}[method]
    if relax:
        settings = dataclasses.replace(settings, max_iterations=40)
    direct = getattr(wg, method)(builders.roof(), 3.0, settings=settings)
    np.testing.assert_array_equal(grid.nodes, direct.nodes)
