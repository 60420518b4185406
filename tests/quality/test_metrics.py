"""evaluate() and the metrics wrappers on grids whose figures are known by hand or by numpy."""

import json
from types import SimpleNamespace

import meshes
import numpy as np
import pytest

from warpgrid.quality import QualityReport, evaluate, metrics

R = 2.0


# ---- stand-ins ----------------------------------------------------------------------------------


def hex_patch(n, side=R):
    """Hex patch of radius n, side ``side`` [m] (default R)."""
    return meshes.hex_patch(n, side)


def quad_patch(m, side=1.0):
    """(m + 1) x (m + 1) nodes on [0, m side]^2: (nodes, rods, quads)."""
    i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
    nodes = np.stack([side * i.ravel(), side * j.ravel(), np.zeros(i.size)], axis=1).astype(float)
    node = (i * (m + 1) + j).astype(np.int64)
    rods = np.concatenate([
        np.stack([node[:-1, :].ravel(), node[1:, :].ravel()], axis=1),
        np.stack([node[:, :-1].ravel(), node[:, 1:].ravel()], axis=1),
    ])
    quads = np.stack([node[:-1, :-1], node[1:, :-1], node[1:, 1:], node[:-1, 1:]], axis=-1).reshape(-1, 4)
    return nodes, rods, quads


def make_grid(nodes, rods, faces, R=R, **extra):
    return SimpleNamespace(nodes=nodes, rods=rods, faces=faces, R=R,
                           rod_rest=extra.pop("rod_rest", np.full(len(rods), R)), **extra)


class SquarePlane:
    """The plane z = 0 trimmed to the square [lo, hi]^2."""

    def __init__(self, lo, hi):
        self.lo, self.hi = lo, hi

    def distance_to_boundary(self, points):
        x, y = points[:, 0], points[:, 1]
        inside = np.minimum.reduce([x - self.lo, self.hi - x, y - self.lo, self.hi - y])
        outside = np.linalg.norm(np.clip(points[:, :2], self.lo, self.hi) - points[:, :2], axis=1)
        return np.where(inside >= 0, inside, outside)

    def closest_point(self, points):
        closest = points.copy()
        closest[:, :2] = np.clip(points[:, :2], self.lo, self.hi)
        closest[:, 2] = 0.0
        return closest, np.linalg.norm(points - closest, axis=1), np.zeros(len(points), dtype=np.int64)


class ClosedPlane(SquarePlane):
    """A surface without boundary: distance_to_boundary is inf everywhere."""

    def __init__(self):
        super().__init__(-np.inf, np.inf)

    def distance_to_boundary(self, points):
        return np.full(len(points), np.inf)


def np_shares(lengths, rest, tolerances=(0.01, 0.03, 0.05, 0.08)):
    return {mu: float(np.mean(np.abs(lengths - rest) <= mu)) for mu in tolerances}


# ---- a perfect lattice --------------------------------------------------------------------------


def test_perfect_hex_patch_is_perfect():
    nodes, rods, tris = hex_patch(4)
    report = evaluate(make_grid(nodes, rods, tris), device="cpu")
    for fig in (report.full, report.interior):
        assert fig.rod_mean == pytest.approx(R, abs=1e-12)
        assert fig.alpha_prime == pytest.approx(0.0, abs=1e-12)
        assert fig.qt_mean == pytest.approx(1.0, abs=1e-12)
        assert fig.qt_std == pytest.approx(0.0, abs=1e-12)
        assert fig.qq_mean is None and fig.planarity_mean is None
        assert fig.tolerance_shares == {0.01: 1.0, 0.03: 1.0, 0.05: 1.0, 0.08: 1.0}
        assert fig.regular_valence == 6
        assert fig.regular_valence_share == 1.0
    assert report.face_kind == "triangle"
    assert report.interior_reference == "grid"
    assert report.max_surface_distance is None
    # hex of radius n: 3n(n+1)+1 nodes, 3n(3n+1) rods, 6n^2 triangles
    assert (report.full.nodes, report.full.rods, report.full.faces) == (61, 156, 96)
    assert report.full.total_rod_length == pytest.approx(156 * R)
    # grid boundary = ring 4; ring 3 lies R sqrt(3)/2 < R from it, so the interior is the hex of radius 2
    assert (report.interior.nodes, report.interior.rods, report.interior.faces) == (19, 42, 24)


