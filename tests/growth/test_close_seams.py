"""Seams closing hand-made gaps (growth.seams.close_seams): two flat lattice patches facing each
other across a strip of the plane, the meeting sites along the strip's middle. The grid's patches
reach past the true surface's edges at both ends of the strip, as a grown grid reaches into its
growth band; the seam must close the strip between them, with rods near R, valid faces, every face
side a rod, and leave the lattice as it was."""

import numpy as np
import pytest
from grid_checks import crossing_rods, sides_not_rods, turned_faces
from lattices import LATTICES

import warpgrid as wg
from warpgrid.grid import Grid
from warpgrid.growth.seams import SEAM_ROUND, SEAM_WIDTH, close_seams, seam_report
from warpgrid.quality.coverage import grid_triangles

R = 1.0
LENGTH = 10.0  # the strip runs over x in [0, LENGTH] on the true surface


def crop(grid: Grid, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, rods, faces and lattice coordinates of the part of ``grid`` on nodes ``keep``."""
    remap = np.full(len(grid.nodes), -1)
    remap[keep] = np.arange(np.count_nonzero(keep))
    rods = remap[grid.rods]
    faces = remap[grid.faces]
    return (grid.nodes[keep], rods[(rods >= 0).all(axis=1)], faces[(faces >= 0).all(axis=1)],
            grid.lattice[keep])


def two_patches(kind: str, gap: float, *, degrees: float = 0.0, shift: float = 0.0) -> Grid:
    """Patch A below y = 0 and patch B above y = gap (B turned by ``degrees`` and shifted along x
    by ``shift``), each three or four rows deep, both over x in [-2, 12]."""
    lattice = LATTICES[kind]
    a = lattice(14.0, offset=(5.0, -8.0))
    b = lattice(14.0, degrees=degrees, offset=(5.0 + shift, 8.0 + gap))
    parts = []
    for grid, lo, hi in ((a, -3.5, 0.0), (b, gap, gap + 3.5)):
        x, eps = grid.nodes, 1e-9
        parts.append(crop(grid, (x[:, 1] >= lo - eps) & (x[:, 1] <= hi + eps) & (x[:, 0] >= -2.0) & (x[:, 0] <= 12.0)))
    (xa, ra, fa, la), (xb, rb, fb, lb) = parts
    n = len(xa)
    rods = np.concatenate([ra, rb + n])
    return Grid(nodes=np.concatenate([xa, xb]), rods=rods, faces=np.concatenate([fa, fb + n]), R=R,
                rod_rest=np.full(len(rods), R), lattice=np.concatenate([la, lb + 1000]),
                rounds=np.ones(n + len(xb), dtype=np.int64), method="cbpm" if kind == "quad" else "pbpm")


def flat(x0, x1, y0, y1):
    return wg.Surface.height_field(lambda x, y: np.zeros_like(x), (x0, x1), (y0, y1), name="plane")


def strip_covered(grid: Grid, gap: float, samples: int = 3000) -> float:
    """Share of the strip [0, LENGTH] x [0, gap] under the grid's faces (points in triangles)."""
    rng = np.random.default_rng(0)
    p = np.stack([rng.uniform(0.0, LENGTH, samples), rng.uniform(0.0, gap, samples)], axis=1)
    t = grid.nodes[grid_triangles(grid)][:, :, :2]
    inside = np.ones((samples, len(t)), dtype=bool)
    for k in range(3):
        a, b = t[:, k], t[:, (k + 1) % 3]
        inside &= ((b[:, 0] - a[:, 0]) * (p[:, None, 1] - a[:, 1])
                   - (b[:, 1] - a[:, 1]) * (p[:, None, 0] - a[:, 0])) >= -1e-9
    return float(inside.any(axis=1).mean())


def closed(kind, gap, **turn):
    grid = two_patches(kind, gap, **turn)
    growth_surface, truth = flat(-3.0, 13.0, -6.0, gap + 6.0), flat(0.0, LENGTH, -4.0, gap + 4.0)
    sites = np.stack([np.arange(-1.5, 12.0), np.full(14, 0.5 * gap), np.zeros(14)], axis=1)
    return grid, close_seams(grid, growth_surface, truth, sites), growth_surface


CASES = [("quad", gap, {}) for gap in (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)] + [
    ("quad", 2.0, {"shift": 0.5}), ("quad", 3.0, {"shift": 0.3}), ("quad", 2.0, {"degrees": 10.0}),
    ("tri", 1.0, {}), ("tri", 2.0, {"shift": 0.25}), ("tri", 3.0, {"degrees": 20.0})]


@pytest.mark.parametrize("kind, gap, turn", CASES)
def test_a_seam_closes_a_gap_of_one_to_four_rods(kind, gap, turn):
    before, grid, surface = closed(kind, gap, **turn)
    assert strip_covered(grid, gap) == 1.0
    seams = grid.meta["seams"]
    assert len(seams) == 1 and seams[0]["faces"] == len(grid.seam_faces) > 0
    lo, hi = seams[0]["rod_range_R"]
    assert 0.5 <= lo <= hi <= 1.5
    assert turned_faces(grid, surface) == 0 and crossing_rods(grid, surface) == 0
    assert sides_not_rods(grid, grid.seam_faces) == 0
    assert grid.meta["seam_gaps"] == []
    n = len(before.nodes)
    np.testing.assert_array_equal(grid.nodes[:n], before.nodes)  # the lattice stays as it was
    np.testing.assert_array_equal(grid.faces, before.faces)
    assert (grid.rounds[n:] == SEAM_ROUND).all() and len(grid.nodes) - n == seams[0]["new_nodes"]


def test_a_gap_of_one_rod_between_aligned_quads_needs_no_new_node():
    _, grid, _ = closed("quad", 1.0)
    assert grid.meta["seams"][0]["new_nodes"] == 0
    assert grid.meta["seams"][0]["rod_range_R"][0] == pytest.approx(1.0)


@pytest.mark.parametrize("gap", [2.0, 3.0])
def test_seam_nodes_stay_within_the_seam_width_of_the_grid(gap):
    before, grid, _ = closed("quad", gap)
    new = grid.nodes[len(before.nodes):]
    assert len(new)
    assert np.linalg.norm(new[:, None] - before.nodes[None], axis=2).min(axis=1).max() <= SEAM_WIDTH * R


def test_a_wide_gap_stays_open_and_says_where():
    """Five rods between the patches: no band of poor triangles, but the place reported."""
    _, grid, _ = closed("quad", 5.0)
    assert strip_covered(grid, 5.0) < 0.1
    gaps = grid.meta["seam_gaps"]
    assert len(gaps) >= 1 and all(0.0 < g["centre"][1] < 5.0 and g["places"] > 0 for g in gaps)
    assert all(g["centre"][0] > -1.0 and g["centre"][0] < 11.0 for g in gaps)  # on the true surface


def test_a_seam_does_not_wrap_round_the_end_of_a_patch():
    """Past the strip's ends the patches' edges face open plane: no fringe grows along them."""
    _, grid, _ = closed("quad", 2.0)
    seam_nodes = grid.nodes[np.unique(grid.seam_faces)]
    assert seam_nodes[:, 1].min() >= -1e-9 and seam_nodes[:, 1].max() <= 2.0 + 1e-9


def test_no_site_no_seam():
    grid = two_patches("quad", 2.0)
    surface = flat(-3.0, 13.0, -6.0, 8.0)
    assert close_seams(grid, surface, surface, np.zeros((0, 3))) is grid
    far = np.array([[5.0, 40.0, 0.0]])  # nothing of the grid near it
    assert close_seams(grid, surface, surface, far) is grid


def test_seam_report_counts_irregular_nodes_and_rods():
    _, grid, _ = closed("quad", 1.0)
    (seam,) = seam_report(grid)
    # 11 columns of quads split in two along the strip: every node on both sides gains a diagonal
    # (valence 5, not 4), the ends excepted
    assert seam["faces"] == len(grid.seam_faces)
    assert seam["irregular_nodes"] > 0.8 * len(np.unique(grid.seam_faces))
    assert seam["rod_range"] == pytest.approx([1.0, np.sqrt(2.0)], rel=1e-6)
