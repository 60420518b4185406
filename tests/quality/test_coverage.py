"""coverage() and the grid-offset kernel on planar lattices, trimmed or cut by hand: the share of
the surface a grid covers (the metric that says trimming left no gaps)."""

import numpy as np
import pytest
import warp as wp
from boundary_cases import R, surface_named
from lattices import quad_lattice, tri_lattice
from warpgrid.kernels import coverage as coverage_kernels  # noqa: F401  (the module under test)

from warpgrid.boundary import trim
from warpgrid.grid import Grid
from warpgrid.quality import coverage, evaluate
from warpgrid.quality.coverage import grid_offsets, near_nodes


def test_coverage_of_half_a_square():
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (0.0, 0.0))
    keep = np.all(grid.nodes[:, :2] >= -5.0, axis=1) & (grid.nodes[:, 0] <= 0.0) & (grid.nodes[:, 1] <= 5.0)
    index = np.cumsum(keep) - 1
    faces = grid.faces[keep[grid.faces].all(axis=1)]
    half = Grid(nodes=grid.nodes[keep], rods=np.zeros((0, 2)), faces=index[faces], R=R)
    assert coverage(half, surface, samples=20000) == pytest.approx(0.5, abs=0.01)
    whole = Grid(nodes=grid.nodes, rods=grid.rods, faces=grid.faces, R=R)  # spills over: still 1
    assert coverage(whole, surface) == 1.0
    assert coverage(Grid(nodes=grid.nodes, rods=grid.rods, faces=np.zeros((0, 3)), R=R), surface) == 0.0
    # the same seed, the same figure
    assert coverage(half, surface, seed=3) == coverage(half, surface, seed=3)
    with pytest.raises(ValueError, match="samples"):
        coverage(half, surface, samples=0)


def test_coverage_counts_boundary_faces_and_evaluate_reports_it():
    surface = surface_named("disc")
    out = trim(tri_lattice(9.0, 17.0, (0.13, 0.29)), surface)
    without = Grid(nodes=out.nodes, rods=out.rods, faces=out.faces, R=R)
    assert coverage(out, surface) > 0.99 > coverage(without, surface) + 0.05
    report = evaluate(out, surface)
    assert report.coverage == pytest.approx(coverage(out, surface), abs=1e-12)
    assert "surface area covered" in report.table()
    assert evaluate(out, surface, coverage_samples=0).coverage is None


def _point_triangle_reference(points, a, b, c):
    """Closest point on each triangle (T) to each point (P), brute force: (P, T, 3)."""
    p = points[:, None, :]
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # projection into the plane, inside test by barycentrics
    q = p - np.einsum("ptk,tk->pt", p - a, n)[..., None] * n
    v0, v1, v2 = ab[None], ac[None], q - a
    d00, d01, d11 = (v0 * v0).sum(-1), (v0 * v1).sum(-1), (v1 * v1).sum(-1)
    d20, d21 = (v2 * v0).sum(-1), (v2 * v1).sum(-1)
    den = d00 * d11 - d01 * d01
    bv, bw = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
    best = np.where(((bv >= 0) & (bw >= 0) & (bv + bw <= 1))[..., None], q, np.nan)
    # else the nearest point of the three edges
    for s, e in ((a, b), (b, c), (c, a)):
        t = np.clip(np.einsum("ptk,tk->pt", p - s, e - s) / ((e - s) ** 2).sum(-1), 0.0, 1.0)
        x = s + t[..., None] * (e - s)
        closer = np.isnan(best[..., 0]) | (np.linalg.norm(p - x, axis=-1) < np.linalg.norm(p - best, axis=-1) - 1e-12)
        inner = ~np.isnan(best[..., 0]) & ((bv >= 0) & (bw >= 0) & (bv + bw <= 1))
        best = np.where((closer & ~inner)[..., None], x, best)
    return best, n


def test_grid_offset_kernel_matches_numpy():
    rng = np.random.default_rng(7)
    nodes = rng.uniform(-2.0, 2.0, (12, 3))
    tris = np.array([rng.choice(12, 3, replace=False) for _ in range(6)])
    points = rng.uniform(-3.0, 3.0, (300, 3))
    normal, plane, face = grid_offsets(points, nodes, tris, 100.0, "cpu")
    best, n = _point_triangle_reference(points, nodes[tris[:, 0]], nodes[tris[:, 1]], nodes[tris[:, 2]])
    dist = np.linalg.norm(points[:, None] - best, axis=-1)
    nearest = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    assert np.all(face >= 0)
    np.testing.assert_allclose(np.hypot(normal, plane), dist[rows, nearest], atol=2e-5)
    # where the nearest triangle is clear, the split along its normal matches
    second = np.sort(dist, axis=1)[:, 1]
    clear = second - dist[rows, nearest] > 1e-3
    offset = points - best[rows, nearest]
    along = np.abs(np.einsum("ij,ij->i", offset, n[nearest]))
    np.testing.assert_array_equal(face[clear], nearest[clear])
    np.testing.assert_allclose(normal[clear], along[clear], atol=2e-5)
    np.testing.assert_allclose(plane[clear], np.sqrt(np.maximum(dist[rows, nearest] ** 2 - along**2, 0))[clear],
                               atol=2e-4)
    # a miss reads max_dist
    normal, plane, face = grid_offsets(np.array([[50.0, 0.0, 0.0]]), nodes, tris, 1.0, "cpu")
    assert face[0] == -1 and normal[0] == 1.0 and plane[0] == 1.0
    assert wp.get_device("cpu").is_cpu




def test_near_nodes_matches_numpy(device):
    """near_nodes against all pairs, on random points and nodes (pairs within float32 rounding of
    the radius left out), a miss far away, and no nodes."""
    rng = np.random.default_rng(3)
    nodes = rng.uniform(-5.0, 5.0, (200, 3)) + 1e3
    points = rng.uniform(-6.0, 6.0, (2000, 3)) + 1e3
    radius = 0.9
    dist = np.linalg.norm(points[:, None] - nodes[None], axis=-1)
    clear = (np.abs(dist - radius) > 1e-4).all(axis=1)
    got = near_nodes(points, nodes, radius, device)
    want = (dist <= radius).any(axis=1)
    assert 0.2 < want.mean() < 0.8
    np.testing.assert_array_equal(got[clear], want[clear])
    assert not near_nodes(np.array([[50.0, 0.0, 0.0]]), nodes, radius, device)[0]
    assert not near_nodes(points, np.zeros((0, 3)), radius, device).any()


def test_area_samples_are_the_plain_draw():
    """area_samples searches the drawn areas in sorted order: bit for bit the points of the plain
    draw (written here), on a cap of unequal triangles."""
    from warpgrid.scenes import builders

    from warpgrid.quality.coverage import area_samples

    surface = builders.sphere_cap(radius=10.0, footprint_radius=6.0, chord_tol=0.01)
    v, f = np.asarray(surface.vertices, dtype=np.float64), np.asarray(surface.faces, dtype=np.int64)
    corners = v[f]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    rng = np.random.default_rng(4)
    cdf = np.cumsum(area)
    pick = np.minimum(np.searchsorted(cdf, rng.random(5000) * cdf[-1], side="right"), len(f) - 1)
    r1, r2 = np.sqrt(rng.random(5000)), rng.random(5000)
    want = ((1.0 - r1)[:, None] * corners[pick, 0] + (r1 * (1.0 - r2))[:, None] * corners[pick, 1]
            + (r1 * r2)[:, None] * corners[pick, 2])
    np.testing.assert_array_equal(area_samples(surface, 5000, seed=4), want)