def test_perturbed_hex_patch_matches_numpy():
    nodes, rods, tris = hex_patch(5)
    rng = np.random.default_rng(3)
    nodes = nodes + rng.normal(0.0, 0.02, nodes.shape)
    # size control: each rod's own target, so the shares are against rod_rest, not R
    rest = R * (1.0 + 0.01 * rng.integers(0, 3, len(rods)))
    report = evaluate(make_grid(nodes, rods, tris, rod_rest=rest))

    lengths = np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)
    assert report.full.alpha_l == pytest.approx(np.std(lengths), rel=1e-12)
    assert report.full.alpha_prime == pytest.approx(np.std(lengths) / np.mean(lengths), rel=1e-12)
    assert report.full.rod_min == pytest.approx(lengths.min(), rel=1e-14)
    assert report.full.rod_max == pytest.approx(lengths.max(), rel=1e-14)
    assert report.full.tolerance_shares == np_shares(lengths, rest)
    assert 0.0 < report.full.tolerance_shares[0.01] < report.full.tolerance_shares[0.08] < 1.0

    a, b, c = (nodes[tris[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    qt = 4 * np.sqrt(3) * area / (((b - a) ** 2).sum(1) + ((c - b) ** 2).sum(1) + ((a - c) ** 2).sum(1))
    assert report.full.qt_mean == pytest.approx(qt.mean(), rel=1e-12)
    assert report.full.qt_std == pytest.approx(qt.std(), rel=1e-10)

    np.testing.assert_allclose(metrics.rod_lengths(make_grid(nodes, rods, tris)), lengths, rtol=1e-14)
    np.testing.assert_allclose(metrics.triangle_quality(nodes, tris)[1], qt, rtol=1e-12)


# ---- quad grids and the interior ----------------------------------------------------------------


def test_unit_square_quad_grid():
    nodes, rods, quads = quad_patch(6)
    report = evaluate(make_grid(nodes, rods, quads, R=1.0))
    assert report.face_kind == "quad"
    for fig in (report.full, report.interior):
        assert fig.qq_mean == pytest.approx(1.0, abs=1e-12)
        assert fig.qq_std == pytest.approx(0.0, abs=1e-12)
        assert fig.planarity_max == 0.0
        assert fig.qt_mean is None
        assert fig.regular_valence == 4
        assert fig.regular_valence_share == 1.0
    assert "Qt" not in report.table()
    qq, planarity = metrics.quad_quality(nodes, quads)
    np.testing.assert_allclose(qq, 1.0, atol=1e-12)


def test_interior_against_a_square_boundary():
    # 7 x 7 nodes on [0, 6]^2, R = 1, surface boundary the square [0, 6]^2 (by hand): the nodes at
    # least 1 from it are x, y in 1..5, so 4 x 4 interior faces, 2 * 5 * 4 rods, 5 x 5 nodes.
    nodes, rods, quads = quad_patch(6)
    grid = make_grid(nodes, rods, quads, R=1.0)
    report = evaluate(grid, SquarePlane(0.0, 6.0))
    assert report.interior_reference == "surface"
    assert (report.full.nodes, report.full.rods, report.full.faces) == (49, 84, 36)
    assert (report.interior.nodes, report.interior.rods, report.interior.faces) == (25, 40, 16)

    # a boundary 0.5 further out and R = 1.2: x - (-0.5) >= 1.2 and 6.5 - x >= 1.2 keep x in 1..5 too
    same = evaluate(grid, SquarePlane(-0.5, 6.5), R=1.2)
    assert (same.interior.nodes, same.interior.rods, same.interior.faces) == (25, 40, 16)

    # a boundary 0.5 further in: x in 2..4, 2 x 2 faces, 12 rods, 9 nodes
    inner = evaluate(grid, SquarePlane(0.5, 5.5))
    assert (inner.interior.nodes, inner.interior.rods, inner.interior.faces) == (9, 12, 4)

    # without a surface the grid's own boundary, the square outline, gives the same interior
    own = evaluate(grid)
    assert own.interior_reference == "grid"
    assert (own.interior.nodes, own.interior.rods, own.interior.faces) == (25, 40, 16)

    # a surface without boundary: every face is interior, but nodes on the grid's open boundary are not
    closed = evaluate(grid, ClosedPlane())
    assert (closed.interior.nodes, closed.interior.rods, closed.interior.faces) == (25, 84, 36)


def test_interior_leaves_out_a_distorted_boundary_ring():
    # the paper's parentheses: distort only the outer ring; the interior figures stay perfect
    nodes, rods, quads = quad_patch(6)
    rng = np.random.default_rng(5)
    outer = (nodes[:, 0] == 0) | (nodes[:, 0] == 6) | (nodes[:, 1] == 0) | (nodes[:, 1] == 6)
    nodes[outer, :2] += rng.uniform(-0.2, 0.2, (outer.sum(), 2))
    # the outer ring stays within 0.2 of the boundary [0, 6]^2, so no interior face touches it
    report = evaluate(make_grid(nodes, rods, quads, R=1.0), SquarePlane(0.0, 6.0))
    assert report.interior.faces == 16
    assert report.full.alpha_prime > 0.01
    assert report.interior.alpha_prime == pytest.approx(0.0, abs=1e-12)
    assert report.interior.qq_mean == pytest.approx(1.0, abs=1e-12)
    assert report.interior.tolerance_shares[0.01] == 1.0
    assert report.full.tolerance_shares[0.01] < 1.0


def test_triangle_grid_interior_against_a_square_boundary():
    nodes, rods, tris = hex_patch(4)
    surface = SquarePlane(-5.0, 5.0)
    report = evaluate(make_grid(nodes, rods, tris), surface)
    d = surface.distance_to_boundary(nodes)
    far = d >= R
    faces = far[tris].all(axis=1)
    assert report.interior.faces == faces.sum()
    inner_nodes = np.unique(tris[faces])
    # hex patch radius 4 spans |x| <= 8: the square cuts it, and the kept nodes are inside |x|,|y| <= 3
    assert np.all(np.abs(nodes[inner_nodes, :2]) <= 3.0 + 1e-12)
    assert report.interior.regular_valence_share == 1.0


# ---- surface distance, boundary rods, no faces --------------------------------------------------


def test_max_surface_distance_and_boundary_rods():
    nodes, rods, quads = quad_patch(4)
    rng = np.random.default_rng(11)
    nodes[:, 2] = rng.uniform(-0.05, 0.05, len(nodes))
    flagged = np.zeros(len(rods), dtype=bool)
    flagged[[0, 3, 7]] = True
    grid = make_grid(nodes, rods, quads, R=1.0, boundary_rods=flagged)
    report = evaluate(grid, SquarePlane(0.0, 4.0))
    assert report.max_surface_distance == pytest.approx(np.abs(nodes[:, 2]).max(), abs=1e-15)
    lengths = np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)
    assert report.boundary_rods == 3
    assert report.boundary_rod_min == pytest.approx(lengths[flagged].min(), rel=1e-14)
    assert report.boundary_rod_max == pytest.approx(lengths[flagged].max(), rel=1e-14)
    assert report.full.planarity_max > 0.0
    assert "boundary rods | 3" in report.table()


def test_grid_without_faces_or_boundary_rods_attribute():
    nodes = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0.0]])
    rods = np.array([[0, 1], [1, 2]])
    grid = SimpleNamespace(nodes=nodes, rods=rods, faces=np.zeros((0, 3), np.int64), R=R)
    report = evaluate(grid)
    assert report.face_kind is None
    assert report.full.qt_mean is None and report.full.qq_mean is None
    assert report.full.regular_valence_share is None
    assert report.full.rod_mean == pytest.approx(R)
    assert report.boundary_rods == 0
    assert report.interior.rods == 2  # no open boundary: everything is interior
    json.dumps(report.as_dict())


