"""trim(): a grid laid over more than the surface, cut back at the true boundary; and coverage().

The grids are perfect planar lattices built here (no growth code): a triangle lattice of side
R = 1 in axial coordinates and a square lattice of side 1, both covering 3 R more than the surface
on every side, at z = 0, with rods and counter-clockwise faces. The true surfaces are a disc
(radius 6, a 256-gon), a 10 x 10 square and a 12 x 12 square with a 4 x 4 hole.
"""

import json
import math

import numpy as np
import pytest
import trimesh
import warp as wp
from warpgrid.kernels import coverage as coverage_kernels  # noqa: F401  (the module under test)

from warpgrid import metrics
from warpgrid.boundary import inside, trim
from warpgrid.grid import Grid
from warpgrid.metrics import coverage, evaluate
from warpgrid.surface import Surface

R = 1.0

# ---- lattices and surfaces ------------------------------------------------------------------------


def _place(xy, degrees, offset):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return xy @ np.array([[c, s], [-s, c]]) + np.asarray(offset, dtype=float)


def tri_lattice(half, degrees=0.0, offset=(0.0, 0.0)):
    """Triangle lattice of side R covering [-half, half]^2 (nodes inside it), z = 0."""
    n = int(math.ceil(2 * half / R)) + 2
    coords = [(q, r) for q in range(-2 * n, 2 * n + 1) for r in range(-n, n + 1)]
    q, r = np.array(coords, dtype=float).T
    xy = _place(np.stack([R * (q + 0.5 * r), R * math.sqrt(3.0) / 2.0 * r], axis=1), degrees, offset)
    keep = np.all(np.abs(xy) <= half, axis=1)
    coords = [c for c, k in zip(coords, keep, strict=True) if k]
    index = {c: i for i, c in enumerate(coords)}
    rods, tris = [], []
    for (a, b), i in index.items():
        for dq, dr in ((1, 0), (0, 1), (-1, 1)):
            if (a + dq, b + dr) in index:
                rods.append((i, index[a + dq, b + dr]))
        for (q1, r1), (q2, r2) in (((1, 0), (0, 1)), ((0, 1), (-1, 1))):  # up and down triangles
            if (a + q1, b + r1) in index and (a + q2, b + r2) in index:
                tris.append((i, index[a + q1, b + r1], index[a + q2, b + r2]))
    nodes = np.concatenate([xy[keep], np.zeros((len(coords), 1))], axis=1)
    return Grid(nodes=nodes, rods=rods, faces=tris, R=R, lattice=np.array(coords), method="pbpm",
                rounds=np.ones(len(coords)))


def quad_lattice(half, degrees=0.0, offset=(0.0, 0.0)):
    """Square lattice of side R covering [-half, half]^2, z = 0."""
    n = int(math.ceil(1.5 * half / R)) + 2
    coords = [(i, j) for i in range(-n, n + 1) for j in range(-n, n + 1)]
    xy = _place(R * np.array(coords, dtype=float), degrees, offset)
    keep = np.all(np.abs(xy) <= half, axis=1)
    coords = [c for c, k in zip(coords, keep, strict=True) if k]
    index = {c: i for i, c in enumerate(coords)}
    rods, quads = [], []
    for (a, b), i in index.items():
        for da, db in ((1, 0), (0, 1)):
            if (a + da, b + db) in index:
                rods.append((i, index[a + da, b + db]))
        corners = [(a, b), (a + 1, b), (a + 1, b + 1), (a, b + 1)]
        if all(c in index for c in corners):
            quads.append([index[c] for c in corners])
    nodes = np.concatenate([xy[keep], np.zeros((len(coords), 1))], axis=1)
    return Grid(nodes=nodes, rods=rods, faces=quads, R=R, lattice=np.array(coords), method="cbpm",
                rounds=np.ones(len(coords)))


def disc(radius=6.0, n=256):
    a = 2.0 * np.pi * np.arange(n) / n
    v = np.concatenate([[[0.0, 0.0, 0.0]], np.stack([radius * np.cos(a), radius * np.sin(a), 0 * a], 1)])
    return Surface(v, [(0, 1 + i, 1 + (i + 1) % n) for i in range(n)], name="disc")


