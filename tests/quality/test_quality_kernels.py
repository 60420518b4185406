"""The quality kernels against plain numpy references and hand-computed cases, on the CPU device."""

import numpy as np
import pytest
import warp as wp
from warpgrid.kernels import quality as qk

DEVICE = "cpu"


# ---- numpy references ---------------------------------------------------------------------------


def np_rod_lengths(points, rods):
    return np.linalg.norm(points[rods[:, 1]] - points[rods[:, 0]], axis=1)


def np_triangle_quality(points, tris):
    a, b, c = (points[tris[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    squares = ((b - a) ** 2).sum(1) + ((c - b) ** 2).sum(1) + ((a - c) ** 2).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        qt = np.where(squares > 0, 4.0 * np.sqrt(3.0) * area / squares, 0.0)
    return area, qt


def np_quad_quality(points, quads):
    """Eq. 14 as written, with a corner triangle folded against the quad's vector area counted 0."""
    a, b, c, d = (points[quads[:, k]] for k in range(4))
    normal = np.cross(c - a, d - b)

    def corner(p, q, r):
        cr = np.cross(q - p, r - p)
        return np.where((cr * normal).sum(1) > 0, 0.5 * np.linalg.norm(cr, axis=1), 0.0)

    s_abc, s_bcd, s_cda, s_abd = corner(a, b, c), corner(b, c, d), corner(c, d, a), corner(a, b, d)
    ab2, bc2 = ((b - a) ** 2).sum(1), ((c - b) ** 2).sum(1)
    cd2, ad2 = ((d - c) ** 2).sum(1), ((d - a) ** 2).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        qq = 4.0 * ((s_abc * s_bcd) / ((ab2 + ad2) * (ab2 + bc2))) ** 0.25 * (
            (s_cda * s_abd) / ((bc2 + cd2) * (cd2 + ad2))
        ) ** 0.25
    qq = np.nan_to_num(qq)

    mean_side = 0.25 * (np.sqrt(ab2) + np.sqrt(bc2) + np.sqrt(cd2) + np.sqrt(ad2))
    n_len = np.linalg.norm(normal, axis=1)
    line_distance = np.abs((normal * (b - a)).sum(1)) / np.where(n_len > 0, n_len, 1.0)
    planarity = np.where(n_len > 1e-12 * mean_side**2, line_distance / mean_side, 0.0)
    return qq, planarity


def np_point_edge_distance(points, edges):
    a, b = points[edges[:, 0]][None], points[edges[:, 1]][None]
    p = points[:, None]
    ab = b - a
    ab2 = (ab**2).sum(-1)
    # a zero-length edge is its one point: t = 0
    t = np.clip(((p - a) * ab).sum(-1) / np.where(ab2 > 0, ab2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=1)


# ---- launch helpers -----------------------------------------------------------------------------


def launch(kernel, points, index, index_type, outputs, extra=()):
    pts = wp.array(points, dtype=wp.vec3d, device=DEVICE)
    idx = wp.array(index.astype(np.int32), dtype=index_type, device=DEVICE)
    outs = [wp.zeros(n, dtype=wp.float64, device=DEVICE) for n in outputs]
    dim = outputs[0]
    wp.launch(kernel, dim=dim, inputs=[pts, idx, *extra], outputs=outs, device=DEVICE)
    return [o.numpy().copy() for o in outs]


def rod_lengths(points, rods):
    return launch(qk.rod_length_kernel, np.asarray(points, float), np.asarray(rods), wp.vec2i, [len(rods)])[0]


def triangle_quality(points, tris):
    """(area, Qt), the order of the numpy reference."""
    tris = np.asarray(tris)
    qt, area = launch(qk.face_quality_kernel, np.asarray(points, float), tris, wp.int32, [len(tris)] * 2)
    return area, qt


def quad_quality(points, quads):
    """(Qq, planarity)."""
    quads = np.asarray(quads)
    return launch(qk.face_quality_kernel, np.asarray(points, float), quads, wp.int32, [len(quads)] * 2)


@pytest.fixture
def rng():
    return np.random.default_rng(7)


# ---- against numpy, random inputs ---------------------------------------------------------------


def test_rod_length_matches_numpy(rng):
    points = rng.uniform(-3.0, 3.0, (40, 3))
    rods = rng.integers(0, 40, (30, 2))
    np.testing.assert_allclose(rod_lengths(points, rods), np_rod_lengths(points, rods), rtol=1e-14)


def test_triangle_quality_matches_numpy(rng):
    points = rng.uniform(-3.0, 3.0, (40, 3))
    tris = np.array([rng.choice(40, 3, replace=False) for _ in range(30)])
    area, qt = triangle_quality(points, tris)
    ref_area, ref_qt = np_triangle_quality(points, tris)
    np.testing.assert_allclose(area, ref_area, rtol=1e-12)
    np.testing.assert_allclose(qt, ref_qt, rtol=1e-12)
    assert np.all((qt > 0.0) & (qt <= 1.0))


def test_quad_quality_matches_numpy_random_quads(rng):
    # random quads in space: many are folded (Qq 0), which exercises the fold rule too
    points = rng.uniform(-3.0, 3.0, (40, 3))
    quads = np.array([rng.choice(40, 4, replace=False) for _ in range(30)])
    qq, planarity = quad_quality(points, quads)
    ref_qq, ref_planarity = np_quad_quality(points, quads)
    np.testing.assert_allclose(qq, ref_qq, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(planarity, ref_planarity, rtol=1e-12, atol=1e-15)


def test_quad_quality_matches_numpy_jittered_squares(rng):
    # 30 unit squares jittered by 0.15 in x, y, z: unfolded, non-planar, Qq strictly between 0 and 1
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    points = (corners[None] + rng.normal(0.0, 0.15, (30, 4, 3))).reshape(-1, 3)
    quads = np.arange(120).reshape(30, 4)
    qq, planarity = quad_quality(points, quads)
    ref_qq, ref_planarity = np_quad_quality(points, quads)
    np.testing.assert_allclose(qq, ref_qq, rtol=1e-12)
    np.testing.assert_allclose(planarity, ref_planarity, rtol=1e-12)
    assert np.all((qq > 0.5) & (qq < 1.0))
    assert np.all(planarity > 0.0)


def test_point_edge_distance_matches_numpy(rng):
    points = rng.uniform(-3.0, 3.0, (40, 3))
    edges = rng.integers(0, 40, (30, 2))
    dist = launch(qk.point_edge_distance_kernel, points, edges, wp.vec2i, [40], extra=(len(edges),))[0]
    np.testing.assert_allclose(dist, np_point_edge_distance(points, edges), rtol=1e-12, atol=1e-15)


# ---- hand cases ---------------------------------------------------------------------------------


def test_rod_length_hand_3_4_5():
    assert rod_lengths([[0, 0, 0], [3, 4, 0]], [[0, 1]])[0] == 5.0


def test_equilateral_triangle_scores_one():
    h = np.sqrt(3.0) / 2.0
    area, qt = triangle_quality([[0, 0, 0], [2, 0, 0], [1, 2 * h, 0]], [[0, 1, 2]])
    assert area[0] == pytest.approx(np.sqrt(3.0))
    assert qt[0] == pytest.approx(1.0, abs=1e-15)


def test_right_isosceles_triangle_scores_sqrt3_over_2():
    # A = 1/2, l^2 sum = 1 + 1 + 2: Qt = 4 sqrt(3) / 2 / 4 = sqrt(3) / 2
    _, qt = triangle_quality([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert qt[0] == pytest.approx(np.sqrt(3.0) / 2.0, abs=1e-15)


def test_degenerate_triangles_score_zero():
    points = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
    area, qt = triangle_quality(points, [[0, 1, 2], [0, 0, 0]])  # collinear; coincident
    np.testing.assert_array_equal(area, [0.0, 0.0])
    np.testing.assert_array_equal(qt, [0.0, 0.0])


UNIT_SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


def test_unit_square_scores_one_and_is_planar():
    qq, planarity = quad_quality(UNIT_SQUARE, [[0, 1, 2, 3]])
    assert qq[0] == pytest.approx(1.0, abs=1e-15)
    assert planarity[0] == 0.0


def test_square_scores_one_whatever_the_start_corner_and_orientation():
    quads = [[1, 2, 3, 0], [3, 2, 1, 0]]
    qq, _ = quad_quality(UNIT_SQUARE, quads)
    np.testing.assert_allclose(qq, [1.0, 1.0], atol=1e-15)


def test_rectangle_scores_2ab_over_a2_plus_b2():
    qq, planarity = quad_quality([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    assert qq[0] == pytest.approx(2 * 2 * 1 / (4 + 1), abs=1e-15)
    assert planarity[0] == 0.0


def test_non_planar_quad_known_planarity():
    # A and C lifted by 1: diagonal AC runs at z = 1, BD at z = 0, so they are 1 apart; every side
    # is sqrt(2). Each corner triangle is equilateral with side sqrt(2): Qq = sqrt(3) / 2.
    points = [[0, 0, 1], [1, 0, 0], [1, 1, 1], [0, 1, 0]]
    qq, planarity = quad_quality(points, [[0, 1, 2, 3]])
    assert planarity[0] == pytest.approx(1.0 / np.sqrt(2.0), abs=1e-15)
    assert qq[0] == pytest.approx(np.sqrt(3.0) / 2.0, abs=1e-15)


def test_degenerate_quad_scores_zero():
    points = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]
    qq, planarity = quad_quality(points, [[0, 1, 2, 3], [0, 1, 1, 0]])
    np.testing.assert_array_equal(qq, [0.0, 0.0])
    np.testing.assert_array_equal(planarity, [0.0, 0.0])


def test_folded_quads_score_zero():
    dart = [[0, 0, 0], [2, 0, 0], [0.5, 0.5, 0], [0, 2, 0]]  # C pushed in past diagonal BD
    bow_tie = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]  # sides AB and CD cross
    qq, _ = quad_quality(dart + bow_tie, [[0, 1, 2, 3], [4, 5, 6, 7]])
    np.testing.assert_array_equal(qq, [0.0, 0.0])


def test_point_edge_distance_hand_and_no_edges():
    points = np.array([[0, 0, 0], [4, 0, 0], [2, 3, 0], [-1, -1, 0]], dtype=float)
    dist = launch(qk.point_edge_distance_kernel, points, np.array([[0, 1]]), wp.vec2i, [4], extra=(1,))[0]
    np.testing.assert_allclose(dist, [0.0, 0.0, 3.0, np.sqrt(2.0)])
    none = launch(qk.point_edge_distance_kernel, points, np.zeros((1, 2)), wp.vec2i, [4], extra=(0,))[0]
    assert np.all(none >= 1e300)
