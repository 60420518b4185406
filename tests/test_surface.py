"""Tests of warpgrid.surface.Surface and the closest-point kernel (Warp CPU device)."""

import math

import numpy as np
import pytest
import trimesh
import warp as wp
from meshes import grid_patch
from warpgrid.kernels.closest import closest_point_kernel

from warpgrid.surface import Surface

# ---------------------------------------------------------------------- references


def brute_closest(points, tri):
    """Closest point on a triangle soup (T, 3, 3) to each point (N, 3), by brute force.

    Projection on each triangle's plane when it falls inside, else the
    nearest point of the three edges.
    """
    p = points[:, None, :]
    a, b, c = (tri[None, :, k] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    proj = p - np.sum((p - a) * n, axis=-1, keepdims=True) * n
    inside = np.all(
        [np.sum(np.cross(q - o, proj - o) * n, axis=-1) >= 0 for o, q in ((a, b), (b, c), (c, a))], axis=0
    )
    cands = [np.where(inside[..., None], proj, np.inf)]
    for o, q in ((a, b), (b, c), (c, a)):
        t = np.clip(np.sum((p - o) * (q - o), axis=-1) / np.sum((q - o) ** 2, axis=-1), 0, 1)
        cands.append(o + t[..., None] * (q - o))
    cands = np.stack(cands, axis=1).reshape(len(points), -1, 3)  # (N, 4 T, 3)
    d = np.linalg.norm(cands - points[:, None], axis=-1)
    d = np.where(np.isnan(d), np.inf, d)
    k = np.argmin(d, axis=1)
    rows = np.arange(len(points))
    return cands[rows, k], d[rows, k]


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


def euler(surface):
    f = surface.faces.astype(np.int64)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    return len(surface.vertices) - len(edges) + len(f)


def perimeter(loop):
    return float(np.linalg.norm(np.roll(loop, -1, axis=0) - loop, axis=1).sum())


def grid_plane(n, size, hole=None):
    """n x n cells on [0, size]^2, optionally without the cells in the index range `hole`."""
    return grid_patch(n, size, hole=hole)


def polygon_area(p):
    x, y = p.T
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def segment_distance(p, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    ap = p[:, None] - a[None]
    t = np.clip(np.sum(ap * (b - a), -1) / np.sum((b - a) ** 2, -1), 0, 1)
    return np.linalg.norm(ap - t[..., None] * (b - a), axis=-1).min(axis=1)


# ---------------------------------------------------------------------- cleaning


def test_cleaning_merges_and_drops():
    # unit square as two triangles; vertex 4 duplicates 2, vertex 5 duplicates 0 to 1e-13,
    # 6 lies on edge 0-1 (zero-area face), 7 is unused; plus a repeated and a duplicate face
    v = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 0], [1e-13, 0, 0], [0.5, 0, 0], [5, 5, 5]], float
    )
    f = np.array([[0, 1, 4], [5, 2, 3], [0, 6, 1], [0, 0, 3], [1, 2, 0]])
    s = Surface(v, f)
    assert len(s.vertices) == 4 and len(s.faces) == 2
    assert s.area == pytest.approx(1.0)
    assert len(s.boundary_loops) == 1 and perimeter(s.boundary_loops[0]) == pytest.approx(4.0)
    assert np.allclose(s.vertex_normals, [0, 0, 1])
    assert s.faces.dtype == np.int32 and s.vertices_local.dtype == np.float32
    assert "vertices=4" in repr(s) and "boundary_loops=1" in repr(s)


def test_empty_mesh_raises():
    with pytest.raises(ValueError, match="no vertices"):
        Surface(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="no faces"):
        Surface.from_trimesh(trimesh.Trimesh(np.eye(3), np.zeros((0, 3), int), process=False))
    with pytest.raises(ValueError, match="no faces left"):
        Surface(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), [[0, 1, 2]])
    with pytest.raises(ValueError, match="face indices"):
        Surface(np.eye(3), [[0, 1, 3]])


def test_winding_made_consistent():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    faces = sphere.faces.copy()
    faces[::3] = faces[::3, ::-1]  # scramble a third of the windings
    s = Surface(sphere.vertices, faces)
    assert np.all(np.sum(s.vertex_normals * s.vertices, axis=1) > 0)  # outwards
    assert s.mesh.is_winding_consistent and s.mesh.volume > 0
    v, f = grid_plane(4, 1.0)
    f[1::2] = f[1::2, ::-1]
    f = f[:, ::-1]  # mostly -z
    assert np.allclose(Surface(v, f).vertex_normals, [0, 0, 1])


# ---------------------------------------------------------------------- loading


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_load_trimesh_formats(tmp_path, suffix):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=3.0)
    sphere.apply_translation([10.0, -4.0, 2.0])
    path = tmp_path / f"ball{suffix}"
    sphere.export(path)
    s = Surface.load(path)
    assert s.name == "ball"
    assert len(s.vertices) == len(sphere.vertices) and len(s.faces) == len(sphere.faces)
    assert s.area == pytest.approx(sphere.area, rel=1e-5)
    assert s.boundary_loops == [] and euler(s) == 2
    assert np.all(np.sum(s.vertex_normals * (s.vertices - [10, -4, 2]), axis=1) > 0)