def squares(lo, hi, cells, hole=None):
    """[lo, hi]^2 in cells x cells squares (two triangles each), less the cells within |x|, |y| < hole."""
    xs = np.linspace(lo, hi, cells + 1)
    vid = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
    v = np.stack([*np.meshgrid(xs, xs, indexing="ij"), np.zeros((cells + 1, cells + 1))], -1).reshape(-1, 3)
    f = []
    for i in range(cells):
        for j in range(cells):
            cx, cy = 0.5 * (xs[i] + xs[i + 1]), 0.5 * (xs[j] + xs[j + 1])
            if hole is not None and abs(cx) < hole and abs(cy) < hole:
                continue
            a, b, c, d = vid[i, j], vid[i + 1, j], vid[i + 1, j + 1], vid[i, j + 1]
            f += [(a, b, c), (a, c, d)]
    return Surface(v, f)


SURFACES = {
    "disc": (lambda: disc(), 9.0, []),
    "square": (lambda: squares(-5.0, 5.0, 4), 8.0, [(x, y) for x in (-5, 5) for y in (-5, 5)]),
    "holed": (lambda: squares(-6.0, 6.0, 12, hole=2.0), 9.0,
              [(x, y) for x in (-6, 6) for y in (-6, 6)] + [(x, y) for x in (-2, 2) for y in (-2, 2)]),
}
LATTICES = {"tri": tri_lattice, "quad": quad_lattice}
PLACEMENTS = [(0.0, (0.0, 0.0)), (17.0, (0.13, 0.29)), (45.0, (0.5, 0.5)), (-8.0, (0.31, -0.07))]

_cache = {}


def surface_named(name):
    if name not in _cache:
        _cache[name] = SURFACES[name][0]()
    return _cache[name]


# ---- checks -------------------------------------------------------------------------------------


