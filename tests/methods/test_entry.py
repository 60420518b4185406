"""What pbpm and cbpm refuse before they grow (warpgrid.methods.entry): runaway budgets, R larger
than the surface, several pieces, millimetre units, nearly parallel base curves, bad arguments;
and what they tell after: folds next to holes, fold reports by lattice coordinates and points,
CBPM's front estimate. Every case ends in seconds (tests/README.md lists them)."""

import math
import sys
import time
import warnings

import numpy as np
import pytest
import trimesh
from polylines import line
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.methods import entry


@pytest.fixture(scope="module")
def plane():
    return builders.plane(size=(10.0, 10.0))


@pytest.fixture(scope="module")
def roof():
    return builders.roof()


def holed_plane(size=20.0, n=40, centre=(3.0, 2.0), radius=2.0):
    """A gently curved 20 m square with a round hole (radius 2 m) near its middle."""
    x = np.linspace(-size / 2, size / 2, n + 1)
    X, Y = np.meshgrid(x, x)
    vertices = np.c_[X.ravel(), Y.ravel(), 0.02 * X.ravel() ** 2]
    faces = []
    for i in range(n):
        for j in range(n):
            a = i * (n + 1) + j
            cx, cy = 0.5 * (x[j] + x[j + 1]), 0.5 * (x[i] + x[i + 1])
            if (cx - centre[0]) ** 2 + (cy - centre[1]) ** 2 >= radius ** 2:
                faces += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return wg.Surface(vertices, np.array(faces), name="holed")


def test_tiny_R_is_refused_at_once_with_the_estimate(roof):
    start = time.perf_counter()
    with pytest.raises(wg.GridError, match=r"about 1,00\d,\d{3},\d{3} nodes at R = 0.001 m.*max_nodes = 2,000,000; use "
                                           r"R >= 0.02\d+ m"):
        wg.pbpm(roof, 0.001)
    assert time.perf_counter() - start < 5.0


def test_the_budget_is_a_parameter(roof):
    with pytest.raises(wg.GridError, match="over max_nodes = 100"):
        wg.pbpm(roof, 2.0, max_nodes=100)
    with pytest.raises(wg.GridError, match="max_nodes must be an integer"):
        wg.pbpm(roof, 2.0, max_nodes="many")


def test_estimate_counts_the_cells_of_the_surface_and_band(plane):
    assert entry.estimate_nodes(plane, 1.0) == math.ceil(100.0 / (math.sqrt(3) / 2)) + 1
    quads = entry.estimate_nodes(plane, 1.0, angle=90.0)
    assert quads == 101
    banded = entry.estimate_nodes(plane, 1.0, margin=2.0, angle=90.0)
    assert banded == math.ceil(100.0 + 40.0 * 2.0 + math.pi * 4.0) + 1


def test_a_millimetre_mesh_is_refused_and_the_units_named(roof, tmp_path):
    path = tmp_path / "roof_mm.stl"
    trimesh.Trimesh(roof.vertices * 1000.0, roof.faces).export(path)
    mm = wg.Surface.load(path)
    with pytest.warns(wg.GrowthWarning, match="units='mm'"):
        with pytest.raises(wg.GridError, match=r"nodes at R = 2 m.*units='mm'"):
            wg.pbpm(mm, 2.0)
    metres = wg.Surface.load(path, units="mm")
    assert metres.area == pytest.approx(roof.area, rel=1e-6)


@pytest.mark.parametrize("method", ["pbpm", "cbpm"])
def test_R_larger_than_the_surface_is_an_error(plane, method):
    run = wg.pbpm if method == "pbpm" else lambda s, R: wg.cbpm(s, R, curves=(line(0), line(90)))
    with pytest.raises(wg.GridError, match=r"R = 8 m is too large for this surface \(10 x 10 x 0 m.*try R <= 5 m"):
        run(plane, 8.0)


def test_two_pieces_are_refused_with_their_areas():
    a = trimesh.creation.box(extents=(10.0, 10.0, 0.1))
    b = a.copy()
    b.apply_translation((60.0, 0.0, 0.0))
    top = lambda m: trimesh.Trimesh(m.vertices, m.faces[m.triangles_center[:, 2] > 0.04])  # noqa: E731
    both = wg.Surface.from_trimesh(trimesh.util.concatenate([top(a), top(b)]))
    with pytest.raises(wg.GridError, match=r"2 separate pieces \(100, 100 m\^2\).*split"):
        wg.pbpm(both, 2.0)


