"""CBPM end to end: exact squares and rhombi on a plane, equal rods on curved shells, fronts in
parallel in all four quadrants, triangulation, size control, determinism and the USD recording."""

import math

import numpy as np
import pytest
from polylines import line
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.usd import read_frame, read_rounds, read_time_codes


@pytest.fixture(scope="module")
def plane():
    return builders.plane(size=(21.0, 21.0))


@pytest.fixture(scope="module")
def cap():
    return builders.sphere_cap(radius=25.0, footprint_radius=10.0)


def test_plane_with_perpendicular_curves_gives_an_exact_square_grid(plane, device):
    grid = wg.cbpm(plane, 2.0, curves=(line(0), line(90)), trim=False, device=device)
    report = wg.evaluate(grid, plane)
    assert grid.faces.shape[1] == 4
    np.testing.assert_allclose(grid.rod_lengths, 2.0, atol=1e-4)
    assert report.full.qq_mean > 0.9999
    # the lattice coordinates are the grid positions
    np.testing.assert_allclose(grid.nodes[:, :2], 2.0 * grid.lattice, atol=1e-4)
    assert len(grid.nodes) == 11 * 11  # a 21 m square at 2 m: -5..5 in both directions


def test_plane_with_a_sixty_degree_pair_gives_an_exact_rhombus_grid(plane):
    grid = wg.cbpm(plane, 2.0, curves=(line(0), line(60)), trim=False)
    np.testing.assert_allclose(grid.rod_lengths, 2.0, atol=1e-4)
    e1, e2 = np.array([2.0, 0.0]), 2.0 * np.array([0.5, math.sqrt(3) / 2])
    expected = grid.lattice[:, :1] * e1 + grid.lattice[:, 1:] * e2
    np.testing.assert_allclose(grid.nodes[:, :2], expected, atol=1e-4)
    # triangulated along the short diagonal: equilateral triangles
    tri = wg.cbpm(plane, 2.0, curves=(line(0), line(60)), triangulate=True, trim=False)
    report = wg.evaluate(tri, plane)
    assert tri.faces.shape[1] == 3 and len(tri.faces) == 2 * len(grid.faces)
    assert report.full.qt_mean > 0.9999
    np.testing.assert_allclose(tri.rod_lengths, 2.0, atol=1e-4)


def test_all_four_quadrants_grow(plane):
    grid = wg.cbpm(plane, 2.0, curves=(line(20), line(100)))
    signs = {(int(np.sign(i)), int(np.sign(j))) for i, j in grid.lattice if i and j}
    assert signs == {(1, 1), (1, -1), (-1, 1), (-1, -1)}


def test_curved_cap_keeps_quad_rods_at_R(cap):
    grid = wg.cbpm(cap, 2.0, curves=wg.Curve.plane_sections(cap, cap.centroid_point(), angle=90.0), trim=False)
    report = wg.evaluate(grid, cap)
    interior = report.interior
    assert interior.rods > 50
    within_mm = np.abs(grid.rod_lengths - grid.rod_rest) <= 0.001
    assert within_mm.mean() >= 0.99
    assert report.max_surface_distance < 0.005
    assert interior.regular_valence_share == 1.0


def test_shorter_diagonal_triangulation_picks_the_short_one(cap):
    curves = wg.Curve.plane_sections(cap, cap.centroid_point(), angle=70.0)
    grid = wg.cbpm(cap, 2.5, curves=curves, triangulate=True, diagonal="shorter", trim=False)
    quads = wg.cbpm(cap, 2.5, curves=curves, trim=False)
    p = quads.nodes[quads.faces]
    short = np.minimum(np.linalg.norm(p[:, 2] - p[:, 0], axis=1), np.linalg.norm(p[:, 3] - p[:, 1], axis=1))
    diagonals = grid.rod_lengths[len(quads.rods):]
    np.testing.assert_allclose(np.sort(diagonals), np.sort(short), rtol=1e-9)


