"""Tests of warpgrid.curve: base curves for CBPM (Warp CPU device for the surface queries)."""

import math

import numpy as np
import pytest
import trimesh
from pxr import Gf, Usd, UsdGeom
from warpgrid.scenes import builders

from warpgrid.curve import Curve, crossing
from warpgrid.surface import Surface

# ---------------------------------------------------------------------- references


def cox_de_boor(i, p, knots, t, last_span):
    """B-spline basis N_{i,p}(t) by the Cox-de Boor recursion (0/0 = 0); the domain end
    t = knots[last_span + 1] counts as inside the last non-empty span."""
    if p == 0:
        inside = knots[i] <= t < knots[i + 1]
        return 1.0 if inside or (i == last_span and t == knots[i + 1]) else 0.0
    left = right = 0.0
    if knots[i + p] > knots[i]:
        left = (t - knots[i]) / (knots[i + p] - knots[i]) * cox_de_boor(i, p - 1, knots, t, last_span)
    if knots[i + p + 1] > knots[i + 1]:
        right = (
            (knots[i + p + 1] - t)
            / (knots[i + p + 1] - knots[i + 1])
            * cox_de_boor(i + 1, p - 1, knots, t, last_span)
        )
    return left + right


def nurbs_reference(ctrl, p, knots, weights, t):
    n = len(ctrl)
    last = max(k for k in range(p, n) if knots[k] < knots[k + 1])
    basis = np.array([[cox_de_boor(i, p, knots, x, last) for i in range(n)] for x in t]) * weights
    return basis @ ctrl / basis.sum(axis=1, keepdims=True)


def polyline_distance(points, polyline):
    """Distance of each point (N, 3) to a polyline (K, 3)."""
    a, b = polyline[None, :-1], polyline[None, 1:]
    p = points[:, None]
    t = np.clip(np.sum((p - a) * (b - a), -1) / np.sum((b - a) ** 2, -1), 0, 1)
    return np.linalg.norm(p - a - t[..., None] * (b - a), axis=-1).min(axis=1)


def circle(n=1000, radius=1.0):
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return Curve(np.c_[radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)])


# ---------------------------------------------------------------------- polyline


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


# ---------------------------------------------------------------------- NURBS


def test_nurbs_degree_one_is_control_polygon():
    ctrl = np.array([(0, 0, 0), (2, 0, 0), (2, 3, 1), (-1, 3, 1)], dtype=float)
    c = Curve.from_nurbs(ctrl, 1, knots=[0, 0, 0.2, 0.7, 1, 1], weights=[1, 3, 0.5, 2])
    assert polyline_distance(c.points, ctrl).max() < 1e-12
    assert polyline_distance(ctrl, c.points).max() < 1e-12  # the corners are samples
    assert c.length == pytest.approx(np.linalg.norm(np.diff(ctrl, axis=0), axis=1).sum(), rel=1e-12)


def test_nurbs_quarter_circle_is_exact():
    ctrl = [(1, 0, 0), (1, 1, 0), (0, 1, 0)]
    c = Curve.from_nurbs(ctrl, 2, weights=[1, math.sqrt(2) / 2, 1])
    assert len(c.points) >= 200
    assert np.abs(np.linalg.norm(c.points, axis=1) - 1).max() < 1e-12
    np.testing.assert_allclose(c.points[[0, -1]], [(1, 0, 0), (0, 1, 0)], atol=1e-15)
    assert c.length == pytest.approx(math.pi / 2, rel=1e-5)  # chord error of the adaptive sampling


def test_nurbs_clamped_cubic_interpolates_ends():
    rng = np.random.default_rng(3)
    ctrl = rng.normal(size=(7, 3))
    c = Curve.from_nurbs(ctrl, 3, knots=[0, 0, 0, 0, 0.1, 0.5, 0.6, 2, 2, 2, 2])
    np.testing.assert_allclose(c.points[[0, -1]], ctrl[[0, -1]], atol=1e-14)