def test_load_usd_units_up_axis_transform(tmp_path):
    from pxr import Gf, Usd, UsdGeom

    path = tmp_path / "patch.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(100.0, 50.0, 0.0))
    world.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    pts = np.array([[0, 0, 0], [100, 0, 0], [100, 0, 100], [0, 0, 100], [200, 0, 0]], float)  # cm, y up
    mesh = UsdGeom.Mesh.Define(stage, "/World/Patch")
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in pts])
    mesh.CreateFaceVertexCountsAttr([4, 3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 2])
    other = UsdGeom.Mesh.Define(stage, "/World/Other")
    other.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(0, 1, 0)])
    other.CreateFaceVertexCountsAttr([3])
    other.CreateFaceVertexIndicesAttr([0, 1, 2])
    UsdGeom.Xform.Define(stage, "/Empty")
    stage.GetRootLayer().Save()

    s = Surface.load(path)
    cm = pts * 2.0 + [100.0, 50.0, 0.0]
    expected = np.c_[cm[:, 0], -cm[:, 2], cm[:, 1]] * 0.01  # Z-up metres
    got = s.vertices[np.lexsort(s.vertices.T[::-1])]
    assert np.allclose(got, expected[np.lexsort(expected.T[::-1])], atol=1e-9)
    assert len(s.faces) == 3 and s.area == pytest.approx(6.0)
    assert np.allclose(s.vertex_normals, [0, 0, 1])

    assert len(Surface.load(path, prim="/World/Other").faces) == 1
    with pytest.raises(ValueError, match="/Empty"):
        Surface.load(path, prim="/Empty")


def test_load_errors(tmp_path):
    from pxr import Usd, UsdGeom

    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        Surface.load(missing)
    path = tmp_path / "empty.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    stage.GetRootLayer().Save()
    with pytest.raises(ValueError, match="no UsdGeom.Mesh"):
        Surface.load(path)
    broken = tmp_path / "broken.usda"
    broken.write_text("#usda 1.0\ndef Mesh {{{\n")
    with pytest.raises(ValueError, match="cannot open"):
        Surface.load(broken)


def test_load_scene_concatenates(tmp_path):
    scene = trimesh.Scene(
        [trimesh.creation.box(), trimesh.creation.icosphere(1).apply_translation([3, 0, 0])]
    )
    scene.export(tmp_path / "two.glb")
    s = Surface.load(tmp_path / "two.glb")
    assert len(s.faces) == 12 + 80 and s.boundary_loops == []


# ---------------------------------------------------------------------- tessellation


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


# ---------------------------------------------------------------------- boundary


def test_boundary_loops_square_and_hole():
    v, f = grid_plane(6, 3.0)
    s = Surface(v, f)
    assert len(s.boundary_loops) == 1 and perimeter(s.boundary_loops[0]) == pytest.approx(12.0)
    v, f = grid_plane(6, 3.0, hole=(2, 4))
    s = Surface(v, f)
    assert sorted(perimeter(lp) for lp in s.boundary_loops) == pytest.approx([4.0, 12.0])
    assert euler(s) == 0


def test_distance_to_boundary_square():
    v, f = grid_plane(4, 2.0)
    s = Surface(v, f)
    p = np.array([[1, 1, 0], [0.5, 1.0, 0], [1, 1.9, 0], [1, 1, 3], [3, 3, 0], [1, 0, 0]], float)
    assert np.allclose(s.distance_to_boundary(p), [1, 0.5, 0.1, math.sqrt(10), math.sqrt(2), 0])
    assert s.distance_to_boundary([1.0, 1.0, 0.0]) == pytest.approx(1.0)
    closed = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
    assert np.all(np.isinf(closed.distance_to_boundary(p)))


# ---------------------------------------------------------------------- queries


def random_soup(rng, n=30):
    centres = rng.uniform(-1, 1, size=(n, 1, 3))
    return centres + rng.normal(scale=0.3, size=(n, 3, 3))


def test_closest_point_kernel_matches_brute_force():
    rng = np.random.default_rng(2)
    tri = random_soup(rng)
    points = rng.uniform(-1.5, 1.5, size=(50, 3))
    mesh = wp.Mesh(
        points=wp.array(tri.reshape(-1, 3), dtype=wp.vec3, device="cpu"),
        indices=wp.array(np.arange(tri.shape[0] * 3, dtype=np.int32), dtype=wp.int32, device="cpu"),
    )
    closest = wp.empty(len(points), dtype=wp.vec3, device="cpu")
    face = wp.empty(len(points), dtype=wp.int32, device="cpu")
    wp.launch(
        closest_point_kernel,
        dim=len(points),
        inputs=[mesh.id, wp.array(points, dtype=wp.vec3, device="cpu"), 10.0],
        outputs=[closest, face],
        device="cpu",
    )
    ref, ref_d = brute_closest(points, tri)
    got = closest.numpy()
    assert np.all(face.numpy() >= 0)
    assert np.allclose(np.linalg.norm(got - points, axis=1), ref_d, atol=1e-5)
    assert np.allclose(got, ref, atol=1e-4)


