"""CBPM's fold test of a front (cbpm._folded: quads cleared on the device, the rest decided on the
host) against the plain host test of every quad, on random quad nets with folds; the quads read
from a front's stencils (cbpm._front_quads) against the lattice's."""

from types import SimpleNamespace

import numpy as np
import pytest
import warp as wp
from meshes import grid_patch

from warpgrid.growth import NODE_FIXED, Growth, QuadLattice, surface_normals
from warpgrid.growth.fronts import face_normals
from warpgrid.methods.cbpm import _folded, _front_coords, _front_quads
from warpgrid.surface import Surface


def plain_folded(growth, surface, ids, sign0, fold_angle, offset):
    """Every quad A-B-D-C tested on the host in float64: an angle under fold_angle, or its normal
    not along the expected side of the normal of the surface face nearest D."""
    c = growth.coords[ids]
    s = np.sign(c - offset)
    quads = np.stack([growth.index.get(c - s), growth.index.get(c - s * [1, 0]), ids,
                      growth.index.get(c - s * [0, 1])], axis=1)
    p = growth.positions(quads)
    angles = np.empty((len(ids), 4))
    for corner in range(4):
        u = p[:, (corner - 1) % 4] - p[:, corner]
        v = p[:, (corner + 1) % 4] - p[:, corner]
        cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angles[:, corner] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    normal = surface_normals(surface, surface.to_world(p[:, 2]))
    turn = np.einsum("ij,ij->i", np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), normal)
    smallest = angles.min(axis=1)
    bad = (smallest < fold_angle) | (turn * (-s[:, 0] * s[:, 1] * sign0) <= 0)
    return ids[bad], smallest[bad], smallest


def plain_corners(growth, ids, sign0, offset):
    """(M, 3) int32 the corners of the quads A-B-D-C looked up in the lattice, listed as
    ``cbpm._front_quads`` lists them: A, B, C where the quad should turn along the surface normal
    (``plain_folded``'s expected side), else A, C, B (the quad reversed)."""
    c = growth.coords[ids]
    s = np.sign(c - offset)
    lower = np.stack([growth.index.get(c - s), growth.index.get(c - s * [1, 0]), growth.index.get(c - s * [0, 1])], 1)
    expected = -s[:, 0] * s[:, 1] * sign0
    return np.where((expected > 0)[:, None], lower, lower[:, [0, 2, 1]]).astype(np.int32)


def quad_net(device, seed: int):
    """Nodes (i, j), |i|, |j| <= 6, on a curved patch, jittered, a few moved far (folded quads) and
    one quad stood on its side (its normal across the surface's: a turn of exactly 0)."""
    rng = np.random.default_rng(seed)
    v, f = grid_patch(12, 12.0, z=lambda x, y: 0.02 * (x - 6.0) ** 2 - 0.01 * (y - 6.0) ** 2)
    surface = Surface(v, f, device=device)
    growth = Growth(QuadLattice, device=device, capacity=8)
    coords = np.stack(np.meshgrid(np.arange(-6, 7), np.arange(-6, 7), indexing="ij"), axis=-1).reshape(-1, 2)
    ids = growth.add(coords, 0, 0.8)
    xy = 6.0 + 0.8 * coords + rng.uniform(-0.15, 0.15, coords.shape)
    moved = rng.choice(len(ids), 8, replace=False)
    xy[moved] += rng.uniform(-1.2, 1.2, (8, 2))
    world = np.c_[xy, surface.closest_point(np.c_[xy, np.zeros(len(xy))])[0][:, 2]]
    stood = np.flatnonzero((coords == [3, 3]).all(axis=1))[0]  # D of quad (2, 2), (3, 2), (3, 3), (2, 3)
    corners = [np.flatnonzero((coords == q).all(axis=1))[0] for q in ([2, 2], [3, 2], [2, 3])]
    world[[stood] + corners] = world[corners[0]] + np.array([[0.0, 0.0, 0.8], [0.0, 0.0, 0.0], [0.0, 0.8, 0.0],
                                                             [0.0, 0.8, 0.8]])[[3, 0, 1, 2]]
    growth.place(ids, surface.to_local(world), NODE_FIXED)
    front = ids[(coords != 0).all(axis=1)]
    run = SimpleNamespace(growth=growth, surface=surface, mesh=surface.wp_mesh(), device=device)
    return run, front, ids[stood]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("sign0", [1.0, -1.0])
