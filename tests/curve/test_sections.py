"""Vertical plane sections of a surface as base curves (warpgrid.curve.sections)."""

import math

import numpy as np
import pytest
import trimesh
from polylines import polyline_distance
from warpgrid.scenes import builders

from warpgrid.curve import Curve, crossing
from warpgrid.surface import Surface


@pytest.mark.parametrize("angle", [60.0, 90.0])
def test_plane_sections_on_plane(angle):
    surface = builders.plane(size=(40.0, 30.0))
    point = np.array([2.0, 1.0, 0.0])
    c1, c2 = Curve.plane_sections(surface, point, angle=angle)
    a = math.radians(angle)
    for c, heading, length in (
        (c1, (1, 0, 0), 40.0),
        (c2, (math.cos(a), math.sin(a), 0), 30.0 / math.sin(a)),
    ):
        assert c.length == pytest.approx(length, rel=1e-12)
        direction = (c.points[-1] - c.points[0]) / c.length  # straight, and oriented along the heading
        np.testing.assert_allclose(direction, heading, atol=1e-12)
        assert polyline_distance(point[None], c.points)[0] < 1e-12
    got, _, _ = crossing(c1, c2, tolerance=1e-9)
    np.testing.assert_allclose(got, point, atol=1e-12)


def test_plane_sections_on_roof():
    surface = builders.roof()
    point = surface.closest_point(np.array([3.0, 2.0, 10.0]))[0]
    c1, c2 = Curve.plane_sections(surface, point, angle=60.0, direction=20.0)
    for c, heading in ((c1, 20.0), (c2, 80.0)):
        assert surface.closest_point(c.points)[1].max() < 1e-5  # float32 closest-point queries
        assert surface.distance_to_boundary(c.points[[0, -1]]).max() < 1e-9
        h = math.radians(heading)
        k = np.argmin(np.linalg.norm(c.points - point, axis=1))
        assert c.tangent_at(c.arc[k]) @ (math.cos(h), math.sin(h), 0) > 0.5  # oriented along the heading
        normal = (-math.sin(h), math.cos(h), 0)
        assert np.abs((c.points - point) @ normal).max() < 1e-9  # in the vertical plane
    got, _, _ = crossing(c1, c2, tolerance=1e-6)
    np.testing.assert_allclose(got, point, atol=1e-6)


def test_plane_sections_closed_loop_cut_farthest():
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=5.0))
    assert not sphere.boundary_loops
    point = sphere.closest_point(np.array([0.3, 0.2, 10.0]))[0]
    c1, _ = Curve.plane_sections(sphere, point)
    np.testing.assert_array_equal(c1.points[0], c1.points[-1])  # closed, cut at its farthest vertex
    gap = np.linalg.norm(c1.points - point, axis=1)
    assert gap[0] == gap.max()
    assert c1.length == pytest.approx(2 * math.pi * 5, rel=1e-2)
    k = np.argmin(gap)
    assert c1.tangent_at(c1.arc[k])[0] > 0.9  # runs along +x at the point


def test_plane_sections_errors():
    surface = builders.plane(size=(10.0, 10.0))
    for angle in (0.0, 180.0, -30.0):
        with pytest.raises(ValueError, match=r"angle must lie in \(0, 180\)"):
            Curve.plane_sections(surface, (0, 0, 0), angle=angle)
    with pytest.raises(ValueError, match="misses the surface"):
        Curve.plane_sections(surface, (0, 50, 0))