def test_works_with_the_package_grid():
    grid_module = pytest.importorskip("warpgrid.grid")
    nodes, rods, tris = hex_patch(2)
    report = evaluate(grid_module.Grid(nodes=nodes, rods=rods, faces=tris, R=R))
    assert report.full.qt_mean == pytest.approx(1.0)


# ---- output -------------------------------------------------------------------------------------


def test_table_contains_the_numbers():
    nodes, rods, tris = hex_patch(4)
    nodes = nodes + np.random.default_rng(2).normal(0.0, 0.02, nodes.shape)
    report = evaluate(make_grid(nodes, rods, tris), SquarePlane(-9.0, 9.0))
    table = report.table()
    assert str(report) == table
    assert table.splitlines()[0].startswith("| R = 2 m | full | interior")
    assert f"| mean rod length (m) | {report.full.rod_mean:.3f} | {report.interior.rod_mean:.3f} |" in table
    alpha = f"| {report.full.alpha_prime:.4f} | {report.interior.alpha_prime:.4f} |"
    assert "| equivalent std alpha' " + alpha in table
    assert f"| Qt mean | {report.full.qt_mean:.4f} | {report.interior.qt_mean:.4f} |" in table
    share = report.full.tolerance_shares[0.03]
    assert f"| rods within mu = 0.03 m | {100 * share:.1f}% |" in table
    assert "| nodes of valence 6 | 100.0% | 100.0% |" in table
    assert "max node-surface distance (m)" in table
    assert "Qq" not in table


