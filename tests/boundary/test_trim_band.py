"""trim() works on the band near the boundary only; its output is the whole-grid pass's.

``trimming._trim_all`` trims every node, rod and face of the grid (the reference); ``trim`` trims
the band (``band.select_band``) and splices the untouched interior back (``assembly.assemble``).
Both must give the same Grid, field by field and bit for bit: the band runs the same arithmetic
on the same numbers as the whole grid does, and the interior is copied, so any difference, even
in the last bit of a position, is a bug in the band's selection or the splice, not rounding.

The grids are those the methods hand to trimming (captured where they call it, the growth on the
CPU and, where Warp sees one, a GPU): PBPM on a plane with a jagged, concave footprint, PBPM and
CBPM (quads with seam triangles) on the oculus roof (curved, a hole), CBPM on the roof and the
mapping baseline's quads on a sphere cap; and planar lattices (tests/lattices.py) for the
winding, merge 0, seam triangles, duplicate and flagged rods, rods on no face, a long rod that
only its length puts in the band, a band that is the whole grid and a grid wholly inside.
"""

import dataclasses
import importlib
import math
import warnings

import numpy as np
import pytest
from boundary_cases import squares
from lattices import quad_lattice, tri_lattice
from warpgrid.scenes import builders

import warpgrid as wg
import warpgrid.methods.run as run_module
from warpgrid.boundary.band import node_bounds, select_band
from warpgrid.boundary.classify import Tolerances
from warpgrid.boundary.trimming import _trim_all, _with_seam_faces, trim
from warpgrid.grid import Grid


def assert_same_grid(a: Grid, b: Grid):
    """Every field of the two grids equal: arrays exactly (values, shape and dtype), the boundary
    panels one by one, ``meta`` (``meta["trim"]`` among it) as dicts."""
    for f in dataclasses.fields(Grid):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "boundary_faces":
            assert len(x) == len(y), f.name
            for p, q in zip(x, y, strict=True):
                assert p.dtype == q.dtype and np.array_equal(p, q), f.name
        elif isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


def band_of(grid: Grid, surface):
    """The band ``trim`` works on (``band.Band``: input nodes, rods, faces; seam triangles after the
    faces)."""
    surface = getattr(surface, "core", surface)
    full = _with_seam_faces(grid)
    tol = Tolerances.of(surface, grid.R)
    return select_band(full.nodes, full.rods, full.faces, node_bounds(full.nodes, surface, grid.R, tol), grid.R,
                       tol)


def check_band(grid: Grid, surface, merge: float = 0.3) -> Grid:
    """trim(grid) is _trim_all(grid), warnings too; returns it."""
    said = []
    for run in (trim, _trim_all):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            said.append((run(grid, surface, merge=merge), [str(w.message) for w in caught]))
    assert_same_grid(said[0][0], said[1][0])
    assert said[0][1] == said[1][1]
    return said[0][0]


def untrimmed(monkeypatch, module, grow):
    """(grid, surface, merge) as ``grow()`` hands them to ``module.trim_grid``: the grid grown on
    the extended surface, before trimming (which is skipped, as is the boundary fit)."""
    seen = {}

    def keep(grid, surface, merge=0.3):
        seen.update(grid=grid, surface=surface, merge=merge)
        return grid

    monkeypatch.setattr(module, "trim_grid", keep)
    grow()
    monkeypatch.undo()
    return seen["grid"], seen["surface"], seen["merge"]


def star():
    """A plane patch inside a jagged twelve-pointed star (radii 10-18 m): concave corners and edges
    at every angle."""
    angles = np.linspace(0.0, 2 * math.pi, 13)[:-1]
    radii = np.where(np.arange(12) % 2 == 0, 16.0, 11.0) + np.array([0, 1.3, -0.7, 2.1, 0.4, -1.1, 1.7, 0.2, -0.5,
                                                                       0.9, 1.1, -0.3])
    footprint = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return wg.Surface.height_field(lambda x, y: 0.0 * x, (-18.0, 18.0), (-18.0, 18.0), footprint=footprint)


