"""Surface.extended: the surface continued beyond its boundary (warpgrid.surface.extend, .band, .domain)."""

import math

import numpy as np
import pytest
import trimesh
from meshes import grid_patch
from warpgrid.scenes.builders import plane, random_surface, roof, sphere_cap

from warpgrid.surface import Surface

# ---------------------------------------------------------------------- helpers


SPHERE_R = 20.0


def sphere_patch():
    """A plain mesh (no generator): a 20 m square patch of a sphere of radius 20, via trimesh."""
    v, f = grid_patch(
        20, 20.0, z=lambda x, y: np.sqrt(SPHERE_R**2 - (x - 10) ** 2 - (y - 10) ** 2) - SPHERE_R
    )
    return Surface.from_trimesh(trimesh.Trimesh(v, f, process=False), name="sphere_patch")


def face_normals(s):
    tri = s.vertices[s.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def edge_faces(faces):
    """Undirected edge keys of every face side, with its face, sorted by key."""
    f = faces.astype(np.int64)
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    key = np.minimum(a, b) * (f.max() + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    return key[order], np.repeat(np.arange(len(f)), 3)[order]


def dihedrals(s):
    """Angle [deg] between the normals of the two faces of every interior edge, with the faces."""
    key, face = edge_faces(s.faces)
    pair = np.flatnonzero(key[1:] == key[:-1])
    fa, fb = face[pair], face[pair + 1]
    n = face_normals(s)
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[fa], n[fb]), -1, 1)))
    return angle, fa, fb


def outer_vertices(ext):
    return np.concatenate(ext.boundary_loops)


