"""Every shipped scene (scenes/*.toml, and its triangulated tri60 variant where it has one) grows a
consistent grid: every side of every face, boundary panels included, is a rod; no panel repeats a
node."""

from importlib import resources

import numpy as np
import pytest

from warpgrid.scene import Scene


def scene_runs():
    runs = []
    for entry in sorted(resources.files("warpgrid.scenes").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            with resources.as_file(entry) as path:
                variants = [None] + [v for v in Scene.variants(path) if v == "tri60"]
                runs += [(entry.name, variant) for variant in variants]
    return runs


@pytest.mark.parametrize("file, variant", scene_runs())
def test_no_face_edge_without_a_rod(file, variant):
    with resources.as_file(resources.files("warpgrid.scenes") / file) as path:
        grid, _ = Scene.load(path, variant=variant).run()
    rods = {tuple(r) for r in np.sort(grid.rods, axis=1).tolist()}
    sides = {tuple(e) for e in grid.face_edges().tolist()}
    assert len(grid.boundary_faces) > 0  # the trimmed scenes have boundary panels to check
    assert sides - rods == set()
    assert all(len(set(face.tolist())) == len(face) >= 3 for face in grid.boundary_faces)
