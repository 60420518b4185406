"""The paper's CBPM case studies: where PBPM breaks down (the Admirant shell) and CBPM does not,
and CBPM's equal rods on every curved scene."""

import warnings

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid as wg


def face_area(grid):
    p = grid.nodes[grid.faces]
    if grid.faces.shape[1] == 4:
        return 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1).sum()
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()


@pytest.fixture(scope="module")
def admirant():
    return builders.admirant()


def test_pbpm_reports_the_fold_on_the_admirant_shell(admirant):
    with pytest.warns(wg.GrowthWarning, match=r"ring \d+ folds or overlaps"):
        grid = wg.pbpm(admirant, 2.1)
    assert grid.meta["stop"] == "fold"
    fold = grid.meta["folds"][0]
    assert fold["ring"] >= 2 and (fold["flipped"] or fold["overlaps"])
    with pytest.raises(wg.FoldError) as err:
        wg.pbpm(admirant, 2.1, on_fold="raise")
    assert err.value.ring == fold["ring"]


def test_cbpm_covers_the_admirant_shell_where_pbpm_stops(admirant):
    # The paper's PBPM (the squares of eq. 7) folds early on the shrinking sections; under the
    # tolerance objective it gets further (ring 10, not 7), but still folds.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wg.GrowthWarning)
        pbpm = wg.pbpm(admirant, 2.1, objective="squared")
    curves = wg.Curve.plane_sections(admirant, admirant.centroid_point(), angle=90.0)
    cbpm = wg.cbpm(admirant, 2.1, curves=curves)
    assert face_area(cbpm) >= 0.8 * admirant.area  # untrimmed: the grid stops short of the edge
    assert face_area(cbpm) > 1.3 * face_area(pbpm)
    assert not cbpm.meta["folds"]


@pytest.mark.parametrize("name, R", [("random_surface", 2.5), ("admirant", 2.1), ("parabolic", 2.5)])
@pytest.mark.parametrize("angle", [90.0, 60.0])
def test_cbpm_interior_quad_rods_are_within_a_millimetre(name, R, angle):
    surface = builders.build(name)
    curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=angle)
    grid = wg.cbpm(surface, R, curves=curves)
    report = wg.evaluate(grid, surface)
    interior_faces = surface.distance_to_boundary(grid.nodes)[grid.faces].min(axis=1) >= R
    edges = np.sort(np.concatenate([grid.faces[interior_faces][:, [k, (k + 1) % 4]] for k in range(4)]), axis=1)
    edges = np.unique(edges, axis=0)
    lengths = np.linalg.norm(grid.nodes[edges[:, 1]] - grid.nodes[edges[:, 0]], axis=1)
    assert len(edges) > 50
    assert np.mean(np.abs(lengths - R) <= 0.001) >= 0.99
    assert report.max_surface_distance < 0.005