def coverage(s, xy):
    """How many faces of s contain each point xy (N, 2), in the xy projection (strictly inside)."""
    tri = s.vertices[s.faces][:, :, :2]
    out = np.zeros(len(xy), dtype=int)
    for k in range(0, len(xy), 2000):
        p = xy[k : k + 2000, None, :]
        inside = np.ones((len(p), len(tri)), dtype=bool)
        for i in range(3):
            o, q = tri[None, :, i], tri[None, :, (i + 1) % 3]
            cross = (q[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (
                p[..., 0] - o[..., 0]
            )
            inside &= cross > 1e-12
        out[k : k + 2000] = inside.sum(axis=1)
    return out


def check_valid(core, ext):
    """Mesh validity: core kept first and unchanged, manifold, consistently wound, no flips or duplicates."""
    n_v, n_f = len(core.vertices), len(core.faces)
    assert np.array_equal(ext.vertices[:n_v], core.vertices)
    assert np.array_equal(ext.faces[:n_f], core.faces)
    assert np.array_equal(ext.core_faces, np.arange(len(ext.faces)) < n_f)
    assert ext.face_areas[n_f:].min() > 1e-10 * ext.diagonal**2  # no degenerate extension face
    assert len(np.unique(np.sort(ext.faces, axis=1), axis=0)) == len(ext.faces)
    key, _ = edge_faces(ext.faces)
    assert np.unique(key, return_counts=True)[1].max() <= 2
    assert ext.mesh.is_winding_consistent
    angle, fa, fb = dihedrals(ext)
    band = (fa >= n_f) & (fb >= n_f)
    assert angle[band].max() < 30.0  # no folds in the extension
    return angle, fa, fb


# ---------------------------------------------------------------------- the common cases

CASES = {
    "plane": (lambda: plane(), 5.0, "domain", 0.1),
    "roof": (lambda: roof(), 5.0, "domain", 3.0),
    "sphere_cap": (lambda: sphere_cap(), 6.0, "domain", 3.0),
    "random_surface": (lambda: random_surface(), 6.0, "domain", 3.0),
    "sphere_patch": (sphere_patch, 4.0, "band", 8.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    make, margin, method, smooth_deg = CASES[request.param]
    core = make()
    return request.param, core, core.extended(margin), margin, method, smooth_deg


def test_extension_contains_the_core_and_shares_its_frame(case):
    _, core, ext, margin, method, _ = case
    assert ext.extension_method == method and ext.extension_margin == margin
    assert ext.core is core and core.core is core and core.extension_margin == 0.0
    assert core.extension_method is None and ext.generator is None
    assert np.array_equal(ext.origin, core.origin)
    rng = np.random.default_rng(0)
    sample = core.vertices[rng.choice(len(core.vertices), size=min(500, len(core.vertices)), replace=False)]
    _, dist, _ = ext.closest_point(sample)
    assert dist.max() < 1e-4
    # same local float32 frame: the core's local coordinates are the extension's
    assert np.array_equal(ext.vertices_local[: len(core.vertices)], core.vertices_local)
    assert ext.area > core.area and len(ext.boundary_loops) == len(core.boundary_loops)


def test_extension_reaches_the_margin(case):
    _, core, ext, margin, _, _ = case
    reach = core.distance_to_boundary(outer_vertices(ext))
    assert reach.min() >= 0.9 * margin
    assert reach.min() <= 1.2 * margin  # about the margin, not much more, along the straight parts


def test_extension_is_valid_and_smooth(case):
    name, core, ext, _, _, smooth_deg = case
    angle, fa, fb = check_valid(core, ext)
    across = (fa < len(core.faces)) != (fb < len(core.faces))
    assert across.sum() == sum(len(lp) for lp in core.boundary_loops)  # the whole boundary is stitched
    assert angle[across].max() < smooth_deg, name
    # the true boundary stays on the core
    assert all(
        np.array_equal(a, b) for a, b in zip(ext.core.boundary_loops, core.boundary_loops, strict=True)
    )


# ---------------------------------------------------------------------- band specifics


def test_band_continues_a_plain_mesh_to_second_order():
    core = sphere_patch()
    ext = core.extended(4.0)
    band = ext.vertices[len(core.vertices) :]
    off = np.abs(np.linalg.norm(band - [10.0, 10.0, -SPHERE_R], axis=1) - SPHERE_R)
    assert off.max() < 0.05  # a straight (first-order) band would be ~0.4 m off
    assert core.generator is None


def test_forced_band_on_an_analytic_surface():
    cap = sphere_cap()
    ext = cap.extended(6.0, method="band")
    assert ext.extension_method == "band"
    check_valid(cap, ext)
    band = ext.vertices[len(cap.vertices) :]
    centre = [0.0, 0.0, -math.sqrt(30.0**2 - 15.0**2)]
    assert np.abs(np.linalg.norm(band - centre, axis=1) - 30.0).max() < 0.05
    assert cap.distance_to_boundary(outer_vertices(ext)).min() >= 0.9 * 6.0
    # the domain extension follows the sphere exactly (up to the tessellation)
    dom = cap.extended(6.0)
    dband = dom.vertices[len(cap.vertices) :]
    assert np.abs(np.linalg.norm(dband - centre, axis=1) - 30.0).max() < 1e-9


def test_square_with_a_square_hole():
    v, f = grid_patch(12, 12.0, hole=(4, 8))  # 12 x 12 m square, 4 x 4 m hole in the middle
    core = Surface(v, f, name="holed")
    margin = 3.0  # wider than half the hole: the hole band is clipped
    ext = core.extended(margin)
    assert ext.extension_method == "band"
    check_valid(core, ext)
    # the band grows 2 m into the 4 m hole (half its inradius, before it could close over
    # itself) and a cap closes the rest, so a grid can grow across the hole
    assert len(ext.boundary_loops) == 1
    assert np.all(face_normals(ext)[:, 2] > 0.999)  # flat, all one way: no flipped face
    outer = ext.boundary_loops[0]
    assert core.distance_to_boundary(outer).min() >= 0.9 * margin
    hole_centre = np.array([[6.0, 6.0, 0.0]])
    assert ext.closest_point(hole_centre)[1][0] < 1e-6
    rng = np.random.default_rng(1)
    assert coverage(ext, rng.uniform(-3.5, 15.5, size=(6000, 2))).max() == 1  # no overlap


def test_concave_footprint_does_not_overlap():
    # an L and a comb (a 0.2 m wide tine between two bays): rays stop where they would cross
    for footprint in (
        np.array([[0, 0], [8, 0], [8, 3], [3, 3], [3, 8], [0, 8]], float),
        np.array(
            [[0, 0], [9, 0], [9, 9], [8, 9], [8, 1], [5.1, 1], [5.1, 9], [4.9, 9], [4.9, 1], [0, 1]], float
        ),
    ):
        core = Surface.height_field(lambda x, y: 0.5 * x - 0.25 * y, (0, 9), (0, 9), footprint=footprint)
        for method in ("auto", "band"):
            ext = core.extended(2.0, method=method)
            assert ext.extension_method == ("footprint" if method == "auto" else "band")
            check_valid(core, ext)
            assert np.all(face_normals(ext)[:, 2] > 0)
            rng = np.random.default_rng(2)
            assert coverage(ext, rng.uniform(-2.5, 11.5, size=(8000, 2))).max() == 1


# ---------------------------------------------------------------------- generators


def test_footprint_height_field_offsets_its_footprint():
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ellipse = np.c_[10 * np.cos(th), 6 * np.sin(th)]

    def f(x, y):
        return 0.02 * x * x - 0.01 * y * y

    core = Surface.height_field(f, (-10, 10), (-6, 6), footprint=ellipse, chord_tol=0.01)
    assert core.generator.kind == "height_field" and core.generator.footprint.shape == (48, 2)
    ext = core.extended(3.0)
    assert ext.extension_method == "footprint"
    check_valid(core, ext)
    band = ext.vertices[len(core.vertices) :]
    assert np.allclose(band[:, 2], f(band[:, 0], band[:, 1]), atol=1e-12)  # on the analytic surface
    outer = outer_vertices(ext)
    assert core.distance_to_boundary(outer).min() >= 0.9 * 3.0
    # the footprint is offset by the margin in xy (round joins: not more than ~the margin either)
    loop = core.boundary_loops[0][:, :2]
    seg = np.stack([loop, np.roll(loop, -1, axis=0)], axis=1)
    ap = outer[:, None, :2] - seg[None, :, 0]
    ab = seg[None, :, 1] - seg[None, :, 0]
    t = np.clip(np.sum(ap * ab, -1) / np.sum(ab * ab, -1), 0, 1)
    xy_dist = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(axis=1)
    assert xy_dist.min() == pytest.approx(3.0, abs=1e-6) and xy_dist.max() < 3.1


def test_generator_undefined_outside_falls_back_to_the_band():
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ellipse = np.c_[10 * np.cos(th), 6 * np.sin(th)]

    def dome(x, y):  # NaN beyond the 10.5 x 6.5 ellipse
        return 3.0 * np.sqrt(1 - (x / 10.5) ** 2 - (y / 6.5) ** 2)

    core = Surface.height_field(dome, (-10, 10), (-6, 6), footprint=ellipse, chord_tol=0.02)
    with np.errstate(invalid="raise"):  # the extension must not leak numpy warnings either
        ext = core.extended(2.0)
    assert ext.extension_method == "band"
    check_valid(core, ext)
    assert core.distance_to_boundary(outer_vertices(ext)).min() >= 0.9 * 2.0
    with pytest.raises(ValueError, match="non-finite"):
        core.extended(2.0, method="domain")


def test_parametric_extends_only_boundary_sides():
    # the roof: u = 0 is a pole, v = 0 / 2 pi a seam; only u = 1 is a boundary
    r = roof(chord_tol=0.02)
    ext = r.extended(5.0)
    assert ext.extension_method == "domain"
    check_valid(r, ext)
    assert len(ext.boundary_loops) == 1
    fn = r.generator.fn
    # the extension lies on the analytic roof continued beyond u = 1
    band = ext.vertices[len(r.vertices) :]
    a, b = 20.0, 13.0
    rho = np.sqrt((band[:, 0] / a) ** 2 + (band[:, 1] / b) ** 2)
    exact = fn(rho, np.arctan2(band[:, 1] / b, band[:, 0] / a))
    assert np.abs(exact[:, 2] - band[:, 2]).max() < 1e-9
    assert rho.min() > 1.0 - 1e-9  # nothing grows across the seam or the pole


def test_oculus_hole_is_clipped_in_the_domain():
    # an annular roof (oculus of semi-axes 6 x 3.9 m): the inner edge u = 0.3 is a hole
    def fn(u, v):
        c = math.sqrt(1 - 0.36)
        z = 4.0 * (np.sqrt(1 - (0.6 * u) ** 2) - c) / (1 - c)
        return np.stack([20 * u * np.cos(v), 13 * u * np.sin(v), z], axis=-1)

    core = Surface.parametric(fn, (0.3, 1.0), (0.0, 2 * np.pi), chord_tol=0.02, name="oculus")
    assert len(core.boundary_loops) == 2
    ext = core.extended(5.0)
    assert ext.extension_method == "domain"
    check_valid(core, ext)
    # the domain grows into the oculus, then a cap closes what is left: one outer loop remains
    assert len(ext.boundary_loops) == 1
    assert ext.closest_point(np.array([[0.0, 0.0, 4.0]]))[1][0] < 1.0


def test_extending_again_and_closed_surfaces():
    p = plane(size=(10.0, 10.0))
    ext = p.extended(2.0)
    again = ext.extended(3.0)
    assert again.core is p and again.extension_margin == 3.0
    assert p.distance_to_boundary(outer_vertices(again)).min() >= 0.9 * 3.0
    ball = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
    closed = ball.extended(1.0)
    assert closed.extension_method == "none" and closed.core is ball
    assert np.array_equal(closed.faces, ball.faces) and closed.boundary_loops == []


def test_bad_arguments():
    p = plane(size=(4.0, 4.0))
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="margin"):
            p.extended(bad)
    with pytest.raises(ValueError, match="method"):
        p.extended(1.0, method="magic")
    with pytest.raises(ValueError, match="no generator"):
        sphere_patch().extended(1.0, method="domain")


def test_origin_can_be_given():
    v, f = grid_patch(2, 1.0)
    s = Surface(v, f, origin=[100.0, 0.0, 0.0])
    assert np.array_equal(s.origin, [100.0, 0.0, 0.0])
    assert np.allclose(s.vertices_local, v - [100.0, 0.0, 0.0])
    _, d, _ = s.closest_point([[0.5, 0.5, 1.0]])
    assert d[0] == pytest.approx(1.0, abs=1e-4)
    with pytest.raises(ValueError, match="origin"):
        Surface(v, f, origin=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="origin"):
        Surface(v, f, origin=[0.0, 0.0])


def test_extension_is_made_once_per_margin_and_method():
    p = plane(size=(10.0, 10.0))
    ext = p.extended(2.0)
    assert p.extended(2.0) is ext and p.extended(2) is ext and ext.extended(2.0) is ext
    assert p.extended(2.0, method="band") is not ext and p.extended(2.5) is not ext
    assert ext.wp_mesh() is p.extended(2.0).wp_mesh()  # its Warp mesh is built once too


def _problem_by_counting(core, vertices, faces):
    """The extension's first three checks as np.unique counts them (the reference for _problem)."""
    f = faces.astype(np.int64)
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    nv = len(vertices)
    keys, counts = np.unique(np.minimum(a, b) * nv + np.maximum(a, b), return_counts=True)
    if counts.max() > 2:
        return "the extension makes non-manifold edges"
    if len(np.unique(a * nv + b)) != len(a):
        return "the extension is not wound consistently with the surface"
    c = core.faces.astype(np.int64)
    ca, cb = c.ravel(), np.roll(c, -1, axis=1).ravel()
    core_keys, core_counts = np.unique(np.minimum(ca, cb) * nv + np.maximum(ca, cb), return_counts=True)
    rim = core_keys[core_counts == 1]
    if np.any(counts[np.searchsorted(keys, rim)] != 2):
        return "part of the boundary is not extended"
    return None


def test_extension_checks_decide_as_counting_the_edges_does():
    """An extension as made, with a face repeated, one turned over, some dropped at the rim, and
    one vertex lifted into a fold: each check gives the verdict the edge counts give."""
    from warpgrid.surface.extend import _problem, loop_widths
    from warpgrid.surface.mesh import boundary_loops

    core = roof()
    ext = core.extended(3.0)
    v, f, n = np.asarray(ext.vertices), np.asarray(ext.faces, dtype=np.int64), len(core.faces)
    rim_faces = np.flatnonzero(np.isin(f[n:], np.concatenate(core.boundary_vertex_loops)).any(axis=1)) + n
    lifted = v.copy()
    lifted[f[-1, 0], 2] += 50.0
    variants = {
        "as made": (v, f),
        "repeated": (v, np.concatenate([f, f[-1:]])),
        "turned over": (v, np.concatenate([f[:-1], f[-1:, ::-1]])),
        "dropped": (v, np.delete(f, rim_faces[::5], axis=0)),
        "lifted": (lifted, f),
    }
    verdicts = {}
    for name, (x, faces) in variants.items():
        got = _problem(core, x, faces, boundary_loops(faces, len(x)), loop_widths(core, 3.0), check_reach=False)
        want = _problem_by_counting(core, x, faces)
        assert got == want or (want is None and name == "lifted"), name
        verdicts[name] = got
    assert verdicts["as made"] is None
    assert verdicts["repeated"].endswith("non-manifold edges")
    assert verdicts["turned over"].endswith("not wound consistently with the surface")
    assert verdicts["dropped"] == "part of the boundary is not extended"
    assert "folds" in verdicts["lifted"] or "creases" in verdicts["lifted"]


@pytest.mark.parametrize("name", ["roof", "oculus", "random_surface", "sphere_patch"])
def test_attach_winds_the_extension_as_orienting_the_whole_mesh_does(name):
    """attach orients only the core faces at the extension's vertices with it: the windings are
    those of orienting every face and turning each component to match the core, bit for bit."""
    from warpgrid.scenes import builders

    from warpgrid.surface.band import mesh_band
    from warpgrid.surface.domain import domain_extension
    from warpgrid.surface.extend import attach, loop_widths
    from warpgrid.surface.mesh import orient

    core = sphere_patch() if name == "sphere_patch" else getattr(builders, name)()
    widths = loop_widths(core, 2.0)
    parts = [mesh_band(core, widths)] + ([domain_extension(core, core.generator, widths)] if core.generator else [])
    for points, faces in parts:
        vertices, attached = attach(core, points, faces)
        n = len(core.faces)
        scrambled = attached.copy()
        scrambled[n::3] = scrambled[n::3, ::-1]
        whole, comp = orient(vertices, scrambled, components=True)  # every face, as attach once did
        turn = np.zeros(comp.max() + 1, dtype=bool)
        turn[comp[:n][np.any(whole[:n] != core.faces, axis=1)]] = True
        whole = np.where(turn[comp][:, None], whole[:, ::-1], whole)
        np.testing.assert_array_equal(attached[n:], whole[n:])
        np.testing.assert_array_equal(attached[:n], core.faces)


def test_extension_normals_are_those_of_its_whole_mesh(case):
    """Measured only where the extension touches, the rest taken from the core: bit for bit what
    vertex_normals gives for the whole extended mesh."""
    from warpgrid.surface.mesh import vertex_normals

    _, core, ext, _, _, _ = case
    np.testing.assert_array_equal(ext.vertex_normals, vertex_normals(ext.vertices, ext.faces.astype(np.int64)))
    assert ext.vertex_normals.shape == (len(ext.vertices), 3) and len(ext.vertices) > len(core.vertices)