GROWN = {  # name: (surface, R, method, seam faces expected), grown with the method's defaults
    "pbpm star plane": (star, 0.5, "pbpm", False),
    "pbpm oculus": (builders.oculus, 1.0, "pbpm", True),
    "cbpm oculus": (builders.oculus, 1.5, "cbpm", True),
    "cbpm roof": (builders.roof, 0.8, "cbpm", False),
    "mapping cap": (lambda: builders.sphere_cap(radius=30.0, footprint_radius=15.0), 0.5, "mapping", False),
}


@pytest.mark.parametrize("name", list(GROWN))
def test_band_gives_the_whole_grids_output_on_grown_grids(monkeypatch, device, name):
    make, R, method, seams = GROWN[name]
    surface = make()
    if method == "mapping":
        module = importlib.import_module("warpgrid.methods.mapping")  # the module, not the function

        def grow():
            module.mapping(surface, R, lattice="quad", device=device)
    else:
        module = run_module

        def grow():
            getattr(wg, method)(surface, R, device=device, rod_tolerance=None)

    grid, truth, merge = untrimmed(monkeypatch, module, grow)
    out = check_band(grid, truth, merge)
    # the case splices: an interior passes through (seam triangles too, where the grid has them)
    band = band_of(grid, truth)
    assert 0 < len(band.nodes) < len(grid.nodes)
    assert len(out.boundary_faces) > 0 and out.meta["trim"]["merged"] > 0
    if seams:
        inner_seams = np.setdiff1d(np.arange(len(grid.faces), len(grid.faces) + len(grid.seam_faces)), band.faces)
        assert len(inner_seams) > 0 and len(out.seam_faces) > 0


def _flipped(grid: Grid) -> Grid:
    """``grid`` with its faces wound clockwise."""
    return dataclasses.replace(grid, faces=grid.faces[:, ::-1])


def _with_seams(grid: Grid, every: int) -> Grid:
    """``grid`` with every ``every``-th face made seam triangles: a triangle as it is, a quad cut
    along a diagonal (a new rod) into two."""
    pick = np.zeros(len(grid.faces), dtype=bool)
    pick[::every] = True
    faces, cut = grid.faces[~pick], grid.faces[pick]
    if grid.faces.shape[1] == 3:
        return dataclasses.replace(grid, faces=faces, seam_faces=cut)
    seams = np.concatenate([cut[:, [0, 1, 2]], cut[:, [0, 2, 3]]])
    rods = np.concatenate([grid.rods, cut[:, [0, 2]]])
    return Grid(nodes=grid.nodes, rods=rods, faces=faces, R=grid.R, lattice=grid.lattice, rounds=grid.rounds,
                method=grid.method, seam_faces=seams)


def _untidy(grid: Grid) -> Grid:
    """``grid`` with what the interior's rods and the band's closure must carry through: every 11th
    rod twice (reversed), rest lengths off R, every 17th rod flagged a boundary rod, every 9th face
    gone (its rods stay, so some rods are on no face) and node ids of its own."""
    rods = np.concatenate([grid.rods, grid.rods[::11, ::-1]])
    flags = np.zeros(len(rods), dtype=bool)
    flags[::17] = True
    keep = np.ones(len(grid.faces), dtype=bool)
    keep[::9] = False
    return Grid(nodes=grid.nodes, rods=rods, faces=grid.faces[keep], R=grid.R,
                rod_rest=grid.R * np.random.default_rng(3).uniform(0.9, 1.1, len(rods)), lattice=grid.lattice,
                rounds=grid.rounds, boundary_rods=flags, method=grid.method,
                node_ids=1000 + 3 * np.arange(len(grid.nodes)))