@pytest.mark.parametrize("seed", range(6))
def test_nurbs_de_boor_matches_cox_de_boor(seed):
    rng = np.random.default_rng(seed)
    p = int(rng.integers(1, 5))
    n = p + int(rng.integers(1, 6))
    ctrl = rng.normal(size=(n, 3))
    weights = rng.uniform(0.2, 3.0, n)
    knots = np.sort(rng.uniform(-1, 2, n + p + 1))
    if seed % 2:  # clamped, with a double interior knot where the degree allows it
        knots[: p + 1], knots[n:] = knots[p], knots[n]
        if p >= 2 and n > p + 2:
            knots[p + 1] = knots[p + 2]
    samples = 37
    c = Curve.from_nurbs(ctrl, p, knots, weights, samples=samples)
    lo, hi = knots[p], knots[n]
    t = np.union1d(np.linspace(lo, hi, samples), knots[(knots > lo) & (knots < hi)])
    np.testing.assert_allclose(c.points, nurbs_reference(ctrl, p, knots, weights, t), atol=1e-10)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(degree=0), "degree must be an integer >= 1"),
        (dict(degree=2.5), "degree must be an integer >= 1"),
        (dict(degree=4), "more than 4 control points"),
        (dict(degree=2, knots=[0, 0, 0, 1, 1]), "n \\+ degree \\+ 1 = 7"),
        (dict(degree=2, knots=[0, 0, 0, 1, 0.5, 1, 1]), "non-decreasing"),
        (dict(degree=2, knots=[0, 0, 0, 0, 0, 0, 0]), "domain .* is empty"),
        (dict(degree=1, knots=[0, 0, 0.5, 0.5, 1, 1]), "repeats 2 times"),
        (dict(degree=2, weights=[1, 1, 0, 1]), "positive"),
        (dict(degree=2, weights=[1, 1, 1]), "positive"),
        (dict(degree=2, samples=1), "samples must be an integer >= 2"),
    ],
)
def test_nurbs_validation(kwargs, match):
    ctrl = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    with pytest.raises(ValueError, match=match):
        Curve.from_nurbs(ctrl, **kwargs)


# ---------------------------------------------------------------------- USD


def _stage(path, meters_per_unit=0.01):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    xform = UsdGeom.Xform.Define(stage, "/World")
    xform.AddTranslateOp().Set(Gf.Vec3d(100.0, 200.0, 0.0))
    xform.AddRotateZOp().Set(90.0)
    return stage


def _to_world(local):
    """The transform of _stage: rotate 90 deg about z, translate, centimetres to metres."""
    local = np.asarray(local, dtype=float)
    return 0.01 * (np.c_[-local[:, 1], local[:, 0], local[:, 2]] + [100.0, 200.0, 0.0])


def test_from_usd_nurbs_quarter_circle(tmp_path):
    path = tmp_path / "nurbs.usda"
    stage = _stage(path)
    UsdGeom.Mesh.Define(stage, "/World/Other")
    curves = UsdGeom.NurbsCurves.Define(stage, "/World/Arc")
    ctrl = [(100, 0, 0), (100, 100, 0), (0, 100, 0)]
    curves.CreatePointsAttr([Gf.Vec3f(*p) for p in ctrl])
    curves.CreateCurveVertexCountsAttr([3])
    curves.CreateOrderAttr([3])
    curves.CreateKnotsAttr([0, 0, 0, 1, 1, 1])
    curves.CreatePointWeightsAttr([1.0, math.sqrt(2) / 2, 1.0])
    stage.Save()
    c = Curve.from_usd(path)
    centre = _to_world([(0, 0, 0)])[0]
    assert np.abs(np.linalg.norm(c.points - centre, axis=1) - 1.0).max() < 1e-6  # float32 points
    np.testing.assert_allclose(c.points[[0, -1]], _to_world([ctrl[0], ctrl[-1]]), atol=1e-9)