def test_folded_quads_are_the_plain_host_tests(device, seed, sign0):
    run, front, stood = quad_net(device, seed)
    normals = wp.array(face_normals(run.surface), dtype=wp.vec3d, device=device)
    offset = np.zeros(2, dtype=np.int64)
    _, _, smallest = plain_folded(run.growth, run.surface, front, sign0, 15.0, offset)
    edge = float(np.sort(smallest)[len(smallest) // 2])  # a quad's own smallest angle: just not under it
    for fold_angle in (15.0, 40.0, edge, np.nextafter(edge, 90.0)):
        want_ids, want_angles, _ = plain_folded(run.growth, run.surface, front, sign0, fold_angle, offset)
        got_ids, got_angles = _folded(run, front, plain_corners(run.growth, front, sign0, offset), fold_angle, normals)
        np.testing.assert_array_equal(got_ids, want_ids)
        np.testing.assert_array_equal(got_angles, want_angles)
        assert 0 < len(want_ids) < len(front) or sign0 < 0  # turned the other way every quad folds
        assert stood in want_ids


def test_the_device_suspects_every_folded_quad_and_few_others(device):
    """quad_suspects_kernel against numpy: each quad the host folds is a suspect, and a suspect
    is folded or within a hair of folding (angle or turn)."""
    from warpgrid.kernels.folds import quad_suspects_kernel

    run, front, _ = quad_net(device, 2)
    growth, surface = run.growth, run.surface
    fold_angle, offset = 30.0, np.zeros(2, dtype=np.int64)
    bad, _, smallest = plain_folded(growth, surface, front, 1.0, fold_angle, offset)
    corners = plain_corners(growth, front, 1.0, offset)
    quads = np.stack([corners[:, 0], corners[:, 1], front, corners[:, 2]], axis=1)
    out = wp.zeros(len(front), dtype=wp.int32, device=device)
    wp.launch(quad_suspects_kernel, dim=len(front), device=device,
              inputs=[run.mesh.id, growth.node_x, wp.array(quads.astype(np.int32), dtype=wp.int32, device=device),
                      wp.vec3d(*surface.origin), float(surface.diagonal),
                      wp.array(face_normals(surface), dtype=wp.vec3d, device=device),
                      float(np.cos(np.radians(fold_angle))), 1e-9], outputs=[out])
    suspect = out.numpy() > 0
    assert np.isin(bad, front[suspect]).all() and len(bad)
    p = growth.positions(quads)
    da, db = p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]
    turn = np.einsum("ij,ij->i", np.cross(da, db), surface_normals(surface, surface.to_world(p[:, 2])))
    near = (smallest < fold_angle + 1e-6) | (turn <= 1e-6 * np.linalg.norm(da, axis=1) * np.linalg.norm(db, axis=1))
    assert not (suspect & ~near).any()


@pytest.mark.parametrize("sign0", [1.0, -1.0])
def test_front_quads_are_the_lattice_neighbours(device, sign0):
    """The quads read from the stencils of front 10 (grown on nodes |i - 7| + |j + 2| < 10, a
    random fifth of them missing) are the lattice look-up's, listed as the fold test takes them."""
    rng = np.random.default_rng(3)
    offset = np.array([7, -2])
    growth = Growth(QuadLattice, device=device, capacity=8)
    coords = np.stack(np.meshgrid(np.arange(-9, 10), np.arange(-9, 10), indexing="ij"), axis=-1).reshape(-1, 2)
    coords = coords[(np.abs(coords).sum(axis=1) < 10) & (rng.random(len(coords)) < 0.8)] + offset
    growth.place(growth.add(coords, 0, 1.0), np.zeros((len(coords), 3)), NODE_FIXED)
    front = _front_coords(10) + offset
    stencils = growth.stencils(front)
    complete = (stencils[:, 0, 0] >= 0) & (stencils[:, 0, 2] >= 0)
    assert 0 < complete.sum() < len(front)
    ids = growth.add(front[complete], 10, 1.0)
    assert np.array_equal(_front_quads(stencils[complete], sign0), plain_corners(growth, ids, sign0, offset))
