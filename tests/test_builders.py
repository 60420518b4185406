"""Tests of the case-study surface builders (Warp CPU device)."""

import math

import numpy as np
import pytest
from warpgrid.scenes.builders import BUILDERS, build, plane, roof, sphere_cap

from warpgrid.surface import Surface


def euler(surface):
    f = surface.faces.astype(np.int64)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    return len(surface.vertices) - len(edges) + len(f)


@pytest.fixture(scope="module")
def daxing():
    return roof()


def test_roof_shape(daxing):
    a, b, rise = 20.0, 13.0, 4.0
    assert isinstance(daxing, Surface) and daxing.name == "roof"
    assert np.allclose(daxing.bounds, [[-a, -b, 0.0], [a, b, rise]], atol=1e-9)
    assert len(daxing.boundary_loops) == 1 and euler(daxing) == 1
    loop = daxing.boundary_loops[0]
    assert np.abs(loop[:, 2]).max() < 1e-9
    assert np.allclose((loop[:, 0] / a) ** 2 + (loop[:, 1] / b) ** 2, 1.0)
    assert math.pi * a * b < daxing.area < 1.2 * math.pi * a * b
    assert np.all(daxing.vertex_normals[:, 2] > 0)
    assert np.allclose(daxing.frame_at([0.0, 0.0, 10.0])[0], [0, 0, rise])


def test_roof_chord_error(daxing):
    a, b, rise, s = 20.0, 13.0, 4.0, 0.6
    rng = np.random.default_rng(0)
    u, v = np.sqrt(rng.uniform(0, 1, 2000)), rng.uniform(0, 2 * np.pi, 2000)
    c = math.sqrt(1 - s * s)
    exact = np.stack(
        [a * u * np.cos(v), b * u * np.sin(v), rise * (np.sqrt(1 - (s * u) ** 2) - c) / (1 - c)], axis=1
    )
    _, dist, _ = daxing.closest_point(exact)
    assert dist.max() < 0.005


def test_roof_parameters():
    r = roof(a=10.0, b=5.0, rise=2.0, chord_tol=0.02)
    assert np.allclose(r.bounds, [[-10, -5, 0], [10, 5, 2]], atol=1e-9)
    with pytest.raises(ValueError, match="cap"):
        roof(cap=1.0)
    with pytest.raises(ValueError, match="rise must be > 0"):
        roof(rise=0.0)


def test_plane_and_sphere_cap():
    p = plane(size=(10.0, 4.0))
    assert p.area == pytest.approx(40.0) and len(p.boundary_loops) == 1
    assert np.allclose(p.bounds, [[-5, -2, 0], [5, 2, 0]])
    cap = sphere_cap(radius=30.0, footprint_radius=15.0)
    assert len(cap.boundary_loops) == 1 and euler(cap) == 1
    assert cap.bounds[1, 2] == pytest.approx(30.0 - math.sqrt(30.0**2 - 15.0**2))
    height = 30.0 - math.sqrt(30.0**2 - 15.0**2)
    assert cap.area == pytest.approx(2 * math.pi * 30.0 * height, rel=1e-3)
    assert cap.mean_curvature(np.array([[0, 0, 5.0], [10, 0, 2.0]])) == pytest.approx(1 / 30, rel=0.02)
    with pytest.raises(ValueError, match="footprint_radius"):
        sphere_cap(radius=5.0, footprint_radius=6.0)


def test_build_by_name():
    assert set(BUILDERS) >= {"roof", "plane", "sphere_cap"}
    s = build("plane", size=[6.0, 6.0])
    assert s.area == pytest.approx(36.0)
    with pytest.raises(ValueError, match="nope") as err:
        build("nope")
    for known in ("plane", "roof", "sphere_cap"):
        assert known in str(err.value)
    with pytest.raises(ValueError, match="bogus") as err:
        build("roof", bogus=1)
    assert "chord_tol" in str(err.value) and "rise" in str(err.value)