def test_from_usd_basis_curves(tmp_path):
    path = tmp_path / "basis.usda"
    stage = _stage(path)
    linear = UsdGeom.BasisCurves.Define(stage, "/World/Linear")
    pts = [(0, 0, 0), (100, 0, 0), (100, 50, 20)]
    linear.CreatePointsAttr(pts)
    linear.CreateCurveVertexCountsAttr([3])
    linear.CreateTypeAttr(UsdGeom.Tokens.linear)
    bezier = UsdGeom.BasisCurves.Define(stage, "/World/Bezier")
    bez = np.array(
        [(0, 0, 0), (0, 100, 0), (100, 100, 0), (100, 0, 0), (100, -100, 0), (200, -100, 0), (200, 0, 0)]
    )
    bezier.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in bez])
    bezier.CreateCurveVertexCountsAttr([7])
    bezier.CreateTypeAttr(UsdGeom.Tokens.cubic)
    bezier.CreateBasisAttr(UsdGeom.Tokens.bezier)
    pinned = UsdGeom.BasisCurves.Define(stage, "/World/Pinned")
    pinned.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in bez[:5]])
    pinned.CreateCurveVertexCountsAttr([5])
    pinned.CreateTypeAttr(UsdGeom.Tokens.cubic)
    pinned.CreateBasisAttr(UsdGeom.Tokens.bspline)
    pinned.CreateWrapAttr(UsdGeom.Tokens.pinned)
    stage.Save()

    c = Curve.from_usd(path)  # the first curve prim: /World/Linear
    np.testing.assert_allclose(c.points, _to_world(pts), atol=1e-12)
    c = Curve.from_usd(path, prim="/World/Bezier")
    np.testing.assert_allclose(c.points[[0, -1]], _to_world(bez[[0, -1]]), atol=1e-12)
    mids = _to_world(
        [(bez[0] + 3 * bez[1] + 3 * bez[2] + bez[3]) / 8, (bez[3] + 3 * bez[4] + 3 * bez[5] + bez[6]) / 8]
    )
    assert np.abs(np.linalg.norm(c.points[:, None] - mids[None], axis=2).min(axis=0)).max() < 1e-12
    c = Curve.from_usd(path, prim="/World/Pinned")
    np.testing.assert_allclose(c.points[[0, -1]], _to_world(bez[[0, 4]]), atol=1e-12)


def test_from_usd_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        Curve.from_usd(tmp_path / "missing.usda")
    path = tmp_path / "empty.usda"
    stage = _stage(path)
    UsdGeom.Mesh.Define(stage, "/World/Mesh")
    stage.Save()
    with pytest.raises(ValueError, match="holds no UsdGeom.NurbsCurves or BasisCurves prim"):
        Curve.from_usd(path)
    with pytest.raises(ValueError, match="no UsdGeom.NurbsCurves or BasisCurves prim at /World/Mesh"):
        Curve.from_usd(path, prim="/World/Mesh")


# ---------------------------------------------------------------------- surface, extension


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


# ---------------------------------------------------------------------- crossing, split


def test_crossing_of_perpendicular_lines():
    c1 = Curve(np.c_[np.linspace(-3, 5, 9), np.zeros(9), np.zeros(9)])
    c2 = Curve([(1.25, -2, 0), (1.25, 4, 0)])
    point, s1, s2 = crossing(c1, c2, tolerance=1e-9)
    np.testing.assert_allclose(point, (1.25, 0, 0), atol=1e-15)
    assert (s1, s2) == pytest.approx((4.25, 2.0), abs=1e-14)


def test_crossing_without_intersection_raises_with_distance():
    c1 = Curve([(-1, 0, 0), (1, 0, 0)])
    c2 = Curve([(0, -1, 1.5), (0, 1, 1.5)])
    with pytest.raises(ValueError, match=r"do not cross: closest approach 1.5 m > tolerance 0.1 m"):
        crossing(c1, c2, tolerance=0.1)


def test_crossing_chooses_middle_or_near():
    x = np.linspace(0, 4 * math.pi, 4001)
    wave = Curve(np.c_[x, np.sin(x), np.zeros_like(x)])  # crosses the axis at 0, pi, ..., 4 pi
    axis = Curve([(-1, 0, 0), (14, 0, 0)])
    point, s1, _ = crossing(wave, axis, tolerance=1e-6)
    np.testing.assert_allclose(point, (2 * math.pi, 0, 0), atol=1e-6)
    assert s1 == pytest.approx(0.5 * wave.length, rel=1e-6)
    point, _, s2 = crossing(wave, axis, tolerance=1e-6, near=(3.0, 0.5, 0))
    np.testing.assert_allclose(point, (math.pi, 0, 0), atol=1e-6)
    assert s2 == pytest.approx(math.pi + 1, abs=1e-6)