def _across(grid: Grid, a, b) -> Grid:
    """``grid`` with one more rod, between the nodes nearest the points ``a`` and ``b`` (x, y)."""
    ends = [int(np.argmin(np.linalg.norm(grid.nodes[:, :2] - p, axis=1))) for p in (a, b)]
    return dataclasses.replace(grid, rods=np.concatenate([grid.rods, [ends]]), rod_rest=None, boundary_rods=None)


def _square():
    """A 30 m square: the lattices below cover it with 3 m to spare."""
    return squares(-15.0, 15.0, 6)


def _holed():
    """A 26 m square with an 8 m square hole in the middle."""
    return squares(-13.0, 13.0, 13, hole=4.0)


def _tri(half=18.0):
    return tri_lattice(half, 17.0, (0.13, 0.29))


def _quad():
    return quad_lattice(18.0, 17.0, (0.13, 0.29))


LATTICE_CASES = {  # name: (grid, surface, merge)
    "tri": (_tri, _square, 0.3),
    "quad, merge 0": (_quad, _square, 0.0),
    "tri wound the other way": (lambda: _flipped(tri_lattice(18.0, -8.0, (0.31, -0.07))), _square, 0.3),
    "quad with seam triangles": (lambda: _with_seams(_quad(), 7), _square, 0.3),
    "tri with seam triangles, holed": (lambda: _with_seams(_tri(16.0), 5), _holed, 0.45),
    "tri, duplicate and flagged rods, rods on no face": (lambda: _untidy(_tri()), _square, 0.3),
    "quad, duplicate and flagged rods, rods on no face": (lambda: _untidy(_quad()), _square, 0.3),
    # both ends far inside, the rod across the hole: in the band for its length alone (trimming
    # warns about the faceless crossings, the same in both)
    "tri, a long rod across a hole": (lambda: _across(_tri(28.0), (-14.0, 0.3), (14.0, -0.2)),
                                      lambda: squares(-25.0, 25.0, 25, hole=4.0), 0.3),
}


@pytest.mark.parametrize("name", list(LATTICE_CASES))
def test_band_gives_the_whole_grids_output_on_lattices(name):
    make, surface, merge = LATTICE_CASES[name]
    grid, surface = make(), surface()
    check_band(grid, surface, merge)
    assert 0 < len(band_of(grid, surface).nodes) < len(grid.nodes)


def test_a_band_that_is_the_whole_grid():
    # a 4 m square under a lattice 3 R wider: no node is 3 R inside
    grid, surface = tri_lattice(5.0, 17.0, (0.13, 0.29)), squares(-2.0, 2.0, 2)
    assert len(band_of(grid, surface).nodes) == len(grid.nodes)
    out = check_band(grid, surface)
    assert len(out.boundary_faces) > 0


@pytest.mark.parametrize("lattice", [tri_lattice, quad_lattice])
def test_a_grid_wholly_inside_passes_through(lattice):
    # a 10 m lattice in the middle of a 40 m square: no band, the grid comes back as it was
    grid, surface = lattice(5.0, 17.0, (0.13, 0.29)), squares(-20.0, 20.0, 8)
    assert len(band_of(grid, surface).nodes) == 0
    out = check_band(grid, surface)
    for name in ("nodes", "faces", "lattice", "rounds", "node_ids"):
        np.testing.assert_array_equal(getattr(out, name), getattr(grid, name))
    # the rods too, in edge order (by their lower, then higher end), as trimming lists uncut rods
    ends = np.sort(grid.rods, axis=1)
    order = np.lexsort((ends[:, 1], ends[:, 0]))
    np.testing.assert_array_equal(out.rods, grid.rods[order])
    np.testing.assert_array_equal(out.rod_rest, grid.rod_rest[order])
    assert out.boundary_faces == [] and len(out.seam_faces) == 0 and not out.boundary_rods.any()
    assert out.meta["trim"]["dropped_nodes"] == 0 and out.meta["trim"]["boundary_nodes"] == 0