def test_closest_point_surface_and_misses():
    rng = np.random.default_rng(3)
    tri = random_soup(rng)
    s = Surface(tri.reshape(-1, 3), np.arange(tri.shape[0] * 3).reshape(-1, 3))
    points = rng.uniform(-1.5, 1.5, size=(50, 3))
    closest, dist, face = s.closest_point(points)
    ref, ref_d = brute_closest(points, s.vertices[s.faces])
    assert np.allclose(dist, ref_d, atol=1e-5) and np.allclose(closest, ref, atol=1e-4)
    on_face = [brute_closest(closest[i : i + 1], s.vertices[s.faces[face[i]]][None])[1][0] for i in range(50)]
    assert max(on_face) < 1e-5
    far = np.array([[100.0, 0, 0], [0.0, 0.0, 0.0]])
    c, d, f = s.closest_point(far, max_dist=1.0)
    assert d[0] == np.inf and f[0] == -1 and np.all(np.isnan(c[0]))
    assert f[1] >= 0 and np.isfinite(d[1])
    c1, d1, f1 = s.closest_point(points[0])
    assert c1.shape == (3,) and d1.shape == () and d1 == pytest.approx(dist[0])
    assert s.wp_mesh() is s.wp_mesh("cpu")
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        s.closest_point(np.zeros((4, 2)))


def test_far_from_origin_keeps_precision():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=5.0)
    offset = np.array([1e5, -2e5, 30.0])
    s = Surface(sphere.vertices + offset, sphere.faces)
    assert np.allclose(s.origin, offset, atol=1e-9)
    assert np.abs(s.vertices_local).max() <= 5.0 + 1e-6
    rng = np.random.default_rng(4)
    points = offset + rng.uniform(-8, 8, size=(40, 3))
    closest, dist, _ = s.closest_point(points)
    ref, ref_d = brute_closest(points, s.vertices[s.faces])
    assert np.abs(closest - ref).max() < 1e-4 and np.abs(dist - ref_d).max() < 1e-4


def test_local_world_round_trip():
    v, f = grid_plane(2, 1.0)
    s = Surface(v + [1e4, 5.0, -3.0], f)
    p = np.random.default_rng(5).normal(size=(10, 3)) * 100
    assert np.allclose(s.to_world(s.to_local(p)), p, rtol=0, atol=1e-9)
    assert np.allclose(s.to_local(s.origin), 0.0)
    assert np.allclose(s.vertices_local + s.origin, s.vertices, atol=1e-3)


def test_frame_at():
    v, f = grid_plane(4, 2.0)
    s = Surface(v, f)
    origin, normal, x_axis, y_axis = s.frame_at([0.7, 1.2, 5.0])
    assert np.allclose(origin, [0.7, 1.2, 0.0], atol=1e-6)
    assert (
        np.allclose(normal, [0, 0, 1]) and np.allclose(x_axis, [1, 0, 0]) and np.allclose(y_axis, [0, 1, 0])
    )
    wall = Surface(v[:, [2, 0, 1]], f)  # the plane x = 0: global X is normal to it
    _, normal, x_axis, y_axis = wall.frame_at([1.0, 1.0, 1.0])
    assert abs(normal[0]) == pytest.approx(1.0) and np.allclose(x_axis, [0, 1, 0])
    assert np.allclose(y_axis, np.cross(normal, x_axis))
    # tilted plane z = x: x_axis along (1, 0, 1) / sqrt 2, normal (-1, 0, 1) / sqrt 2
    tilted = Surface(np.c_[v[:, :2], v[:, 0]], f)
    _, normal, x_axis, _ = tilted.frame_at([1.0, 1.0, 1.0])
    assert np.allclose(normal, [-(0.5**0.5), 0, 0.5**0.5]) and np.allclose(x_axis, [0.5**0.5, 0, 0.5**0.5])


def test_centroid_point_and_curvature():
    v, f = grid_plane(4, 2.0)
    s = Surface(v, f)
    assert np.allclose(s.centroid_point(), [1.0, 1.0, 0.0], atol=1e-6)
    assert np.allclose(s.mean_curvature(np.array([[0.3, 0.4, 1.0], [1.0, 1.0, 0.0]])), 0.0)

    def cylinder(u, v):
        return np.stack([np.cos(u), u * 0 + v, np.sin(u)], axis=-1) * [2.0, 1.0, 2.0]

    c = Surface.parametric(cylinder, (0.3, np.pi - 0.3), (-3, 3), chord_tol=0.002)
    # H = 1 / (2 R) = 0.25, at the boundary and a corner too
    assert c.mean_curvature([[0.0, 0.0, 2.0], [1.9, 0.0, 0.6], [1.91, 3.0, 0.59]]) == pytest.approx(
        0.25, rel=0.02
    )
