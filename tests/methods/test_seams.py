"""Where one front cannot cover (issue 10): the oculus roof, the overhang and the blob, grown by
PBPM and CBPM from their defaults, with seams where fronts meet and patches where one crossing
cannot reach."""

import numpy as np
import pytest
from grid_checks import crossing_rods, sides_not_rods, turned_faces
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.growth.seams import SEAM_ROUND
from warpgrid.methods.defaults import default_centre
from warpgrid.surface.extend import caps_hole

R = 2.0


@pytest.fixture(scope="module")
def oculus():
    return builders.oculus()


@pytest.fixture(scope="module")
def oculus_grid(oculus):
    return wg.pbpm(oculus, R)


@pytest.fixture(scope="module")
def oculus_quads(oculus):
    return wg.cbpm(oculus, R)


def assert_sound(grid, surface, *, strict=True):
    """What the issue asks of every grid here: covers >= 0.99 with no fold, no rod under 0.3 R, no
    face turned, no rods crossing, seams whose faces' sides are rods and whose rods lie within
    [0.5 R, 1.5 R], no gap left open. Not ``strict``: only the rods to the seams' new nodes are held
    to that (the grid's own nodes may come closer), and gaps under R across may stay open."""
    assert wg.evaluate(grid, surface).coverage >= 0.99
    assert grid.meta["folds"] == []
    assert not strict or grid.rod_lengths.min() >= 0.3 * R - 1e-9
    assert turned_faces(grid, surface) == 0 and crossing_rods(grid, surface) == 0
    assert sides_not_rods(grid, grid.seam_faces) == 0
    for seam in grid.meta["seams"]:
        assert seam["faces"] > 0 and (not strict or 0.5 <= seam["rod_range_R"][0] <= seam["rod_range_R"][1] <= 1.5)
    sides = np.concatenate([grid.seam_faces[:, [k, (k + 1) % 3]] for k in range(3)]) if len(grid.seam_faces) else []
    to_new = [s for s in sides if (grid.rounds[s] == SEAM_ROUND).any()]
    lengths = np.array([np.linalg.norm(grid.nodes[a] - grid.nodes[b]) for a, b in to_new]) / R
    assert ((lengths >= 0.5) & (lengths <= 1.5)).all()
    assert all(not strict and max(g["extent"]) < R for g in grid.meta["seam_gaps"])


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
    assert_sound(grid, oculus)
    assert grid.meta["stop"] == "off_surface"
    seams = grid.meta["seams"]
    assert len(seams) == 1 and len(grid.seam_faces) == seams[0]["faces"] > 0
    assert seams[0]["irregular_nodes"] > 0
    assert seams[0]["centre"][0] > 9.0  # behind the oculus, seen from the centre at x = -16.5


def test_pbpm_alpha_on_the_oculus_is_no_worse_than_on_a_dome_of_its_wall_slope(oculus, oculus_grid):
    """The oculus's interior alpha' comes from its 60-degree walls, not from the seam (see
    benchmarks/oculus_alpha.py): a sphere cap whose edge is as steep (and whose interior holds as
    much Gaussian curvature) does worse, and the same roof with 30-degree walls does better than
    the plain roof."""
    away = wg.evaluate(oculus_grid, oculus).interior.alpha_prime
    dome = builders.sphere_cap(radius=30.0, footprint_radius=26.0)  # its edge at 60 degrees
    assert away < wg.evaluate(wg.pbpm(dome, R), dome).interior.alpha_prime
    gentle = builders.oculus(wall=30.0)
    roof = builders.roof()
    assert (wg.evaluate(wg.pbpm(gentle, R), gentle).interior.alpha_prime
            < wg.evaluate(wg.pbpm(roof, R), roof).interior.alpha_prime)


def test_cbpm_covers_the_oculus_roof_with_two_patches_and_seam_bands(oculus, oculus_quads):
    grid = oculus_quads
    assert_sound(grid, oculus)
    first, second = grid.meta["patches"]
    assert first["origin"][0] < -9.0 < 9.0 < second["origin"][0]  # one each side of the oculus
    seams = grid.meta["seams"]
    assert len(seams) == 2 and {np.sign(s["centre"][1]) for s in seams} == {-1.0, 1.0}  # above and below it
    for seam in seams:
        assert seam["extent"][0] < 4.0 * R  # a band between the patches, across the roof
        assert seam["extent"][1] > 5.0 * R
    assert len(grid.seam_faces) < 0.25 * len(grid.faces)
    q = wg.evaluate(grid, oculus).interior
    assert q.alpha_prime < 1e-3  # the quad nets' rods stay at R up to the seams


