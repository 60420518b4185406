"""Where one front cannot cover: the oculus roof, the overhang and the blob, with seams (issue 10)."""

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.growth.fronts import surface_normals
from warpgrid.methods.defaults import default_centre
from warpgrid.quality.coverage import grid_triangles
from warpgrid.surface.extend import caps_hole

R = 2.0


@pytest.fixture(scope="module")
def oculus():
    return builders.oculus()


@pytest.fixture(scope="module")
def oculus_grid(oculus):
    return wg.pbpm(oculus, R)


def turned_faces(grid, surface):
    """How many faces (lattice, boundary, seam) turn against the surface normal."""
    tris = grid_triangles(grid)
    p = grid.nodes[tris]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return int(np.sum(np.einsum("ij,ij->i", normal, surface_normals(surface, p.mean(axis=1))) <= 0.0))


def test_oculus_is_left_open_and_the_centre_is_on_the_roof(oculus):
    extended = oculus.extended(3 * R)
    assert len(extended.boundary_loops) == 2  # the oculus stays open sky
    assert len(oculus.extended(3 * R, holes="cap").boundary_loops) == 1
    centre = default_centre(oculus)
    reach = oculus.distance_to_boundary(oculus.vertices).max()
    assert oculus.distance_to_boundary(centre[None])[0] >= 0.99 * reach
    assert oculus.distance_to_boundary(oculus.centroid_point()[None])[0] < 0.1 * reach  # on the rim


def test_a_gentle_hole_is_capped_a_steep_one_left_open():
    ring = np.stack([np.cos(np.linspace(0, 2 * np.pi, 40, endpoint=False)),
                     np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False)), np.zeros(40)], axis=1)[::-1]
    flat = np.tile([0.0, 0.0, 1.0], (40, 1))
    steep = np.concatenate([-0.87 * ring[:, :2], np.full((40, 1), 0.5)], axis=1)  # the wall at 60 degrees
    assert caps_hole(ring, flat) and not caps_hole(ring, steep)
    assert caps_hole(ring, steep, "cap") and not caps_hole(ring, flat, "open")


def test_pbpm_covers_the_oculus_roof_with_a_seam(oculus, oculus_grid):
    grid = oculus_grid
    report = wg.evaluate(grid, oculus)
    assert report.coverage >= 0.99
    assert grid.meta["folds"] == [] and grid.meta["stop"] == "off_surface"
    assert grid.rod_lengths.min() >= 0.3 * R - 1e-9
    assert turned_faces(grid, oculus) == 0
    seams = grid.meta["seams"]
    assert len(seams) == 1 and len(grid.seam_faces) == seams[0]["faces"] > 0
    assert seams[0]["irregular_nodes"] > 0 and 0.5 <= seams[0]["rod_range_R"][0] <= seams[0]["rod_range_R"][1] <= 1.5
    assert seams[0]["centre"][0] > 9.0  # behind the oculus, seen from the centre at x = -16.5
    # without seams the rings fold where they meet behind the oculus and the growth stops there
    assert report.interior.alpha_prime < 0.02


def test_seam_faces_survive_the_json_file(oculus_grid, tmp_path):
    back = wg.Grid.load(oculus_grid.save(tmp_path / "grid.json"))
    np.testing.assert_array_equal(back.seam_faces, oculus_grid.seam_faces)


def test_report_lists_and_draws_the_seams(oculus, oculus_grid, tmp_path):
    from warpgrid.quality import report

    text = report.write_report(oculus_grid, oculus, tmp_path, title="Oculus").read_text()
    assert "seams (where the growth met itself" in text and "irregular nodes" in text
    assert (tmp_path / "grid.png").stat().st_size > 10_000


@pytest.mark.parametrize("name", ["overhang", "blob"])
def test_cbpm_covers_the_overhang_and_the_blob(name):
    surface = builders.build(name)
    grid = wg.cbpm(surface, R)
    assert wg.evaluate(grid, surface).coverage >= 0.99
    assert grid.rod_lengths.min() >= 0.3 * R - 1e-9
    assert turned_faces(grid, surface) == 0
    assert grid.meta["folds"] == []
    # the blob's quadrants meet below its widest section; the overhang's, along its lines of
    # curvature, never meet
    assert bool(grid.meta["seams"]) == (name == "blob")
    assert all(s["faces"] > 0 and 0.5 <= s["rod_range_R"][0] <= s["rod_range_R"][1] <= 1.5
               for s in grid.meta["seams"])


def test_pbpm_on_the_blob_names_its_fold():
    surface = builders.blob()
    with pytest.warns(wg.errors.GrowthWarning, match="folds or overlaps"):
        grid = wg.pbpm(surface, R)
    assert grid.meta["stop"] == "fold" and grid.meta["folds"][0]["ring"] > 5