def test_loose_debris_is_only_warned_of(plane):
    speck = trimesh.Trimesh([[30, 0, 0], [30.1, 0, 0], [30, 0.1, 0]], [[0, 1, 2]])
    mesh = trimesh.util.concatenate([trimesh.Trimesh(plane.vertices, plane.faces), speck])
    with pytest.warns(wg.GrowthWarning, match="1 tiny loose pieces"):
        grid = wg.pbpm(wg.Surface.from_trimesh(mesh), 2.0)
    assert len(grid.nodes) > 20


@pytest.mark.parametrize("b2, angle", [(line(5.0), "5.0"), (line(0.0), "0.0"), (line(180.0), "0.0")],
                         ids=["5 degrees", "identical", "reversed"])
def test_nearly_parallel_base_curves_are_refused_with_the_angle(plane, b2, angle):
    start = time.perf_counter()
    with pytest.raises(wg.GridError, match=rf"cross at {angle} degrees.*at least 15 degrees apart"):
        wg.cbpm(plane, 1.0, curves=(line(0.0), b2))
    assert time.perf_counter() - start < 5.0


def test_a_runaway_covering_margin_is_refused(plane):
    with pytest.raises(wg.GridError, match="would have to run .* past the boundary"):
        entry.check_margin(1e7, plane, 20.0, "cbpm")
    assert entry.check_margin(3.0, plane, 60.0, "cbpm") == 3.0


def test_polyline_base_curves_above_the_surface_end_quickly(roof):
    b1 = np.array([[-25.0, 0.0, 5.0], [25.0, 0.0, 5.0]])
    b2 = np.array([[0.0, -20.0, 5.0], [0.0, 20.0, 5.0]])
    start = time.perf_counter()
    grid = wg.cbpm(roof, 2.0, curves=(b1, b2))
    assert time.perf_counter() - start < 30.0 and len(grid.faces) > 100


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"alpha": "x"}, "alpha must be a number, got 'x'"),
        ({"alpha": float("nan")}, "alpha must be a finite number"),
        ({"max_rings": "3"}, "max_rings must be an integer >= 1, got '3'"),
        ({"seed": "3"}, "seed must be an integer >= 0"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"mode": "fast"}, "mode must be one of 'default', 'paper'"),
        ({"on_fold": "ignore"}, "on_fold must be one of"),
        ({"trim": "no"}, "trim must be true or false"),
        ({"merge": -0.1}, "merge must be a finite number >= 0"),
        ({"extension": 0.0}, "extension must be > 0"),
        ({"center": "middle"}, "center must be a finite point"),
        ({"center": (100.0, 0.0, 0.0)}, r"center \[100.0, 0.0, 0.0\] is 95.000 m from the surface, more than R = 2 m"),
        ({"sizing": {"kind": "spiral"}}, "sizing: size schedule: kind must be one of"),
        ({"settings": {"eta": 0.1}}, "settings must be a warpgrid.RelaxSettings"),
        ({"progress": 3}, "progress must be a function"),
        ({"recorder": "out.usdc"}, "recorder must be a warpgrid.UsdRecorder"),
        ({"device": "cuda:7"}, "no Warp device 'cuda:7'"),
    ],
)
def test_pbpm_arguments_get_a_GridError_naming_them(plane, kwargs, message):
    with pytest.raises(wg.GridError, match=f"pbpm: {message}"):
        wg.pbpm(plane, 2.0, **kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"curves": "two lines"}, "curves must be a pair"),
        ({"curves": (line(0), "x")}, "base curve B2 must be a Curve"),
        ({"triangulate": 1}, "triangulate must be true or false"),
        ({"diagonal": "long"}, "diagonal must be one of"),
        ({"max_fronts": 2.5}, "max_fronts must be an integer"),
        ({"fold_angle": -1}, "fold_angle must be > 0"),
        ({"sizing_i": 7}, "sizing_i: size schedule"),
    ],
)
def test_cbpm_arguments_get_a_GridError_naming_them(plane, kwargs, message):
    args = {"curves": (line(0), line(90)), **kwargs}
    with pytest.raises(wg.GridError, match=f"cbpm: {message}"):
        wg.cbpm(plane, 2.0, **args)


