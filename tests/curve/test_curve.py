"""The base curve polyline: queries, pulling onto a surface, extending, splitting, dividing (warpgrid.curve.curve)."""

import math

import numpy as np
import pytest
from polylines import circle, polyline_distance
from warpgrid.scenes import builders

from warpgrid.curve import Curve


def test_polyline_attributes_and_duplicates():
    c = Curve.from_polyline([(0, 0, 0), (0, 0, 0), (3, 0, 0), (3, 4, 0), (3, 4, 0)])
    np.testing.assert_array_equal(c.points, [(0, 0, 0), (3, 0, 0), (3, 4, 0)])
    np.testing.assert_allclose(c.arc, [0, 3, 7])
    assert c.length == 7.0
    assert not c.points.flags.writeable
    assert repr(c) == "Curve(points=3, length=7 m)"


@pytest.mark.parametrize(
    "points, match",
    [
        ([(0, 0, 0)], "at least 2 distinct"),
        ([(1, 2, 3), (1, 2, 3)], "at least 2 distinct"),
        ([(0, 0), (1, 1)], r"shape \(K, 3\)"),
        ([(0, 0, 0), (np.nan, 0, 0)], "finite"),
        ("abc", "numeric"),
    ],
)
def test_polyline_validation(points, match):
    with pytest.raises(ValueError, match=match):
        Curve(points)


def test_point_and_tangent_at():
    c = Curve([(0, 0, 0), (2, 0, 0), (2, 2, 0)])
    np.testing.assert_allclose(
        c.point_at([0.0, 1.0, 2.0, 3.0, 4.0]), [(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0), (2, 2, 0)]
    )
    np.testing.assert_allclose(c.tangent_at([0.5, 2.0, 4.0]), [(1, 0, 0), (0, 1, 0), (0, 1, 0)])
    assert c.point_at(1.0).shape == (3,)
    with pytest.raises(ValueError, match=r"in \[0, 4\] m"):
        c.point_at(4.1)


def test_on_surface_pulls_curve_onto_plane():
    surface = builders.plane(size=(20.0, 20.0))
    t = np.linspace(0, 1, 7)
    above = Curve(np.c_[-8 + 16 * t, 5 * np.sin(3 * t), np.ones_like(t)])
    c = above.on_surface(surface, spacing=0.05)
    assert np.abs(c.points[:, 2]).max() < 1e-6
    assert np.diff(c.arc).max() <= 1.25 * 0.05 + 1e-6  # samples within spacing / 4 of a vertex are dropped
    assert polyline_distance(c.points + [0, 0, 1], above.points).max() < 1e-5
    assert c.length == pytest.approx(above.length, rel=1e-9, abs=1e-5)


@pytest.mark.parametrize("heading", [0.0, 60.0])
def test_on_surface_cuts_where_the_curve_leaves_the_surface(heading):
    surface = builders.plane(size=(20.0, 20.0))
    d = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0])
    line = Curve(np.stack([(0, 1, 1) - 30 * d, (0, 1, 1) + 30 * d]))
    c = line.on_surface(surface)
    assert surface.distance_to_boundary(c.points[[0, -1]]).max() < 2e-6 * surface.diagonal
    inside = 20.0 if heading == 0 else 20.0 / math.sin(math.radians(heading))
    assert c.length == pytest.approx(inside, abs=1e-4)  # straight: not slid along the boundary
    np.testing.assert_allclose((c.points[-1] - c.points[0]) / c.length, d, atol=1e-5)


def test_on_surface_keeps_a_boundary_curve():
    surface = builders.plane(size=(20.0, 20.0))
    edge = Curve([(-10, -10, 0), (10, -10, 0), (10, 10, 0)])
    c = edge.on_surface(surface)
    assert c.length == pytest.approx(40.0, abs=1e-4)


def test_extended_adds_length_along_tangents():
    c = Curve([(0, 0, 0), (1, 0, 0), (1, 1, 1)])
    e = c.extended(2.5)
    assert e.length == pytest.approx(c.length + 5.0, rel=1e-14)
    np.testing.assert_allclose(e.points[0], (-2.5, 0, 0))
    np.testing.assert_allclose(e.points[-1], np.array([1, 1, 1]) + 2.5 * np.array([0, 1, 1]) / math.sqrt(2))
    np.testing.assert_allclose(e.points[1:-1], c.points)
    with pytest.raises(ValueError, match="by must be >= 0"):
        c.extended(-1.0)


