"""Unit vectors and tangent frames (warpgrid.geometry.vectors)."""

import numpy as np

from warpgrid.geometry.vectors import cross, norms, tangent_frame, unit


def test_unit_scales_to_length_one_and_keeps_zero():
    a = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, -2.0, 0.0]])
    np.testing.assert_allclose(unit(a), [[0.6, 0.8, 0.0], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    np.testing.assert_allclose(unit([0.0, 0.0, 5.0]), [0.0, 0.0, 1.0])


def test_tangent_frame_is_right_handed_and_orthonormal_for_one_and_many():
    rng = np.random.default_rng(0)
    n = unit(rng.normal(size=(500, 3)))
    n[:3] = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # helper axis switches at |n_x| >= 0.9
    e1, e2 = tangent_frame(n)
    for a, b in ((e1, e2), (e1, n), (e2, n)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(e1, axis=1), 1.0)
    np.testing.assert_allclose(np.cross(e1, e2), n, atol=1e-12)  # (e1, e2, n) right-handed
    one = tangent_frame(n[7])
    np.testing.assert_allclose(one[0], e1[7], atol=1e-15)
    np.testing.assert_allclose(one[1], e2[7], atol=1e-15)
    np.testing.assert_allclose(tangent_frame([0.0, 0.0, 1.0])[0], [0.0, 1.0, 0.0])  # z x x


def test_norms_are_numpys_norms_bit_for_bit():
    # the same squares added in the same order: equal to the last bit, at every scale and shape
    rng = np.random.default_rng(2)
    for scale in (1e-6, 1.0, 1e3, 1e9):
        for shape in ((1000, 3), (7, 41, 3), (0, 3)):
            a = rng.normal(size=shape) * scale * rng.lognormal(size=shape)
            assert np.array_equal(norms(a), np.linalg.norm(a, axis=-1))


def test_cross_is_numpys_cross_bit_for_bit():
    rng = np.random.default_rng(3)
    for shape_a, shape_b in (((500, 3), (500, 3)), ((20, 4, 3), (20, 4, 3)), ((7, 3), (3,)), ((0, 3), (0, 3))):
        a, b = rng.normal(size=shape_a) * 1e3, rng.normal(size=shape_b)
        assert np.array_equal(cross(a, b), np.cross(a, b))
