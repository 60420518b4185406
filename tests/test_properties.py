"""Property tests (hypothesis) on random smooth height fields, rod lengths, base curves and scene
files: every run ends in a grid or a GridError, in bounded time; every node of a grid lies on the
surface and every face is valid. Small on purpose (few examples, surfaces of ~10 m, R >= 1 m),
so the whole file runs in about a minute; ``derandomize`` keeps CI runs the same."""

import math
import time
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="property tests need hypothesis: pip install warpgrid[test]")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import warpgrid as wg  # noqa: E402
from warpgrid.scene import Scene  # noqa: E402

PROPERTY = settings(max_examples=15, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
BOUND = 30.0  # seconds a run may take


@st.composite
def height_fields(draw):
    """A smooth height field over a rectangle of 6-14 m: a tilt and two cosine bumps."""
    width, depth = draw(st.floats(6.0, 14.0)), draw(st.floats(6.0, 14.0))
    tilt = draw(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
    bumps = draw(st.lists(st.tuples(st.floats(0.0, 1.5), st.floats(0.1, 0.6), st.floats(0.1, 0.6),
                                    st.floats(0.0, 2 * math.pi)), min_size=0, max_size=2))

    def f(x, y):
        z = tilt[0] * x + tilt[1] * y
        for amplitude, kx, ky, phase in bumps:
            z = z + amplitude * np.cos(kx * x + ky * y + phase)
        return z

    return wg.Surface.height_field(f, (-width / 2, width / 2), (-depth / 2, depth / 2), chord_tol=0.05)


def check_grid(grid, surface):
    """Every node on the surface (within 1 cm), every face of distinct nodes in range, not degenerate."""
    if len(grid.nodes):
        _, distance, _ = surface.closest_point(grid.nodes)
        assert distance.max() <= 0.01
    for face in grid.polygons():  # quads or triangles, boundary panels (polygons), seam triangles
        face = np.asarray(face)
        assert face.min() >= 0 and face.max() < len(grid.nodes) and len(set(face.tolist())) == len(face)
        p = grid.nodes[face]
        area = 0.5 * np.linalg.norm(np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0))  # the polygon's vector area
        assert area > 1e-9
    assert np.all(np.isfinite(grid.nodes))


def ends_well(run):
    """Run ``run()``: a Grid, or a GridError (None), within BOUND seconds; any other exception fails."""
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # growth and trimming notes: a grid all the same
        try:
            grid = run()
        except wg.GridError:
            grid = None
    assert time.perf_counter() - start < BOUND
    return grid


@PROPERTY
@given(surface=height_fields(), R=st.floats(0.8, 6.0), alpha=st.floats(-360.0, 360.0), seed=st.integers(0, 99))
def test_pbpm_on_random_height_fields(surface, R, alpha, seed):
    grid = ends_well(lambda: wg.pbpm(surface, R, alpha=alpha, seed=seed))
    if grid is not None:
        check_grid(grid, surface)


@PROPERTY
@given(surface=height_fields(), R=st.floats(0.8, 6.0),
       angle=st.one_of(st.sampled_from([30.0, 45.0, 60.0, 90.0, 120.0]), st.floats(1.0, 179.0)),
       direction=st.floats(-180.0, 180.0), triangulate=st.booleans())
def test_cbpm_on_random_plane_sections(surface, R, angle, direction, triangulate):
    def run():
        curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=angle, direction=direction)
        return wg.cbpm(surface, R, curves=curves, triangulate=triangulate)

    grid = ends_well(run)
    if grid is not None:
        check_grid(grid, surface)
    if 20.0 <= angle <= 160.0 and R <= 2.0:
        assert grid is not None and len(grid.faces) > 0  # a fair pair of curves grows a grid


@PROPERTY
@given(surface=height_fields(), R=st.floats(1.0, 4.0), lift=st.floats(-1.0, 6.0),
       offsets=st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4), reach=st.floats(2.0, 14.0))
def test_cbpm_on_random_polyline_base_curves(surface, R, lift, offsets, reach):
    """Straight base curves across the surface, above or below it (lifted from its top), slanted,
    long or short."""
    z = float(surface.bounds[1, 2]) + lift
    b1 = np.array([[-reach, offsets[0], z], [reach, offsets[1], z]])
    b2 = np.array([[offsets[2], -reach, z], [offsets[3], reach, z]])
    grid = ends_well(lambda: wg.cbpm(surface, R, curves=(b1, b2)))
    if grid is not None:
        check_grid(grid, surface)


values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10 ** 9), st.text(max_size=4),
                   st.booleans(), st.lists(st.integers(-3, 3), max_size=3), st.none())


@settings(PROPERTY, max_examples=30)
@given(method=st.sampled_from(["pbpm", "cbpm"]), field=st.sampled_from(["R", "alpha", "seed", "max_rings", "trim",
                                                                         "merge", "extension", "max_nodes", "center",
                                                                         "triangulate", "max_fronts", "fold_angle"]),
       value=values, radius=st.one_of(st.none(), st.floats(5.0, 60.0), values))
def test_random_scene_fields_end_in_a_grid_or_a_scene_error(method, field, value, radius):
    data = {"scene": {"name": "prop"},
            "surface": {"builder": "sphere_cap", "params": {"radius": 30.0, "footprint_radius": 5.0}},
            method: {"R": 2.5} if method == "pbpm" else {"R": 2.5, "curves": {"kind": "plane_sections"}}}
    if value is not None:
        data[method][field] = value
    if radius is not None:
        data["surface"]["params"]["radius"] = radius

    def run():
        scene = Scene.from_dict(data)
        return scene.run()[0]

    grid = ends_well(run)
    if grid is not None:
        check_grid(grid, Scene.from_dict(data).build_surface())