def test_split_at_halves_start_at_split_point():
    c = Curve([(0, 0, 0), (2, 0, 0), (2, 2, 0), (4, 2, 0)])
    first, second = c.split_at(3.0)
    np.testing.assert_allclose(first.points, [(2, 1, 0), (2, 0, 0), (0, 0, 0)])
    np.testing.assert_allclose(second.points, [(2, 1, 0), (2, 2, 0), (4, 2, 0)])
    assert first.length + second.length == pytest.approx(c.length)
    first, second = c.split_at(2.0)  # at a vertex
    np.testing.assert_allclose(first.points, [(2, 0, 0), (0, 0, 0)])
    np.testing.assert_allclose(second.points, [(2, 0, 0), (2, 2, 0), (4, 2, 0)])
    none, whole = c.split_at(0.0)
    assert none is None
    np.testing.assert_allclose(whole.points, c.points)
    whole, none = c.split_at(c.length)
    assert none is None
    np.testing.assert_allclose(whole.points, c.points[::-1])


def test_divide_straight_line_exact_multiples():
    c = Curve([(0, 0, 0), (1.3, 0, 0), (2.0, 0, 0), (10.0, 0, 0)])
    pts = c.divide(2.5)
    np.testing.assert_allclose(pts, [(0, 0, 0), (2.5, 0, 0), (5, 0, 0), (7.5, 0, 0), (10, 0, 0)], atol=1e-14)
    assert len(c.divide(3.0)) == 4  # 0, 3, 6, 9: the partial step to 10 is not added


def test_divide_circle_equal_chords_on_polyline():
    c = circle(997, radius=5.0)
    pts = c.divide(0.7)
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.abs(chords - 0.7).max() < 1e-9
    assert polyline_distance(pts, c.points).max() < 1e-12
    assert len(pts) - 1 == int(2 * math.pi * 5 / (2 * 5 * math.asin(0.07)))  # chord 0.7 subtends 2 asin(0.07)


def test_divide_callable_arithmetic_chords():
    c = circle(2000, radius=10.0)
    chord = lambda i: 0.5 * (1 + 0.1 * (i - 1))  # noqa: E731
    pts = c.divide(chord)
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(chords, [chord(i) for i in range(1, len(pts))], atol=1e-9)
    assert len(pts) > 10
    with pytest.raises(ValueError, match=r"chord\(1\) must be > 0"):
        c.divide(lambda i: -1.0)
    with pytest.raises(ValueError, match="chord must be > 0"):
        c.divide(0.0)


def test_a_curve_pulled_onto_a_surface_is_kept_for_the_next_run():
    """A second pull of the same curve onto the same surface returns the first result; another
    surface (of the same mesh) pulls afresh, to equal points; the oldest of more than
    PULLED_KEPT curves goes."""
    from warpgrid.curve.curve import PULLED_KEPT

    roof = builders.roof()
    line = Curve(np.array([[-30.0, 0.5, 10.0], [30.0, 0.5, 10.0]]))
    pulled = line.on_surface(roof)
    assert line.on_surface(roof) is pulled
    assert Curve(line.points.copy()).on_surface(roof) is pulled  # the same points, another object
    fresh = line.on_surface(builders.roof())
    assert fresh is not pulled
    np.testing.assert_array_equal(fresh.points, pulled.points)
    assert line.on_surface(roof, spacing=0.5) is not pulled
    for k in range(PULLED_KEPT):
        Curve(line.points + [0.0, 0.01 * (k + 1), 0.0]).on_surface(roof)
    assert line.on_surface(roof) is not pulled


@pytest.mark.parametrize("heading", [0.0, 37.0, 60.0])
def test_boundary_exits_are_the_one_at_a_time_bisection(heading):
    """_boundary_exits pulls several bisection levels per query: the same exits, bit for bit, as
    halving the brackets one query at a time (written plainly here), on a hemisphere's rim."""
    from warpgrid.curve.curve import _EXIT_BISECTIONS, _pull

    surface = builders.sphere_cap(radius=10.0, footprint_radius=6.0, chord_tol=0.01)
    d = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0])
    line = Curve(np.stack([(0.3, 0.2, 2.0) - 9 * d, (0.3, 0.2, 2.0) + 9 * d]))
    s = np.linspace(0.0, line.length, 200)
    interior = _pull(surface, line.point_at(s))[1]
    start, stop = np.flatnonzero(interior)[[0, -1]]
    outside, inside = s[[start - 1, stop + 1]], s[[start, stop]]
    got = line._boundary_exits(surface, outside.copy(), inside.copy())
    for _ in range(_EXIT_BISECTIONS):
        mid = 0.5 * (outside + inside)
        inner = _pull(surface, line.point_at(mid))[1]
        inside, outside = np.where(inner, mid, inside), np.where(inner, outside, mid)
    np.testing.assert_array_equal(got, _pull(surface, line.point_at(outside))[0])
    assert surface.distance_to_boundary(got).max() < 1e-5 * surface.diagonal