def signed_areas(nodes, faces):
    """Signed area (seen from +z) of each triangle or quad."""
    if not len(faces):
        return np.zeros(0)
    p = nodes[faces][..., :2]
    x, y = p[..., 0], p[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


def ring_area(points):
    """Area of the polygon through points sorted by angle about the origin (a convex ring)."""
    p = points[np.argsort(np.arctan2(points[:, 1], points[:, 0]))]
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def boundary_components(grid):
    """Connected components of the boundary-rod graph, each as (nodes, rods)."""
    rods = grid.rods[grid.boundary_rods]
    parent = {int(v): int(v) for v in rods.ravel()}

    def find(v):
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in rods.tolist():
        parent[find(a)] = find(b)
    groups = {}
    for a, b in rods.tolist():
        groups.setdefault(find(a), []).append((a, b))
    return list(groups.values())


def check_trimmed(out, grid, surface, *, merge=0.3, exact=True):
    nodes = out.nodes
    assert np.all(np.isfinite(nodes))
    # every node inside or on the boundary; the new ones on it
    assert inside(nodes, surface, R).all()
    d = surface.distance_to_boundary(nodes)
    flagged = np.unique(out.rods[out.boundary_rods])
    assert d[flagged].max() < 1e-9
    assert np.all(d[out.rounds == -1] < 1e-9)
    # no rod shorter than merge R, no duplicate rods, no unused nodes
    lengths = out.rod_lengths
    assert lengths.min() >= max(merge * R, 1e-4 * R) - 1e-12
    key = np.sort(out.rods, axis=1)
    assert len(np.unique(key, axis=0)) == len(key)
    used = np.zeros(len(nodes), dtype=bool)
    used[out.rods.ravel()] = True
    assert used.all()
    # faces: positive area, +z; every face side a rod, except the diagonals that triangulate a
    # clipped polygon (they are no rods), each between two boundary triangles
    a_faces, a_bound = signed_areas(nodes, out.faces), signed_areas(nodes, out.boundary_faces)
    assert np.concatenate([a_faces, a_bound]).min() > 1e-9
    rod_keys = {tuple(r) for r in key.tolist()}
    uses = {}
    for kind, faces in (("whole", out.faces), ("boundary", out.boundary_faces)):
        for face in faces.tolist():
            for a, b in zip(face, face[1:] + face[:1], strict=True):
                uses.setdefault((min(a, b), max(a, b)), []).append(kind)
    for edge, kinds in uses.items():
        assert edge in rod_keys or kinds == ["boundary", "boundary"]
    # whole faces in faces, of the input's kind; clipped ones as triangles in boundary_faces
    assert out.faces.shape[1] == grid.faces.shape[1] and out.boundary_faces.shape[1] == 3
    # no overlaps and no gaps: the face areas sum to the area of the trimmed region ...
    total = a_faces.sum() + a_bound.sum()
    if exact:
        assert total == pytest.approx(surface.area, rel=1e-9)
    else:  # the disc: the polygon of its boundary nodes (chords), inside the 256-gon
        assert total == pytest.approx(ring_area(nodes[flagged]), rel=1e-9)
        assert total < surface.area
    # ... and they cover it
    assert coverage(out, surface, samples=4000) >= 0.99
    # boundary rods: closed chains, one per loop, two at every boundary node, rest R
    count = np.bincount(out.rods[out.boundary_rods].ravel(), minlength=len(nodes))
    assert set(count[flagged].tolist()) == {2}
    assert len(boundary_components(out)) == len(surface.boundary_loops)
    np.testing.assert_array_equal(out.rod_rest[out.boundary_rods], R)
    # interior faces untouched: input faces at least R inside are output faces, node for node
    far = (surface.distance_to_boundary(grid.nodes) >= R) & inside(grid.nodes, surface, R)
    deep = far[grid.faces].all(axis=1)
    as_set = {tuple(np.round(nodes[f], 9).ravel().tolist()) for f in out.faces}
    for f in grid.faces[deep]:
        assert tuple(np.round(grid.nodes[f], 9).ravel().tolist()) in as_set
    # the inside nodes of the input keep position, lattice and round
    src = np.flatnonzero(far)
    match = {tuple(np.round(p, 9).tolist()): i for i, p in enumerate(nodes)}
    for i in src:
        j = match[tuple(np.round(grid.nodes[i], 9).tolist())]
        assert tuple(out.lattice[j]) == tuple(grid.lattice[i]) and out.rounds[j] == grid.rounds[i]
    meta = out.meta["trim"]
    assert meta["merge"] == merge and meta["boundary_nodes"] == len(flagged)
    assert meta["dropped_nodes"] > 0 and meta["repaired_faces"] == 0 and meta["short_rods"] == 0
    assert out.method == grid.method and out.R == grid.R


# ---- trim on the lattices ------------------------------------------------------------------------


@pytest.mark.parametrize("placement", PLACEMENTS, ids=lambda p: f"{p[0]:g}deg")
@pytest.mark.parametrize("lattice", list(LATTICES))
@pytest.mark.parametrize("name", list(SURFACES))
def test_trim_lattice(name, lattice, placement):
    surface = surface_named(name)
    grid = LATTICES[lattice](SURFACES[name][1], *placement)
    out = trim(grid, surface)
    check_trimmed(out, grid, surface, exact=name != "disc")
    # square corners get a node at the corner
    for x, y in SURFACES[name][2]:
        assert np.linalg.norm(out.nodes[:, :2] - [x, y], axis=1).min() < 1e-12
    assert out.meta["trim"]["corner_nodes"] == len(SURFACES[name][2])


def test_trim_aligned_lattice_keeps_whole_faces():
    # a square lattice on the integer points: the square's boundary runs along rods and through
    # nodes, so nothing is clipped: whole faces only, boundary rods are lattice rods
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (0.0, 0.0))
    out = trim(grid, surface)
    assert len(out.boundary_faces) == 0 and len(out.faces) == 100 and len(out.nodes) == 121
    assert out.boundary_rods.sum() == 40 and np.all(out.rounds == 1)
    np.testing.assert_allclose(out.rod_lengths, 1.0)


def test_merge_zero_keeps_short_rods_and_merge_removes_them():
    surface = surface_named("square")
    grid = tri_lattice(8.0, 17.0, (0.13, 0.29))
    raw = trim(grid, surface, merge=0.0)
    merged = trim(grid, surface, merge=0.3)
    short = raw.rod_lengths < 0.3 * R
    assert short.any() and raw.rod_lengths.min() >= 1e-4 * R  # short, not coincident
    assert merged.rod_lengths.min() >= 0.3 * R
    assert raw.meta["trim"]["merged"] < merged.meta["trim"]["merged"]
    assert len(raw.nodes) > len(merged.nodes)
    # both are valid trimmed grids of the same area
    for out, merge in ((raw, 0.0), (merged, 0.3)):
        check_trimmed(out, grid, surface, merge=merge)


