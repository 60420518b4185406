"""Height fields, footprints and parametric patches to a chord tolerance (warpgrid.surface.tessellate,
.footprint)."""

import math

import numpy as np
import pytest
from meshes import euler, perimeter

from warpgrid.surface import Surface


def mesh_height(surface, xy):
    """z of the (graph-like) surface above each xy point, by brute-force barycentric lookup."""
    tri = surface.vertices[surface.faces]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    dx, dy = xy[:, None, 0] - a[None, :, 0], xy[:, None, 1] - a[None, :, 1]
    u = (dx * (c[:, 1] - a[:, 1]) - dy * (c[:, 0] - a[:, 0])) / det
    v = (dy * (b[:, 0] - a[:, 0]) - dx * (b[:, 1] - a[:, 1])) / det
    w = 1 - u - v
    inside = (u >= -1e-12) & (v >= -1e-12) & (w >= -1e-12)
    assert inside.any(axis=1).all()
    k = np.argmax(inside, axis=1)
    rows = np.arange(len(xy))
    return w[rows, k] * a[k, 2] + u[rows, k] * b[k, 2] + v[rows, k] * c[k, 2]


def polygon_area(p):
    x, y = p.T
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def segment_distance(p, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    ap = p[:, None] - a[None]
    t = np.clip(np.sum(ap * (b - a), -1) / np.sum((b - a) ** 2, -1), 0, 1)
    return np.linalg.norm(ap - t[..., None] * (b - a), axis=-1).min(axis=1)


def test_height_field_chord_error():
    def f(x, y):
        return 0.3 * np.sin(x) * np.cos(0.7 * y) + 0.05 * x * y

    tol = 0.004
    s = Surface.height_field(f, (-3.0, 3.0), (-2.0, 2.0), chord_tol=tol)
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    assert perimeter(s.boundary_loops[0][:, :2]) == pytest.approx(20.0)
    xy = np.random.default_rng(0).uniform([-3, -2], [3, 2], size=(300, 2))
    err = np.abs(mesh_height(s, xy) - f(xy[:, 0], xy[:, 1]))
    assert err.max() <= tol
    assert err.max() > 0.1 * tol  # not absurdly over-refined


def test_height_field_footprint_follows_polygon():
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ellipse = np.c_[10 * np.cos(th), 6 * np.sin(th)]

    def dome(x, y):  # finite only inside the 10.5 x 6.5 ellipse: evaluated inside the footprint only
        return 3.0 * np.sqrt(1 - (x / 10.5) ** 2 - (y / 6.5) ** 2)

    tol = 0.01
    s = Surface.height_field(dome, (-10, 10), (-6, 6), footprint=ellipse, chord_tol=tol)
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    loop = s.boundary_loops[0]
    assert segment_distance(loop[:, :2], ellipse).max() < 1e-9  # on the polygon, not jagged
    assert (
        np.linalg.norm(loop[None, :, :2] - ellipse[:, None], axis=-1).min(axis=1).max() < 1e-9
    )  # corners kept
    assert np.allclose(loop[:, 2], dome(loop[:, 0], loop[:, 1]))
    rng = np.random.default_rng(1)
    xy = rng.uniform([-7, -4], [7, 4], size=(200, 2))
    xy = xy[(xy[:, 0] / 10) ** 2 + (xy[:, 1] / 6) ** 2 < 0.9]
    assert np.abs(mesh_height(s, xy) - dome(xy[:, 0], xy[:, 1])).max() <= tol


@pytest.mark.parametrize(
    "footprint",
    [
        np.array([[0, 0], [8, 0], [8, 3], [3, 3], [3, 8], [0, 8]], float),  # L
        np.array(
            [[0, 0], [9, 0], [9, 9], [8, 9], [8, 1], [5.1, 1], [5.1, 9], [4.9, 9], [4.9, 1], [0, 1]], float
        ),
    ],
    ids=["L", "comb"],
)
def test_height_field_nonconvex_footprint(footprint):
    s = Surface.height_field(lambda x, y: 0.5 * x - 0.25 * y, (0, 9), (0, 9), footprint=footprint[::-1])
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    scale = math.sqrt(1 + 0.5**2 + 0.25**2)
    assert s.area == pytest.approx(polygon_area(footprint) * scale, rel=1e-9)
    assert segment_distance(s.boundary_loops[0][:, :2], footprint).max() < 1e-9


def test_height_field_rejects_bad_input():
    with pytest.raises(ValueError, match="chord_tol must be > 0"):
        Surface.height_field(lambda x, y: x, (0, 1), (0, 1), chord_tol=0)
    with pytest.raises(ValueError, match="x_range"):
        Surface.height_field(lambda x, y: x, (1, 0), (0, 1))
    with pytest.raises(ValueError, match="inside x_range"):
        Surface.height_field(lambda x, y: x, (0, 1), (0, 1), footprint=[[0, 0], [2, 0], [0, 1]])
    with pytest.raises(ValueError, match="simple polygon"):
        Surface.height_field(lambda x, y: x, (0, 1), (0, 1), footprint=[[0, 0], [1, 1], [1, 0], [0, 0.5]])
    with pytest.raises(TypeError, match="callable"):
        Surface.height_field(1.0, (0, 1), (0, 1))
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        Surface.parametric(lambda u, v: np.stack([u, v], axis=-1), (0, 1), (0, 1))
    with pytest.raises(ValueError, match="non-finite"), np.errstate(divide="ignore"):
        Surface.height_field(lambda x, y: np.log(x), (0, 1), (0, 1))


def test_resolution_cap():
    with pytest.raises(ValueError, match="max_triangles"):
        Surface.height_field(lambda x, y: np.sin(9 * x), (0, 10), (0, 1), chord_tol=1e-5, max_triangles=5000)


def test_parametric_pole_and_seam_make_a_disc():
    def fn(u, v):
        return np.stack([u * np.cos(v), u * np.sin(v), 1 - u**2], axis=-1)

    s = Surface.parametric(fn, (0, 1), (0, 2 * np.pi), chord_tol=0.002)
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    assert s.mesh.is_winding_consistent
    assert perimeter(s.boundary_loops[0]) == pytest.approx(2 * np.pi, rel=1e-3)
    assert np.allclose(s.boundary_loops[0][:, 2], 0.0, atol=1e-12)
    # every edge used by two faces, except the boundary loop's
    f = s.faces.astype(np.int64)
    _, count = np.unique(
        np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
        axis=0,
        return_counts=True,
    )
    assert set(count) == {1, 2} and np.sum(count == 1) == len(s.boundary_loops[0])


def test_parametric_sphere_is_closed():
    def fn(u, v):
        return 2.0 * np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], axis=-1)

    s = Surface.parametric(fn, (0, np.pi), (0, 2 * np.pi), chord_tol=0.01)
    assert s.boundary_loops == [] and euler(s) == 2 and s.mesh.is_watertight
    assert np.all(np.sum(s.vertex_normals * s.vertices, axis=1) > 0)
    assert s.mean_curvature(np.array([[0, 0, 3.0], [2.5, 0, 0]])) == pytest.approx(0.5, rel=0.02)
