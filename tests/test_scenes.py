"""Every shipped scene file runs: it loads, grows a grid that covers its surface, and says so."""

from importlib import resources

import pytest

import warpgrid as wg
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