def test_merge_snaps_inside_nodes_onto_the_boundary():
    # nodes 0.1 R inside the edge x = 5 of the square: their rods cross the edge 0.1 R away, so
    # the nodes move onto the edge (keeping index order, lattice and round)
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (-0.1, 0.37))
    out = trim(grid, surface, merge=0.3)
    on_edge = np.abs(out.nodes[:, 0] - 5.0) < 1e-12
    assert on_edge.sum() > 5 and np.all(out.rounds[on_edge & (np.abs(out.nodes[:, 1]) < 4.5)] == 1)
    assert not np.any((out.nodes[:, 0] > 4.85) & ~on_edge)
    check_trimmed(out, grid, surface)


def test_concave_corner():
    # an inside node just below the hole's edge, its rod to a neighbour passing the hole's corner:
    # snapped onto the edge, that rod would cut across the corner, so it goes and its two faces
    # become one polygon
    surface = surface_named("holed")
    grid = tri_lattice(9.0, -8.624018101120484, (-0.211, -0.535))
    out = trim(grid, surface)
    assert out.meta["trim"]["removed_rods"] >= 1
    check_trimmed(out, grid, surface)


def _dome(x, y):
    return 3.0 - 0.04 * (x * x + y * y) + 0.02 * x * y


L_SHAPE = [(-5, -5), (5, -5), (5, 0), (0, 0), (0, 5), (-5, 5)]


@pytest.mark.parametrize(
    "footprint, lattice, placement, corners",
    [
        (None, "tri", (17.0, (0.1, 0.2)), 4),
        (None, "quad", (17.0, (0.1, 0.2)), 4),
        # nodes snap onto the concave edges of an L, flattening faces onto the curved boundary
        (L_SHAPE, "tri", (2.18684153176207, (-0.611, 0.56)), 6),
        (L_SHAPE, "quad", (26.28810424194387, (0.223, -0.853)), 6),
    ],
)
def test_trim_a_curved_surface(footprint, lattice, placement, corners):
    # a height field (dome with a twist); lattice nodes placed on the analytic surface, so they
    # sit up to the chord tolerance off the true (tessellated) one, and the boundary is curved
    surface = Surface.height_field(_dome, (-5.0, 5.0), (-5.0, 5.0), footprint=footprint, chord_tol=0.003)
    grid = LATTICES[lattice](8.0, *placement)
    grid.nodes[:, 2] = _dome(grid.nodes[:, 0], grid.nodes[:, 1])
    out = trim(grid, surface)
    assert inside(out.nodes, surface, R).all()
    flagged = np.unique(out.rods[out.boundary_rods])
    assert surface.distance_to_boundary(out.nodes[flagged]).max() < 1e-9
    count = np.bincount(out.rods[out.boundary_rods].ravel(), minlength=len(out.nodes))
    assert set(count[flagged].tolist()) == {2}
    assert len(boundary_components(out)) == 1
    assert out.rod_lengths.min() >= 0.3 * R
    key = np.sort(out.rods, axis=1)
    assert len(np.unique(key, axis=0)) == len(key)
    assert out.meta["trim"]["corner_nodes"] == corners
    # faces keep facing up (the surface normal is within 30 degrees of +z here), none a sliver
    # standing on the boundary
    for faces in (out.faces, out.boundary_faces):
        p = out.nodes[faces]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        assert (n[:, 2] / np.linalg.norm(n, axis=1)).min() > 0.8
    assert coverage(out, surface, samples=4000) >= 0.995


def test_trim_takes_the_core_of_an_extended_surface():
    surface = surface_named("square")
    grid = quad_lattice(8.0, 17.0, (0.13, 0.29))
    if not hasattr(surface, "extended"):
        pytest.skip("Surface.extended not available")
    out = trim(grid, surface.extended(3.0))
    check_trimmed(out, grid, surface)


def test_wound_the_other_way():
    surface = surface_named("holed")
    grid = tri_lattice(9.0, 17.0, (0.13, 0.29))
    flipped = Grid(nodes=grid.nodes, rods=grid.rods, faces=grid.faces[:, ::-1], R=R, lattice=grid.lattice)
    out = trim(flipped, surface)
    assert signed_areas(out.nodes, out.faces).max() < 0 and signed_areas(out.nodes, out.boundary_faces).max() < 0
    total = signed_areas(out.nodes, out.faces).sum() + signed_areas(out.nodes, out.boundary_faces).sum()
    assert total == pytest.approx(-surface.area, rel=1e-9)


