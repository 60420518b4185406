"""Tests of the case-study surface builders (Warp CPU device)."""

import math

import numpy as np
import pytest
import trimesh
from warpgrid.scenes.builders import (
    BUILDERS,
    admirant,
    build,
    parabolic,
    plane,
    random_surface,
    roof,
    sphere_cap,
)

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


# ---------------------------------------------------------------------- the CBPM case studies (paper 4.2)


def convex_hull_area(p):
    """Area of the convex hull of 2-d points (monotone chain)."""
    p = np.unique(p, axis=0)
    p = p[np.lexsort((p[:, 1], p[:, 0]))]

    def half(points):
        hull = []
        for q in points:
            while len(hull) >= 2 and (
                (hull[-1][0] - hull[-2][0]) * (q[1] - hull[-2][1])
                - (hull[-1][1] - hull[-2][1]) * (q[0] - hull[-2][0])
                <= 0
            ):
                hull.pop()
            hull.append(q)
        return hull

    hull = np.array(half(p)[:-1] + half(p[::-1])[:-1])
    x, y = hull.T
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def section_area(surface, x):
    """Area of the shell's cross-section x = const, closed along the ground (convex sections)."""
    seg = trimesh.intersections.mesh_plane(surface.mesh, [1.0, 0.0, 0.0], [x, 0.0, 0.0])
    pts = seg.reshape(-1, 3)[:, 1:]
    return convex_hull_area(pts)


def vertical_crossings(surface, x, y):
    """How many faces a vertical line through (x, y) crosses."""
    tri = surface.vertices[surface.faces][:, :, :2]
    p = np.array([x, y])
    sign = []
    for i in range(3):
        o, q = tri[:, i], tri[:, (i + 1) % 3]
        sign.append((q[:, 0] - o[:, 0]) * (p[1] - o[:, 1]) - (q[:, 1] - o[:, 1]) * (p[0] - o[:, 0]))
    sign = np.stack(sign, axis=1)
    return int(np.sum(np.all(sign > 0, axis=1) | np.all(sign < 0, axis=1)))


@pytest.fixture(scope="module")
def random_shell():
    return random_surface()


@pytest.fixture(scope="module")
def jewel():
    return admirant()


@pytest.fixture(scope="module")
def parab():
    return parabolic()


def test_builders_registered():
    assert {"random_surface", "admirant", "parabolic"} <= set(BUILDERS)
    s = build("random_surface", size=20.0, relief=2.0, seed=3, chord_tol=0.02)
    assert s.name == "random_surface" and np.allclose(s.bounds[:, :2], [[-10, -10], [10, 10]])
    for name in ("admirant", "parabolic"):
        assert build(name, chord_tol=0.05).name == name