def test_size_control_eq17(plane):
    grid = wg.cbpm(plane, 2.0, curves=(line(0), line(90)), sizing_i=wg.sizing.arithmetic(0.1), trim=False)
    d = grid.nodes[grid.rods[:, 1]] - grid.nodes[grid.rods[:, 0]]
    along_i = np.abs(d[:, 0]) > np.abs(d[:, 1])
    column = np.abs(grid.lattice[grid.rods]).max(axis=1)[:, 0]
    np.testing.assert_allclose(grid.rod_lengths[along_i], 2.0 * (1 + 0.1 * (column[along_i] - 1)), atol=1e-4)
    np.testing.assert_allclose(grid.rod_lengths[~along_i], 2.0, atol=1e-4)


def test_same_inputs_and_seed_give_the_same_grid(cap, device):
    curves = wg.Curve.plane_sections(cap, cap.centroid_point(), angle=60.0)
    a = wg.cbpm(cap, 2.5, curves=curves, seed=5, device=device)
    b = wg.cbpm(cap, 2.5, curves=curves, seed=5, device=device)
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.faces, b.faces)


def test_usd_recording_shows_fronts_in_all_quadrants(cap, tmp_path):
    path = tmp_path / "cbpm.usdc"
    curves = wg.Curve.plane_sections(cap, cap.centroid_point(), angle=90.0)
    with wg.UsdRecorder(path) as recorder:
        grid = wg.cbpm(cap, 2.5, curves=curves, recorder=recorder)
    rounds = read_rounds(path)
    labels = [label for label, _ in rounds]
    assert labels[0] == "base curves" and labels[1] == "front 2"
    starts = [t for _, t in rounds]
    assert starts == sorted(starts)
    times = read_time_codes(path)
    assert len(times) >= grid.meta["iterations"]
    nodes, rods, faces = read_frame(path, times[-1])
    np.testing.assert_allclose(nodes, grid.nodes, atol=1e-4)
    for t in starts:
        nodes, rods, faces = read_frame(path, t)
        assert rods.size == 0 or rods.max() < len(nodes)
    # the front-3 frame already has nodes in every quadrant
    front3 = dict(rounds)["front 3"]
    n3 = len(read_frame(path, front3)[0])
    quadrant_nodes = grid.lattice[:n3]
    assert {(int(np.sign(i)), int(np.sign(j))) for i, j in quadrant_nodes if i and j} == {
        (1, 1), (1, -1), (-1, 1), (-1, -1)}


def test_curves_that_do_not_cross_are_refused(plane):
    a = wg.Curve(np.array([[-5.0, 0, 0], [5.0, 0, 0]]))
    b = wg.Curve(np.array([[-5.0, 3, 0], [5.0, 4, 0]]))
    with pytest.raises(ValueError, match="do not cross"):
        wg.cbpm(plane, 2.0, curves=(a, b))


def test_bad_input_gets_a_clear_error(plane):
    with pytest.raises(ValueError, match="R must be > 0"):
        wg.cbpm(plane, 0.0, curves=(line(0), line(90)))
    with pytest.raises(ValueError, match="diagonal"):
        wg.cbpm(plane, 2.0, curves=(line(0), line(90)), diagonal="longest")
    with pytest.raises(ValueError, match="pair"):
        wg.cbpm(plane, 2.0, curves=line(0))


def test_a_quad_that_would_fold_stops_its_branch_and_says_so(plane):
    # a 60-degree rhombus has 60-degree corners: with a fold angle of 70 every quad "folds"
    with pytest.warns(wg.GrowthWarning, match="would fold"):
        grid = wg.cbpm(plane, 2.0, curves=(line(0), line(60)), fold_angle=70.0, trim=False, patches=1)
    folds = [s for s in grid.meta["stops"] if s["reason"] == "fold"]
    assert folds and all(s["angle"] < 70.0 for s in folds)
    assert len(grid.faces) == 0  # no quad survives: only the base curves remain
