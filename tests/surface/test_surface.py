"""The Surface model's queries and the closest-point kernel (warpgrid.surface.surface)."""

import math

import numpy as np
import pytest
import trimesh
import warp as wp
from meshes import grid_patch
from warpgrid.kernels.closest import closest_point_kernel

from warpgrid.boundary.classify import boundary_loops
from warpgrid.surface import Surface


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
    v, f = grid_patch(2, 1.0)
    s = Surface(v + [1e4, 5.0, -3.0], f)
    p = np.random.default_rng(5).normal(size=(10, 3)) * 100
    assert np.allclose(s.to_world(s.to_local(p)), p, rtol=0, atol=1e-9)
    assert np.allclose(s.to_local(s.origin), 0.0)
    assert np.allclose(s.vertices_local + s.origin, s.vertices, atol=1e-3)


def test_distance_to_boundary_square():
    v, f = grid_patch(4, 2.0)
    s = Surface(v, f)
    p = np.array([[1, 1, 0], [0.5, 1.0, 0], [1, 1.9, 0], [1, 1, 3], [3, 3, 0], [1, 0, 0]], float)
    assert np.allclose(s.distance_to_boundary(p), [1, 0.5, 0.1, math.sqrt(10), math.sqrt(2), 0])
    assert s.distance_to_boundary([1.0, 1.0, 0.0]) == pytest.approx(1.0)
    closed = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
    assert np.all(np.isinf(closed.distance_to_boundary(p)))


def test_frame_at():
    v, f = grid_patch(4, 2.0)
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
    v, f = grid_patch(4, 2.0)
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


def test_each_view_queries_its_boundary_on_its_own_device(device):
    """The boundary's segment index and loops are kept per device: the view asked first does not
    decide where another view's queries run."""
    v, f = grid_patch(6, 3.0, z=lambda x, y: 0.1 * x * y)
    s = Surface(v, f, device="cpu")
    there = s.on(device)
    assert there.boundary_index.device.alias == device and s.boundary_index.device.alias == "cpu"
    assert boundary_loops(there, 30.0, 0.5)._device.alias == device
    assert boundary_loops(s, 30.0, 0.5)._device.alias == "cpu"


def test_queries_run_on_the_surface_device_and_on_shares_everything(device):
    v, f = grid_patch(6, 3.0, z=lambda x, y: 0.1 * x * y)
    s = Surface(v, f, device="cpu")
    assert s.device.alias == "cpu" and s.on("cpu") is s and s.on(None) is s.on(wp.get_device())
    there = s.on(device)
    assert there.device.alias == device and s.on(device) is there and there.on("cpu") is s
    assert there.vertices is s.vertices and there.mesh is s.mesh and there.generator is s.generator
    assert there.wp_mesh() is s.wp_mesh(device) and there.wp_mesh().device.alias == device
    assert s.wp_mesh().device.alias == "cpu"
    points = np.random.default_rng(6).uniform(-1, 4, size=(200, 3))
    c_cpu, d_cpu, f_cpu = s.closest_point(points)
    c_dev, d_dev, f_dev = there.closest_point(points)
    np.testing.assert_allclose(c_dev, c_cpu, atol=1e-5)
    np.testing.assert_allclose(there.mean_curvature(points), s.mean_curvature(points), atol=1e-6)
    assert there.mean_abs_curvature == s.mean_abs_curvature
    np.testing.assert_allclose(there.frame_at(points[0])[1], s.frame_at(points[0])[1], atol=1e-6)
    # an extension keeps the device of the surface it was asked on; its core is on that device too
    ext = there.extended(1.0)
    assert ext.device.alias == device and ext.core is there
    assert s.extended(1.0).device.alias == "cpu" and s.extended(1.0).core is s


def test_default_device_is_warps_at_construction():
    v, f = grid_patch(2, 1.0)
    assert Surface(v, f).device == wp.get_device()