def test_a_hole_near_the_centre_is_covered_and_a_fold_beside_it_would_name_it():
    """Issue 11 found 17 % coverage and a fold blamed on the surface's shape; rings now grow across
    a gentle hole (capped for growth, trimmed away) or close round a steep one with a seam. Where a
    ring still folds beside a hole, the message names the hole (``entry.near_hole``)."""
    surface = holed_plane()
    for holes in ("auto", "open"):
        grid = wg.pbpm(surface, 1.0, holes=holes)
        assert grid.meta["stop"] != "fold" and wg.evaluate(grid, surface).coverage >= 0.99
    hole = entry.near_hole(surface, np.array([[3.0, 4.5, 0.2]]), 2.0)  # a point 0.5 m beyond the rim
    assert hole is not None and abs(hole.width - 4.0) < 0.3 and np.allclose(hole.centre[:2], [3.0, 2.0], atol=0.2)
    assert entry.near_hole(surface, np.array([[-8.0, -8.0, 1.3]]), 2.0) is None


def test_fold_reports_name_nodes_of_the_returned_grid():
    """The Admirant shell's section shrinks: PBPM's rings overlap from ring 9 on (paper 4.2.2). With
    the squares: under the tolerance objective rings 8-10 fold without overlapping nodes, and no
    node would be named."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wg.GrowthWarning)
        grid = wg.pbpm(builders.admirant(), 2.0, on_fold="warn", max_rings=10, objective="squared")
    folds = grid.meta["folds"]
    assert folds and "nodes" not in folds[0]
    assert any(node >= 0 for fold in folds for node in fold["grid_nodes"])
    for fold in folds:
        assert len(fold["coords"]) == len(fold["points"]) == len(fold["grid_nodes"]) == min(fold["overlaps"], 20)
        for coords, point, node in zip(fold["coords"], fold["points"], fold["grid_nodes"]):
            assert np.isfinite(point).all() and len(point) == 3
            assert -1 <= node < len(grid.nodes)  # a node of the returned grid, or -1 (merged away)
            if node >= 0:
                assert grid.lattice[node].tolist() == coords


def test_cbpm_estimates_its_fronts(plane):
    seen = []
    grid = wg.cbpm(plane, 1.0, curves=(line(0), line(90)), progress=seen.append)
    fronts = len(grid.meta["fronts"])
    estimate = seen[0]["estimate"]
    assert fronts <= estimate <= fronts + 3  # it once said ~28 for 18


def test_holes_are_the_inner_loops():
    found = entry.holes(holed_plane())
    assert len(found) == 1
    assert found[0].width == pytest.approx(4.0, abs=0.6)
    np.testing.assert_allclose(found[0].centre[:2], (3.0, 2.0), atol=0.3)


def test_the_ring_cap_is_reported(plane, monkeypatch):
    monkeypatch.setattr(sys.modules["warpgrid.methods.pbpm"], "round_cap", lambda estimate: 2)
    with pytest.warns(wg.GrowthWarning, match="stopped at the cap of 2 rings"):
        grid = wg.pbpm(plane, 1.0)
    assert grid.meta["stop"] == "ring_cap" and len(grid.meta["rings"]) == 2


def test_an_empty_quadrant_is_reported_with_where_and_why(plane):
    b1 = wg.Curve(np.array([[0.0, 0.0, 0.0], [12.0, 0.0, 0.0]]))  # starts at the crossing: no -i half
    b2 = wg.Curve(np.array([[0.0, -12.0, 0.0], [0.0, 12.0, 0.0]]))
    said = r"2 quadrant\(s\) nearly empty .*quadrant \(-i, \+j\) holds 0 nodes: the base curve B1 ends at O on its -i"
    with pytest.warns(wg.GrowthWarning, match=said):
        grid = wg.cbpm(plane, 1.0, curves=(b1, b2), trim=False)
    assert grid.meta["quadrants"]["-i+j"] == grid.meta["quadrants"]["-i-j"] == 0
    assert grid.meta["quadrants"]["+i+j"] > 10


def test_full_quadrants_say_nothing(plane):
    with warnings.catch_warnings():
        warnings.simplefilter("error", wg.GrowthWarning)
        grid = wg.cbpm(plane, 1.0, curves=(line(0), line(90)))
    assert min(grid.meta["quadrants"].values()) > 10
