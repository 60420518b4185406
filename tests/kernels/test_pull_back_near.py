"""The cut-off surface query (kernels.closest.query_near) and the move's pull-back on it
(kernels.coulomb.pull_back_near) against the plain ones (``wp.mesh_query_point_no_sign``,
kernels.closest.pull_back): the same face and weights, the same float32 point, bit for bit, on
every device; near a bumpy mesh with flat stretches (faces tie above their shared edges and
corners), far from it, and near the cut-off."""

import numpy as np
import warp as wp
from warpgrid.kernels.closest import pull_back, query_near
from warpgrid.kernels.coulomb import pull_back_near


@wp.kernel
def _both_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), reach: wp.array(dtype=float), attraction: float,
                 max_dist: float, plain: wp.array(dtype=wp.vec3), near: wp.array(dtype=wp.vec3)):
    t = wp.tid()
    plain[t] = pull_back(mesh, points[t], attraction, max_dist)
    near[t] = pull_back_near(mesh, points[t], reach[t], attraction, max_dist)


def bumpy_mesh(rng, n=24, size=6.0):
    """A height field over (n x n) cells of side `size` / n, bumpy on one half, flat on the other."""
    u = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    z = np.where(x > 0, 0.0, 0.05 * rng.standard_normal(x.shape) + 0.3 * np.sin(x) * np.cos(y))
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3) + np.array([20.0, -7.0, 3.0])  # off the origin
    k = np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)[:n, :n].ravel()
    faces = np.concatenate([np.stack([k, k + n + 1, k + 1], 1), np.stack([k + 1, k + n + 1, k + n + 2], 1)])
    return vertices.astype(np.float32), faces.astype(np.int32)


@wp.kernel
def _queries_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), reach: wp.array(dtype=float), max_dist: float,
                    plain: wp.array(dtype=wp.vec4), near: wp.array(dtype=wp.vec4)):
    t = wp.tid()
    a = wp.mesh_query_point_no_sign(mesh, points[t], max_dist)
    b = query_near(mesh, points[t], reach[t], max_dist)
    plain[t] = wp.vec4(float(a.result), float(a.face), a.u, a.v)
    near[t] = wp.vec4(float(b.result), float(b.face), b.u, b.v)


def test_the_cut_off_query_finds_the_plain_face_and_weights(device):
    mesh, points, reach = _mesh_and_points(device)
    plain, near = (wp.zeros(len(points), dtype=wp.vec4, device=device) for _ in range(2))
    wp.launch(_queries_kernel, dim=len(points), device=device,
              inputs=[mesh.id, wp.array(points, dtype=wp.vec3, device=device),
                      wp.array(reach, dtype=float, device=device), 2.0], outputs=[plain, near])
    np.testing.assert_array_equal(near.numpy(), plain.numpy())
    assert (plain.numpy()[:, 0] == 0).sum() >= 200  # the far ones found none


def test_the_cut_off_pull_back_is_the_plain_one(device):
    mesh, points, reach = _mesh_and_points(device)
    plain, near = (wp.zeros(len(points), dtype=wp.vec3, device=device) for _ in range(2))
    for attraction in (1.0, 0.6):
        wp.launch(_both_kernel, dim=len(points), device=device,
                  inputs=[mesh.id, wp.array(points, dtype=wp.vec3, device=device),
                          wp.array(reach, dtype=float, device=device), attraction, 2.0], outputs=[plain, near])
        np.testing.assert_array_equal(near.numpy(), plain.numpy())
    moved = np.linalg.norm(plain.numpy() - points, axis=1)
    assert (moved > 0).mean() > 0.8 and (moved == 0).sum() >= 200  # most pulled back, the far ones not


def _mesh_and_points(device):
    """The bumpy mesh; points near it, above its edges and corners, and far off; their cut-offs."""
    rng = np.random.default_rng(0)
    vertices, faces = bumpy_mesh(rng)
    mesh = wp.Mesh(points=wp.array(vertices, dtype=wp.vec3, device=device),
                   indices=wp.array(faces.ravel(), dtype=wp.int32, device=device))
    tri = vertices[faces]
    m = 4000
    on = (tri[rng.integers(0, len(faces), m)] * rng.dirichlet([1.0, 1.0, 1.0], m)[:, :, None]).sum(axis=1)
    edges = 0.5 * (tri[:, 0] + tri[:, 1])  # above shared edges and at corners: faces tie
    corners = vertices[rng.integers(0, len(vertices), 500)]
    points = np.concatenate([
        on + rng.normal(0.0, 1e-3, on.shape),  # a move's candidates: near the surface
        on + rng.normal(0.0, 0.1, on.shape),  # farther than many cut-offs
        edges + np.array([0.0, 0.0, 1e-3]), edges, corners, corners + np.array([0.0, 0.0, 0.02]),
        on[:200] + np.array([0.0, 0.0, 5.0]),  # beyond max_dist: no surface point
    ]).astype(np.float32)
    reach = np.concatenate([rng.uniform(0.0, 0.05, len(points) - 200), np.full(200, 0.5)]).astype(np.float32)
    reach[rng.random(len(points)) < 0.05] = 3.0  # at or past max_dist: the plain query only
    return mesh, points, reach