def test_random_surface_shape(random_shell):
    s = random_shell
    assert isinstance(s, Surface) and s.name == "random_surface"
    assert np.allclose(s.bounds[:, :2], [[-20, -20], [20, 20]])
    assert s.bounds[0, 2] == pytest.approx(0.0, abs=0.02) and s.bounds[1, 2] == pytest.approx(4.0, abs=0.02)
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    assert np.all(s.vertex_normals[:, 2] > 0)
    assert s.generator.kind == "height_field" and s.generator.footprint is None
    # several bumps and dips: a free-form surface, not a single dome
    f = s.generator.height
    g = np.linspace(-20, 20, 81)
    z = f(*np.meshgrid(g, g, indexing="ij"))
    interior = z[1:-1, 1:-1]
    around = [z[1 + di : 80 + di, 1 + dj : 80 + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    peaks = np.sum(np.all([interior > a for a in around], axis=0))
    pits = np.sum(np.all([interior < a for a in around], axis=0))
    assert peaks + pits >= 2


def test_random_surface_chord_error(random_shell):
    rng = np.random.default_rng(0)
    xy = rng.uniform(-20, 20, size=(3000, 2))
    exact = np.c_[xy, random_shell.generator.height(xy[:, 0], xy[:, 1])]
    _, dist, _ = random_shell.closest_point(exact)
    assert dist.max() < 0.005


def test_random_surface_is_deterministic(random_shell):
    again = random_surface()
    assert np.array_equal(again.vertices, random_shell.vertices) and np.array_equal(
        again.faces, random_shell.faces
    )
    other = random_surface(seed=8)
    xy = np.random.default_rng(1).uniform(-20, 20, size=(200, 2))
    assert np.abs(other.generator.height(*xy.T) - random_shell.generator.height(*xy.T)).max() > 0.5
    small = random_surface(relief=1.0, seed=8, chord_tol=0.02)
    assert np.ptp(small.vertices[:, 2]) == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ValueError, match="seed"):
        random_surface(seed=1.5)


def test_admirant_shape(jewel):
    s = jewel
    assert s.name == "admirant" and s.generator.kind == "parametric"
    lo, hi = s.bounds
    assert lo[0] == pytest.approx(-20.0) and hi[0] == pytest.approx(20.0)
    assert hi[2] == pytest.approx(12.0, abs=0.01) and lo[2] == pytest.approx(0.0, abs=1e-9)
    assert hi[1] - lo[1] == pytest.approx(16.0, abs=0.5)
    # one boundary loop: two ground lines on z = 0 and two open end arches at x = -+20
    assert len(s.boundary_loops) == 1 and euler(s) == 1
    loop = s.boundary_loops[0]
    on_ground = np.abs(loop[:, 2]) < 1e-9
    at_end = np.abs(np.abs(loop[:, 0]) - 20.0) < 1e-9
    assert np.all(on_ground | at_end) and on_ground.sum() > 100 and at_end.sum() > 20
    assert np.all(s.vertices[:, 2] > -1e-9)  # stands on the ground


def test_admirant_chord_error(jewel):
    rng = np.random.default_rng(2)
    u, v = rng.uniform(0, 1, 3000), rng.uniform(0, 1, 3000)
    exact = jewel.generator.fn(u, v)
    _, dist, _ = jewel.closest_point(exact)
    assert dist.max() < 0.005


def test_admirant_is_not_a_height_field(jewel):
    # the section bulges out over its base: a vertical line near the widest point crosses twice
    x = -2.0  # near the largest section
    v = np.linspace(0, 1, 2001)
    sec = jewel.generator.fn(np.full_like(v, 0.45), v)
    y_wide = sec[np.argmax(sec[:, 1]), 1]
    assert sec[np.argmax(sec[:, 1]), 2] > 3.0  # widest well above the ground
    assert vertical_crossings(jewel, x, y_wide - 0.3) == 2
    n, centre = jewel.mesh.face_normals, jewel.mesh.triangles_center
    assert np.sum((n[:, 2] < -0.2) & (centre[:, 2] > 0.5)) > 100  # faces looking down, above ground


def test_admirant_sections_shrink_toward_both_ends(jewel):
    areas = {x: section_area(jewel, x) for x in (-19.9, -2.0, 19.9)}
    mid = areas[-2.0]
    assert mid > 120.0
    assert mid > 4 * areas[-19.9] and mid > 4 * areas[19.9]
    assert areas[19.9] > 1.2 * areas[-19.9]  # asymmetric: one end bigger
    v = np.linspace(0, 1, 201)
    heights = [jewel.generator.fn(np.full_like(v, u), v)[:, 2].max() for u in (0.0, 1.0)]
    assert 0.15 * 12 <= min(heights) < max(heights) <= 0.3 * 12  # ends 15-30 % of the tallest


def test_admirant_extends_through_its_generator(jewel):
    ext = jewel.extended(4.2)
    assert ext.extension_method == "domain"
    outer = np.concatenate(ext.boundary_loops)
    assert jewel.distance_to_boundary(outer).min() >= 0.9 * 4.2
    assert outer[:, 2].min() < -3.0  # continues below the ground


def test_parabolic_shape(parab):
    s = parab
    assert s.name == "parabolic" and len(s.boundary_loops) == 1 and euler(s) == 1
    assert np.allclose(s.bounds, [[-15, -15, 0], [15, 15, 10]], atol=1e-9)
    assert np.abs(s.boundary_loops[0][:, 2]).max() < 1e-9  # the whole boundary on the ground
    rng = np.random.default_rng(3)
    xy = rng.uniform(-15, 15, size=(3000, 2))
    exact = np.c_[xy, s.generator.height(xy[:, 0], xy[:, 1])]
    assert s.closest_point(exact)[1].max() < 0.005


def test_parabolic_is_strongly_curved(parab, daxing):
    # crown: both principal curvatures 2 rise / a^2, mean curvature 1 / 11.25 m
    assert parab.mean_curvature([[0.0, 0.0, 20.0]]) == pytest.approx(2 * 10 / 15**2, rel=0.03)
    assert parab.mean_curvature([[0.0, 0.0, 20.0]])[0] > 2.5 * daxing.mean_curvature([[0.0, 0.0, 10.0]])[0]
    # near the corners the shell twists: a principal curvature radius under 10 m
    f, h = parab.generator.height, 1e-3
    x = y = 14.0
    fxx = (f(x + h, y) - 2 * f(x, y) + f(x - h, y)) / h**2
    fyy = (f(x, y + h) - 2 * f(x, y) + f(x, y - h)) / h**2
    fxy = (f(x + h, y + h) - f(x + h, y - h) - f(x - h, y + h) + f(x - h, y - h)) / (4 * h * h)
    fx, fy = (f(x + h, y) - f(x - h, y)) / (2 * h), (f(x, y + h) - f(x, y - h)) / (2 * h)
    g = 1 + fx**2 + fy**2
    hess = np.array([[fxx, fxy], [fxy, fyy]]) / math.sqrt(g)
    metric = np.array([[1 + fx**2, fx * fy], [fx * fy, 1 + fy**2]])
    kappa = np.linalg.eigvals(np.linalg.solve(metric, hess))
    assert 1.0 / np.abs(kappa).max() < 10.0