def test_trim_of_a_closed_surface_is_the_grid_itself():
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=5.0))
    grid = tri_lattice(3.0)
    assert trim(grid, sphere) is grid


@pytest.mark.parametrize("merge", [-0.1, 0.5, 0.7, float("nan")])
def test_bad_merge_raises(merge):
    with pytest.raises(ValueError, match="merge must be in"):
        trim(tri_lattice(3.0), surface_named("square"), merge=merge)


def test_trimmed_grid_saves_and_loads(tmp_path):
    out = trim(tri_lattice(8.0, 17.0, (0.13, 0.29)), surface_named("square"))
    back = Grid.load(out.save(tmp_path / "g.json"))
    np.testing.assert_array_equal(back.boundary_faces, out.boundary_faces)
    np.testing.assert_array_equal(back.boundary_rods, out.boundary_rods)
    assert back.meta["trim"] == out.meta["trim"]
    obj = out.save(tmp_path / "g.obj").read_text().splitlines()
    assert sum(line.startswith("f ") for line in obj) == len(out.faces) + len(out.boundary_faces)
    # a file from before boundary faces existed still loads
    data = json.loads((tmp_path / "g.json").read_text())
    del data["boundary_faces"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    assert Grid.load(tmp_path / "old.json").boundary_faces.shape == (0, 3)
    assert "boundary triangles" in repr(out)
    # USD: whole quads and boundary triangles in one mesh
    from warpgrid.usd import read_frame

    quads = trim(quad_lattice(8.0, 17.0, (0.13, 0.29)), surface_named("square"))
    path = quads.save(tmp_path / "g.usda")
    nodes, _, faces = read_frame(path)
    assert len(nodes) == len(quads.nodes)
    assert len(faces) == len(quads.faces) + len(quads.boundary_faces)


# ---- inside ---------------------------------------------------------------------------------------


def test_inside_points():
    surface = surface_named("square")
    points = np.array([
        [0.0, 0.0, 0.0],       # on the surface
        [4.9, 1.0, 0.0],       # near the edge
        [0.0, 0.0, 0.003],     # 3 mm above: off the mesh along the normal
        [5.0, 2.0, 0.0],       # on the boundary
        [5.0, 2.0, 0.004],     # above the boundary edge
        [5.0005, 2.0, 0.004],  # a hair beyond the edge, mostly along the normal: inside
        [5.3, 1.0, 0.0],       # on the extension band, 0.3 R beyond the edge
        [5.3, 1.0, 0.01],      # beyond, a little off the plane: the offset leans away from the normal
        [6.5, 6.5, 0.0],       # beyond the corner
        [500.0, 0.0, 0.0],     # far away: no surface within the search radius
    ])
    expect = [True, True, True, True, True, True, False, False, False, False]
    np.testing.assert_array_equal(inside(points, surface, R), expect)
    # the hole of the holed square is outside, its rim inside
    holed = surface_named("holed")
    np.testing.assert_array_equal(inside([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [3.0, 0.5, 0.0]], holed, R),
                                  [False, True, True])
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
    assert inside(np.zeros((4, 3)), sphere, R).all()
    with pytest.raises(ValueError, match="R must be"):
        inside(points, surface, 0.0)


# ---- coverage -------------------------------------------------------------------------------------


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
    normal, plane, face = metrics._grid_offsets(points, nodes, tris, 100.0, "cpu")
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
    normal, plane, face = metrics._grid_offsets(np.array([[50.0, 0.0, 0.0]]), nodes, tris, 1.0, "cpu")
    assert face[0] == -1 and normal[0] == 1.0 and plane[0] == 1.0
    assert wp.get_device("cpu").is_cpu


def test_trim_is_fast_enough():
    import time

    surface = disc(30.0, 720)
    grid = tri_lattice(33.0, 17.0, (0.13, 0.29))
    assert len(grid.nodes) > 5000
    start = time.perf_counter()
    out = trim(grid, surface)
    assert time.perf_counter() - start < 10.0  # about 1.5 s on a 2-core CPU
    assert out.meta["trim"]["short_rods"] == 0 and out.meta["trim"]["repaired_faces"] == 0