def test_as_dict_is_plain_json():
    nodes, rods, quads = quad_patch(3)
    report = evaluate(make_grid(nodes, rods, quads, R=1.0), SquarePlane(0.0, 3.0))
    data = report.as_dict()

    def plain(value):
        if isinstance(value, dict):
            return all(isinstance(k, (str, float)) and plain(v) for k, v in value.items())
        if isinstance(value, list):
            return all(plain(v) for v in value)
        return value is None or type(value) in (bool, int, float, str)

    assert plain(data)
    assert json.loads(json.dumps(data))["full"]["qq_mean"] == pytest.approx(1.0)
    assert data["interior"]["tolerance_shares"][0.01] == 1.0
    assert isinstance(report, QualityReport)


# ---- bad inputs ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(R=0.0), "R must be"),
        (dict(R=-1.0), "R must be"),
        (dict(R=None), "R is missing"),
        (dict(nodes=np.zeros((4, 2))), "nodes must have shape"),
        (dict(nodes=np.full((4, 3), np.nan)), "non-finite"),
        (dict(rods=np.array([[0, 4]])), "rods index nodes outside"),
        (dict(rods=np.array([[-1, 0]])), "rods index nodes outside"),
        (dict(rods=np.array([[0, 1, 2]])), "rods must have shape"),
        (dict(faces=np.array([[0, 1, 2, 3, 0]])), "faces must have shape"),
        (dict(faces=np.array([[0, 1, 7]])), "faces index nodes outside"),
        (dict(faces=np.zeros((0, 5), np.int64)), "faces must have shape"),
        (dict(rod_rest=np.ones(3)), "rod_rest must have shape"),
    ],
)
def test_bad_inputs_raise(change, message):
    nodes, rods, quads = quad_patch(1)
    grid = make_grid(nodes, rods, quads, R=1.0)
    for key, value in change.items():
        setattr(grid, key, value)
    with pytest.raises(ValueError, match=message):
        evaluate(grid)


def test_bad_evaluate_arguments_raise():
    nodes, rods, quads = quad_patch(1)
    grid = make_grid(nodes, rods, quads, R=1.0)
    with pytest.raises(ValueError, match="R must be"):
        evaluate(grid, R=0.0)
    with pytest.raises(ValueError, match="tolerances"):
        evaluate(grid, tolerances=(-0.01,))
    with pytest.raises(ValueError, match="tris must have shape"):
        metrics.triangle_quality(nodes, quads)
    with pytest.raises(ValueError, match="quads must have shape"):
        metrics.quad_quality(nodes, quads[:, :3])