def test_cbpm_from_one_crossing_leaves_the_oculus_roof_half_empty(oculus):
    grid = wg.cbpm(oculus, R, patches=1)
    assert len(grid.meta["patches"]) == 1 and not grid.meta["seams"]
    assert wg.evaluate(grid, oculus).coverage < 0.8  # its lattice lines cannot wrap round the oculus


def test_cbpm_patches_must_be_a_count():
    with pytest.raises(wg.errors.GridError, match="patches must be an integer >= 1"):
        wg.cbpm(builders.plane(size=(10.0, 10.0)), R, patches=0)


def test_cbpm_covers_the_overhang_along_its_lines_of_curvature():
    shell = builders.overhang()
    grid = wg.cbpm(shell, R)
    assert_sound(grid, shell)
    assert len(grid.meta["patches"]) == 1 and grid.meta["seams"] == []  # no front meets another


def test_cbpm_covers_the_blob_with_seams_where_its_quadrants_meet():
    blob = builders.blob()
    grid = wg.cbpm(blob, R)
    assert_sound(grid, blob)
    assert len(grid.meta["seams"]) >= 2
    assert all(s["centre"][2] < 5.0 for s in grid.meta["seams"])  # below the widest section
    assert len(grid.seam_faces) < 0.25 * len(grid.faces)


def test_no_seam_crosses_a_base_curve_past_where_its_quadrants_met():
    """At R = 3 m the blob's quadrants meet higher up and leave the base curve's last nodes in no
    quad: they go, and the seam closes the gap without crossing their rods."""
    blob = builders.blob()
    grid = wg.cbpm(blob, 3.0)
    assert grid.meta["seams"] and crossing_rods(grid, blob) == 0
    in_faces = np.zeros(len(grid.nodes), dtype=bool)
    for face in grid.polygons():
        in_faces[np.asarray(face, dtype=np.int64)] = True
    assert in_faces.all()


def test_patches_and_seam_bands_cover_the_overhang_from_poor_base_curves():
    """Vertical plane sections at 45 degrees cut the curl obliquely and converge: one quadrant
    dies at front 5 and leaves a third of the shell to later patches; the seams stay bands."""
    shell = builders.overhang()
    curves = wg.Curve.plane_sections(shell, default_centre(shell), direction=45.0)
    grid = wg.cbpm(shell, R, curves=curves)
    assert_sound(grid, shell, strict=False)  # the converging base curves' own nodes come 0.22 R apart
    assert len(grid.meta["patches"]) == 3
    assert len(grid.seam_faces) < 0.6 * len(grid.faces)
    new = grid.nodes[grid.rounds == SEAM_ROUND]
    assert len(new) < 0.1 * len(grid.nodes)


def test_pbpm_on_the_blob_names_its_fold_and_keeps_a_sound_grid():
    surface = builders.blob()
    with pytest.warns(wg.errors.GrowthWarning, match="folds or overlaps"):
        grid = wg.pbpm(surface, R)
    assert grid.meta["stop"] == "fold" and grid.meta["folds"][0]["ring"] > 5
    # the ring that moved with the folding one is put back: no fold is left in the grid
    assert turned_faces(grid, surface) == 0 and crossing_rods(grid, surface) == 0


def test_pbpm_on_the_overhang_names_its_fold():
    surface = builders.overhang()
    with pytest.warns(wg.errors.GrowthWarning, match="folds or overlaps"):
        grid = wg.pbpm(surface, R)
    assert grid.meta["stop"] == "fold"
    assert turned_faces(grid, surface) == 0 and crossing_rods(grid, surface) == 0


def test_seam_faces_survive_the_json_file(oculus_grid, tmp_path):
    back = wg.Grid.load(oculus_grid.save(tmp_path / "grid.json"))
    np.testing.assert_array_equal(back.seam_faces, oculus_grid.seam_faces)


def test_report_lists_and_draws_the_seams_and_patches(oculus, oculus_quads, tmp_path):
    from warpgrid.quality import report

    text = report.write_report(oculus_quads, oculus, tmp_path, title="Oculus").read_text()
    assert "seams (where the growth met itself" in text and "irregular nodes" in text
    assert "patches (quad nets from crossings of their own): 2" in text
    assert "gaps left open" not in text
    assert (tmp_path / "grid.png").stat().st_size > 10_000


def test_report_lists_the_gaps_left_open():
    from warpgrid.quality.report import _seam_items

    items = _seam_items([], [{"centre": [1.0, 2.0, 3.0], "extent": [4.0, 5.0, 0.5], "places": 7}])
    assert items == ["gaps left open (too wide for a seam band; uncovered): 1",
                     "gap 1: at (1.0, 2.0, 3.0) m, extent 4.0 x 5.0 x 0.5 m"]