def test_crossing_long_curves_is_fast():
    t = np.linspace(0, 1, 5000)
    c1 = Curve(np.c_[40 * t - 20, 3 * np.sin(5 * t), np.zeros_like(t)])
    c2 = Curve(np.c_[2 * np.cos(4 * t), 30 * t - 15, 0.1 * t])
    point, s1, s2 = crossing(c1, c2, tolerance=0.5)
    np.testing.assert_allclose(c1.point_at(s1), c2.point_at(s2), atol=0.5)
    assert np.linalg.norm(c1.point_at(s1) - c2.point_at(s2)) < 0.1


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


# ---------------------------------------------------------------------- divide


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


# ---------------------------------------------------------------------- plane sections


@pytest.mark.parametrize("angle", [60.0, 90.0])
def test_plane_sections_on_plane(angle):
    surface = builders.plane(size=(40.0, 30.0))
    point = np.array([2.0, 1.0, 0.0])
    c1, c2 = Curve.plane_sections(surface, point, angle=angle)
    a = math.radians(angle)
    for c, heading, length in (
        (c1, (1, 0, 0), 40.0),
        (c2, (math.cos(a), math.sin(a), 0), 30.0 / math.sin(a)),
    ):
        assert c.length == pytest.approx(length, rel=1e-12)
        direction = (c.points[-1] - c.points[0]) / c.length  # straight, and oriented along the heading
        np.testing.assert_allclose(direction, heading, atol=1e-12)
        assert polyline_distance(point[None], c.points)[0] < 1e-12
    got, _, _ = crossing(c1, c2, tolerance=1e-9)
    np.testing.assert_allclose(got, point, atol=1e-12)


def test_plane_sections_on_roof():
    surface = builders.roof()
    point = surface.closest_point(np.array([3.0, 2.0, 10.0]))[0]
    c1, c2 = Curve.plane_sections(surface, point, angle=60.0, direction=20.0)
    for c, heading in ((c1, 20.0), (c2, 80.0)):
        assert surface.closest_point(c.points)[1].max() < 1e-5  # float32 closest-point queries
        assert surface.distance_to_boundary(c.points[[0, -1]]).max() < 1e-9
        h = math.radians(heading)
        k = np.argmin(np.linalg.norm(c.points - point, axis=1))
        assert c.tangent_at(c.arc[k]) @ (math.cos(h), math.sin(h), 0) > 0.5  # oriented along the heading
        normal = (-math.sin(h), math.cos(h), 0)
        assert np.abs((c.points - point) @ normal).max() < 1e-9  # in the vertical plane
    got, _, _ = crossing(c1, c2, tolerance=1e-6)
    np.testing.assert_allclose(got, point, atol=1e-6)


def test_plane_sections_closed_loop_cut_farthest():
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=5.0))
    assert not sphere.boundary_loops
    point = sphere.closest_point(np.array([0.3, 0.2, 10.0]))[0]
    c1, _ = Curve.plane_sections(sphere, point)
    np.testing.assert_array_equal(c1.points[0], c1.points[-1])  # closed, cut at its farthest vertex
    gap = np.linalg.norm(c1.points - point, axis=1)
    assert gap[0] == gap.max()
    assert c1.length == pytest.approx(2 * math.pi * 5, rel=1e-2)
    k = np.argmin(gap)
    assert c1.tangent_at(c1.arc[k])[0] > 0.9  # runs along +x at the point


def test_plane_sections_errors():
    surface = builders.plane(size=(10.0, 10.0))
    for angle in (0.0, 180.0, -30.0):
        with pytest.raises(ValueError, match=r"angle must lie in \(0, 180\)"):
            Curve.plane_sections(surface, (0, 0, 0), angle=angle)
    with pytest.raises(ValueError, match="misses the surface"):
        Curve.plane_sections(surface, (0, 50, 0))
