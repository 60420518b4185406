"""Per-front checks (warpgrid.growth.fronts) against plain numpy on small random inputs: the fold
count of the cells at a ring (``kernels.folds`` on the device), the pull-back of predictions left
on the device, the surface normals."""

from types import SimpleNamespace

import numpy as np
import pytest
import warp as wp
from meshes import grid_patch, plane_mesh
from warpgrid.scenes import builders

from warpgrid.growth import NODE_FIXED, NODE_UNBORN, Growth, HexLattice, fronts, project_front, surface_normals
from warpgrid.growth.fronts import CONE_MARGIN, _flipped_faces, normal_cone
from warpgrid.growth.lattice import unique_coords
from warpgrid.surface.mesh import boundary_sides


def hex_patch(device, rng, flips: int, drops: int):
    """A random hexagonal patch on z = 0 (planar lattice positions, jittered), `flips` nodes moved
    far enough to turn faces over, `drops` nodes dropped."""
    growth = Growth(HexLattice, device=device, capacity=8)
    coords = unique_coords(rng.integers(-6, 7, size=(140, 2)))
    ids = growth.add(coords, 0, 1.0)
    x = np.c_[HexLattice.planar(coords) + rng.uniform(-0.1, 0.1, (len(ids), 2)), rng.uniform(-0.05, 0.05, len(ids))]
    moved = rng.choice(len(ids), flips, replace=False)
    x[moved, :2] += rng.choice([-1.0, 1.0], (flips, 2)) * rng.uniform(0.9, 1.6, (flips, 2))
    growth.place(ids, x, NODE_FIXED)
    growth.set_state(rng.choice(ids, drops, replace=False), NODE_UNBORN)
    return growth, ids


def plain_flipped(growth, pick) -> int:
    """The count as the host found it: every cell at the nodes (node - corner offset, each once),
    its faces with every corner placed, turned where the face normal is not along +z (the plane's)."""
    offsets = unique_coords(HexLattice.cell_faces(np.zeros((1, 2), dtype=np.int64)))
    cells = unique_coords((growth.coords[pick][:, None] - offsets[None]).reshape(-1, 2))
    members = growth.placed(HexLattice.cell_faces(cells))
    faces = members[(members >= 0).all(axis=1)]
    p = growth.positions(faces)
    return int((np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] <= 0.0).sum())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_flipped_faces_on_the_device_count_as_the_plain_host_path(device, seed):
    rng = np.random.default_rng(seed)
    growth, ids = hex_patch(device, rng, flips=12, drops=15)
    run = SimpleNamespace(growth=growth, device=device, mesh=plane_mesh(device), R=10.0)
    picks = [ids, np.sort(rng.choice(ids, 30, replace=False)), rng.choice(ids, 30), ids[:1], ids[:0]]
    counts = [(plain_flipped(growth, pick), _flipped_faces(run, pick)) for pick in picks]
    for want, got in counts:
        assert got == want
    assert counts[0][0] > 0  # some faces are turned over


def test_a_patch_without_flips_has_none(device):
    growth, ids = hex_patch(device, np.random.default_rng(3), flips=0, drops=10)
    run = SimpleNamespace(growth=growth, device=device, mesh=plane_mesh(device), R=10.0)
    assert _flipped_faces(run, ids) == 0 == plain_flipped(growth, ids)


def test_project_front_takes_predictions_on_the_device_as_on_the_host(device):
    mesh = plane_mesh(device, size=4.0)
    sides = wp.array(boundary_sides(np.array([[0, 1, 2], [0, 2, 3]])), dtype=wp.int32, device=device)
    rng = np.random.default_rng(4)
    points = np.c_[rng.uniform(-5.0, 5.0, (40, 2)), rng.uniform(-0.5, 0.5, 40)]
    host = project_front(mesh, sides, points, 1.0, device)
    on_device = project_front(mesh, sides, wp.array(points.astype(np.float32), dtype=wp.vec3, device=device), 1.0,
                              device)
    for a, b in zip(host, on_device):
        np.testing.assert_array_equal(a if isinstance(a, np.ndarray) else a.numpy(),
                                      b if isinstance(b, np.ndarray) else b.numpy())
    assert 0 < host[1].sum() < len(points)


def test_surface_normals_are_the_normals_of_the_closest_faces(device):
    surface = builders.roof().on(device)
    rng = np.random.default_rng(5)
    lo, hi = surface.bounds
    points = rng.uniform(lo - 1.0, hi + 1.0, (200, 3))
    _, _, face = surface.closest_point(points)
    np.testing.assert_array_equal(surface_normals(surface, points), surface.mesh.face_normals[face])


def curved_mesh(device, bump: float):
    """A 12 m square patch bent into z = bump (x^2 - y^2) about its centre, as a wp.Mesh."""
    v, f = grid_patch(12, 12.0, z=lambda x, y: bump * ((x - 6.0) ** 2 - (y - 6.0) ** 2))
    v = v - [6.0, 6.0, 0.0]
    return wp.Mesh(points=wp.array(v.astype(np.float32), dtype=wp.vec3, device=device),
                   indices=wp.array(f.ravel().astype(np.int32), dtype=wp.int32, device=device)), v, f


@pytest.mark.parametrize("bump", [0.0, 0.02, 0.3])
def test_normal_cone_holds_every_face_normal_within_its_lean(device, bump):
    mesh, v, f = curved_mesh(device, bump)
    axis, lean = normal_cone(mesh)
    axis = np.array([float(axis[i]) for i in range(3)])
    tri = v[f].astype(np.float32).astype(np.float64)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    angle = np.arccos(np.clip(normal @ axis / np.linalg.norm(normal, axis=1), -1.0, 1.0))
    assert lean < 1.0
    assert angle.max() <= np.arcsin(lean) - CONE_MARGIN + 1e-6
    if bump == 0.0:
        np.testing.assert_allclose(axis, [0.0, 0.0, 1.0])


def test_normals_spanning_a_half_space_have_no_cone(device):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=np.float32)
    f = np.array([0, 1, 2, 1, 2, 3], dtype=np.int32)  # the second face wound the other way: +z and -z
    mesh = wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device), indices=wp.array(f, dtype=wp.int32, device=device))
    axis, lean = normal_cone(mesh)
    assert lean == 2.0 and not any(float(axis[i]) for i in range(3))


@pytest.mark.parametrize("seed", [0, 1])
def test_flipped_faces_skip_no_turned_face_on_a_curved_surface(device, seed, monkeypatch):
    """On a gently bent surface the cone skips most queries; the count is the one every query
    gives (the cone turned off)."""
    mesh, _, _ = curved_mesh(device, 0.01)
    assert normal_cone(mesh)[1] < 1.0
    growth, ids = hex_patch(device, np.random.default_rng(seed), flips=12, drops=15)
    x = growth.positions(ids)
    x[:, 2] += 0.01 * (x[:, 0] ** 2 - x[:, 1] ** 2)  # onto the surface
    growth.place(ids, x, NODE_FIXED)
    run = SimpleNamespace(growth=growth, device=device, mesh=mesh, R=10.0)
    picks = [ids, np.sort(np.random.default_rng(seed).choice(ids, 30, replace=False))]
    with_cone = [_flipped_faces(run, pick) for pick in picks]
    monkeypatch.setattr(fronts, "normal_cone", lambda mesh: (wp.vec3d(0.0, 0.0, 0.0), 2.0))
    assert with_cone == [_flipped_faces(run, pick) for pick in picks]
    assert with_cone[0] > 0
