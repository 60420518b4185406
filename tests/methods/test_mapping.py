"""The mapping method (paper 3.3, 4.2.2): exact on a plane, distorted on a curved shell."""

import math

import numpy as np
import pytest
import trimesh
import warp as wp
from warpgrid.kernels import raycast as projection
from warpgrid.scenes import builders

import warpgrid
from warpgrid.growth.lattice import HexLattice, QuadLattice
from warpgrid.methods.mapping import mapping

R = 2.0


@pytest.fixture(scope="module")
def plane():
    return builders.plane(size=(20.0, 20.0))


@pytest.fixture(scope="module")
def cap():
    return builders.sphere_cap(radius=20.0, footprint_radius=12.0)


# ---- the ray-cast kernel against a brute-force reference --------------------------------------


def _moller_trumbore(origins, direction, triangles, max_t):
    """Nearest hit (t, face) of each ray on any triangle, brute force; t = inf and face -1 on a miss."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)  # (F, 3)
    det = np.einsum("fk,fk->f", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origins[:, None, :] - a[None]  # (N, F, 3)
    u = np.einsum("nfk,fk->nf", s, p) * inv
    q = np.cross(s, e1[None])
    v = np.einsum("k,nfk->nf", direction, q) * inv
    t = np.einsum("fk,nfk->nf", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t < max_t)
    t = np.where(hit, t, np.inf)
    face = np.argmin(t, axis=1)
    best = t[np.arange(len(t)), face]
    return best, np.where(np.isfinite(best), face, -1)


def test_ray_cast_kernel_matches_moller_trumbore():
    rng = np.random.default_rng(7)
    triangles = rng.uniform(-1.0, 1.0, size=(24, 3, 3))
    triangles[:, :, 2] = rng.uniform(-0.5, 0.5, size=(24, 1)) + 0.2 * triangles[:, :, 2]
    starts = np.column_stack([rng.uniform(-1.2, 1.2, size=(300, 2)), np.full(300, 2.0)])
    direction = np.array([0.15, -0.1, -1.0])
    direction /= np.linalg.norm(direction)
    max_t = 3.0

    device = "cpu"
    mesh = wp.Mesh(points=wp.array(triangles.reshape(-1, 3), dtype=wp.vec3, device=device),
                   indices=wp.array(np.arange(72, dtype=np.int32), dtype=wp.int32, device=device))
    point = wp.empty(300, dtype=wp.vec3, device=device)
    t = wp.empty(300, dtype=float, device=device)
    face = wp.empty(300, dtype=wp.int32, device=device)
    wp.launch(projection.ray_cast_kernel, dim=300,
              inputs=[mesh.id, wp.array(starts, dtype=wp.vec3, device=device), wp.vec3(*direction), max_t],
              outputs=[point, t, face], device=device)

    t_ref, face_ref = _moller_trumbore(starts, direction, triangles, max_t)
    face, t, point = face.numpy(), t.numpy(), point.numpy()
    assert 50 < (face_ref >= 0).sum() < 300  # the sample has hits and misses
    np.testing.assert_array_equal(face, face_ref)
    hit = face_ref >= 0
    np.testing.assert_allclose(t[hit], t_ref[hit], atol=1e-5)
    np.testing.assert_allclose(point[hit], starts[hit] + t_ref[hit, None] * direction, atol=1e-5)
    # a miss leaves the start point and max_t
    np.testing.assert_allclose(point[~hit], starts[~hit], atol=1e-6)
    np.testing.assert_allclose(t[~hit], max_t)


# ---- a plane: the mapping grid is exact ----------------------------------------------------------


@pytest.mark.parametrize("lattice", ["tri", "quad"])
@pytest.mark.parametrize("alpha", [0.0, 30.0])
def test_plane_untrimmed_is_the_planar_lattice(plane, lattice, alpha):
    grid = mapping(plane, R, lattice=lattice, alpha=alpha, trim=False)
    assert grid.method == "mapping"
    assert grid.meta["method"] == "mapping" and grid.meta["lattice"] == lattice
    assert grid.meta["alpha"] == alpha and grid.meta["direction"] == [0.0, 0.0, -1.0]
    np.testing.assert_allclose(grid.nodes[:, 2], 0.0, atol=1e-5)
    assert np.all(np.abs(grid.nodes[:, :2]) <= 10.0 + 1e-6)  # nodes that missed are gone
    np.testing.assert_allclose(grid.rod_lengths, R, rtol=1e-6)
    np.testing.assert_array_equal(grid.rod_rest, R)
    np.testing.assert_array_equal(grid.rounds, 0)
    assert not grid.boundary_rods.any()
    assert grid.faces.shape[1] == (3 if lattice == "tri" else 4)

    # the lattice coordinates are the planar lattice turned by alpha, (0, 0) over the centre
    cls = HexLattice if lattice == "tri" else QuadLattice
    a = math.radians(alpha)
    turn = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    np.testing.assert_allclose(grid.nodes[:, :2], cls.planar(grid.lattice) * R @ turn.T, atol=1e-9)

    # faces counter-clockwise seen from the surface normal (+z)
    p = grid.nodes[grid.faces]
    normal_z = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert np.all(normal_z > 0)


@pytest.mark.parametrize("lattice", ["tri", "quad"])
@pytest.mark.parametrize("alpha", [0.0, 30.0])
def test_plane_trimmed_is_exact_inside(plane, lattice, alpha):
    grid = mapping(plane, R, lattice=lattice, alpha=alpha)
    assert "trim" in grid.meta and grid.boundary_rods.any()
    report = warpgrid.evaluate(grid, plane)
    assert report.interior.alpha_prime < 1e-5
    assert report.interior.rod_mean == pytest.approx(R, rel=1e-6)
    assert report.max_surface_distance < 1e-5
    assert report.coverage > 0.99  # the extension lets the grid reach the boundary

    # rods at least R from the boundary are untouched lattice rods, exactly R long
    far = plane.distance_to_boundary(grid.nodes) >= R
    inner = far[grid.rods].all(axis=1)
    assert inner.sum() > 50
    np.testing.assert_allclose(grid.rod_lengths[inner], R, rtol=1e-6)

    # the first lattice direction runs at alpha degrees from the global x axis
    step = grid.lattice[grid.rods[:, 1]] - grid.lattice[grid.rods[:, 0]]
    first = inner & (np.abs(step) == [1, 0]).all(axis=1)
    assert first.sum() > 10
    d = grid.nodes[grid.rods[first, 1]] - grid.nodes[grid.rods[first, 0]]
    d *= np.sign(step[first, :1])
    np.testing.assert_allclose(np.degrees(np.arctan2(d[:, 1], d[:, 0])), alpha, atol=1e-4)


def test_any_direction_projects_the_plane(plane):
    """A slanted projection onto the plane: rods along the lattice axis normal to the tilt keep R,
    rods along the tilt stretch by 1 / cos(tilt)."""
    tilt = math.radians(30.0)
    grid = mapping(plane, R, lattice="quad", direction=(math.sin(tilt), 0.0, -math.cos(tilt)), trim=False)
    np.testing.assert_allclose(grid.nodes[:, 2], 0.0, atol=1e-5)
    step = grid.lattice[grid.rods[:, 1]] - grid.lattice[grid.rods[:, 0]]
    along_y = (step == [0, 1]).all(axis=1)
    np.testing.assert_allclose(grid.rod_lengths[along_y], R, rtol=1e-6)
    np.testing.assert_allclose(grid.rod_lengths[~along_y], R / math.cos(tilt), rtol=1e-5)


def test_without_trim_projects_onto_the_surface_itself(plane):
    """trim=False keeps the nodes whose ray hits the surface itself: no extension, no boundary
    rods."""
    grid = mapping(plane, R, lattice="quad", trim=False)
    assert grid.meta["extension"] == 0.0 and grid.meta["trimmed"] is False
    assert not grid.boundary_rods.any()
    assert np.all(np.abs(grid.nodes[:, :2]) <= 10.0 + 1e-6)
    np.testing.assert_allclose(grid.rod_lengths, R, rtol=1e-6)


# ---- a curved shell: the mapping distortion ------------------------------------------------------


def test_curved_shell_stretches_rods_where_steep(cap):
    grid = mapping(cap, 1.5, lattice="tri")
    report = warpgrid.evaluate(grid, cap)
    assert report.max_surface_distance < 1e-4
    for figures in (report.full, report.interior):
        assert figures.alpha_prime > 0.02  # the distortion the paper reports
    assert report.interior.rod_mean > 1.01 * 1.5
    assert report.interior.rod_max > 1.1 * 1.5  # the slope reaches 37 degrees at the boundary

    # a rod's stretch grows with the slope under it: compare the crown with the rim
    mid = grid.nodes[grid.rods].mean(axis=1)
    rho = np.linalg.norm(mid[:, :2], axis=1)
    interior = ~grid.boundary_rods & (cap.distance_to_boundary(mid) > 1.5)
    crown, rim = interior & (rho < 3.0), interior & (rho > 8.0)
    assert grid.rod_lengths[rim].mean() > grid.rod_lengths[crown].mean() + 0.05
    assert report.coverage > 0.97


def test_parabolic_quad_mapping_is_distorted():
    shell = builders.parabolic()
    grid = mapping(shell, 2.5, lattice="quad", alpha=0.0)
    report = warpgrid.evaluate(grid, shell)
    assert report.face_kind == "quad"
    assert report.interior.alpha_prime > 0.05
    assert report.interior.rod_mean > 2.5


# ---- errors ------------------------------------------------------------------------------------


def test_errors(plane):
    with pytest.raises(ValueError, match="R must be > 0"):
        mapping(plane, 0.0)
    with pytest.raises(ValueError, match="R must be > 0"):
        mapping(plane, -1.0)
    with pytest.raises(ValueError, match="lattice must be 'tri' or 'quad'"):
        mapping(plane, R, lattice="hex")
    with pytest.raises(ValueError, match="direction must not be zero"):
        mapping(plane, R, direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="direction must be a finite"):
        mapping(plane, R, direction=(0.0, 1.0))
    with pytest.raises(ValueError, match="alpha must be a finite"):
        mapping(plane, R, alpha=float("nan"))
    with pytest.raises(warpgrid.GridError, match="warpgrid.Surface"):
        mapping(plane.mesh, R)


def test_no_node_hits_the_surface():
    """An annulus with a lattice far coarser than it: the centre node falls in the hole and its
    neighbours far outside."""
    ring = trimesh.creation.annulus(r_min=5.0, r_max=6.0, height=1.0)
    top = ring.vertices[:, 2] > 0.4
    faces = ring.faces[top[ring.faces].all(axis=1)]
    annulus = warpgrid.Surface(ring.vertices * [1.0, 1.0, 0.0], faces, name="annulus")
    with pytest.raises(ValueError, match="no lattice node hits 'annulus'"):
        mapping(annulus, 100.0, trim=False)
