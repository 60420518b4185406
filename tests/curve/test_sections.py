"""Plane sections of a surface as base curves, vertical and normal (warpgrid.curve.sections)."""

import math

import numpy as np
import pytest
import trimesh
from polylines import polyline_distance
from warpgrid.scenes import builders

from warpgrid.curve import Curve, crossing
from warpgrid.curve.sections import _mesh_plane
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


def test_normal_sections_of_an_overhang_follow_its_arc_and_its_length():
    """On a cylinder-like shell curling past the vertical, the normal sections through a point on
    its overhanging side are its circular section and its straight generator (a vertical plane
    would cut the curl obliquely)."""
    shell = builders.overhang(taper=0.0, chord_tol=0.002)
    point = shell.closest_point(np.array([1.0, 7.0, 14.0]))[0]
    along, around = Curve.plane_sections(shell, point, planes="normal")
    centre = np.array([0.0, 9.0 * math.cos(math.radians(30.0))])  # (y, z) of the sections' circle
    radius = np.linalg.norm(around.points[:, 1:] - centre, axis=1)
    np.testing.assert_allclose(radius, 9.0, atol=2e-3)
    assert np.ptp(around.points[:, 0]) < 1e-6  # in the plane x = const
    assert around.length == pytest.approx(9.0 * math.radians(225.0 - 30.0), rel=1e-3)
    assert np.ptp(along.points[:, 1:], axis=0).max() < 1e-6 and along.length == pytest.approx(36.0, rel=1e-9)
    _, normal, x_axis, y_axis = shell.frame_at(point)
    heading = math.cos(math.radians(30.0)) * x_axis + math.sin(math.radians(30.0)) * y_axis
    oblique, _ = Curve.plane_sections(shell, point, direction=30.0, planes="normal")
    off_plane = np.cross(heading, normal)
    assert np.abs((oblique.points - point) @ off_plane).max() < 1e-5  # the plane holds the normal
    vertical, _ = Curve.plane_sections(shell, point, direction=30.0)
    assert np.abs((vertical.points - point) @ off_plane).max() > 1.0  # a vertical plane does not


def test_plane_sections_unknown_planes():
    with pytest.raises(ValueError, match="planes must be one of"):
        Curve.plane_sections(builders.plane(size=(10.0, 10.0)), (0, 0, 0), planes="tilted")


def test_mesh_plane_on_the_cut_faces_only_equals_trimesh_on_every_face():
    """The same segments in the same order, also where the plane runs through vertices and along
    edges (a plane grid cut at its vertex rows) or meets no face."""
    rng = np.random.default_rng(5)
    for surface in (builders.roof(), builders.plane(), builders.overhang()):
        mesh = surface.mesh
        v = surface.vertices
        planes = [(np.array([1.0, 0.0, 0.0]), v[len(v) // 2]), (np.array([0.0, 0.0, 1.0]), v[0]),
                  (np.array([0.0, 0.0, 1.0]), v.max(axis=0) + 1.0)]
        planes += [(n / np.linalg.norm(n), v.mean(axis=0)) for n in rng.normal(size=(4, 3))]
        for normal, origin in planes:
            want = trimesh.intersections.mesh_plane(mesh, normal, origin)
            got = _mesh_plane(mesh, normal, origin)
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)
