"""trim(): a grid laid over more than the surface, cut back at the true boundary.

The grids are perfect planar lattices (tests/lattices.py) covering 3 R more than the surface on
every side; the surfaces a disc, a square and a square with a hole (tests/boundary_cases.py).
"""

import json

import numpy as np
import pytest
import trimesh
from boundary_cases import (
    SURFACES,
    R,
    boundary_components,
    check_trimmed,
    disc,
    edges_without_rods,
    signed_areas,
    squares,
    surface_named,
)
from lattices import LATTICES, quad_lattice, tri_lattice

from warpgrid.boundary import inside, trim
from warpgrid.errors import GridError
from warpgrid.geometry.polygons import newell_normal
from warpgrid.grid import Grid
from warpgrid.quality import coverage
from warpgrid.surface import Surface

PLACEMENTS = [(0.0, (0.0, 0.0)), (17.0, (0.13, 0.29)), (45.0, (0.5, 0.5)), (-8.0, (0.31, -0.07))]


@pytest.mark.parametrize("placement", PLACEMENTS, ids=lambda p: f"{p[0]:g}deg")
@pytest.mark.parametrize("lattice", list(LATTICES))
@pytest.mark.parametrize("name", list(SURFACES))
def test_trim_lattice(name, lattice, placement):
    surface = surface_named(name)
    grid = LATTICES[lattice](SURFACES[name][1], *placement)
    out = trim(grid, surface)
    check_trimmed(out, grid, surface, exact=name != "disc")
    # square corners get a node at the corner
    for x, y in SURFACES[name][2]:
        assert np.linalg.norm(out.nodes[:, :2] - [x, y], axis=1).min() < 1e-12
    assert out.meta["trim"]["corner_nodes"] == len(SURFACES[name][2])


def test_trim_aligned_lattice_keeps_whole_faces():
    # a square lattice on the integer points: the square's boundary runs along rods and through
    # nodes, so nothing is clipped: whole faces only, boundary rods are lattice rods
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (0.0, 0.0))
    out = trim(grid, surface)
    assert len(out.boundary_faces) == 0 and len(out.faces) == 100 and len(out.nodes) == 121
    assert out.boundary_rods.sum() == 40 and np.all(out.rounds == 1)
    np.testing.assert_allclose(out.rod_lengths, 1.0)


def _dome(x, y):
    return 3.0 - 0.04 * (x * x + y * y) + 0.02 * x * y


L_SHAPE = [(-5, -5), (5, -5), (5, 0), (0, 0), (0, 5), (-5, 5)]


@pytest.mark.parametrize(
    "footprint, lattice, placement, corners",
    [
        (None, "tri", (17.0, (0.1, 0.2)), 4),
        (None, "quad", (17.0, (0.1, 0.2)), 4),
        # nodes snap onto the concave edges of an L, flattening faces onto the curved boundary
        (L_SHAPE, "tri", (2.18684153176207, (-0.611, 0.56)), 6),
        (L_SHAPE, "quad", (26.28810424194387, (0.223, -0.853)), 6),
    ],
)
def test_trim_a_curved_surface(footprint, lattice, placement, corners):
    # a height field (dome with a twist); lattice nodes placed on the analytic surface, so they
    # sit up to the chord tolerance off the true (tessellated) one, and the boundary is curved
    surface = Surface.height_field(_dome, (-5.0, 5.0), (-5.0, 5.0), footprint=footprint, chord_tol=0.003)
    grid = LATTICES[lattice](8.0, *placement)
    grid.nodes[:, 2] = _dome(grid.nodes[:, 0], grid.nodes[:, 1])
    out = trim(grid, surface)
    assert inside(out.nodes, surface, R).all()
    flagged = np.unique(out.rods[out.boundary_rods])
    assert surface.distance_to_boundary(out.nodes[flagged]).max() < 1e-9
    count = np.bincount(out.rods[out.boundary_rods].ravel(), minlength=len(out.nodes))
    assert set(count[flagged].tolist()) == {2}
    assert len(boundary_components(out)) == 1
    assert out.rod_lengths.min() >= 0.3 * R
    key = np.sort(out.rods, axis=1)
    assert len(np.unique(key, axis=0)) == len(key)
    assert out.meta["trim"]["corner_nodes"] == corners
    assert edges_without_rods(out) == set()  # every side of every face, boundary panels too, a rod
    # faces keep facing up (the surface normal is within 30 degrees of +z here), none a sliver
    # standing on the boundary
    for face in [*out.faces, *out.boundary_faces]:
        n = newell_normal(out.nodes[face])
        assert n[2] > 0.8
    assert coverage(out, surface, samples=4000) >= 0.995


def test_trim_takes_the_core_of_an_extended_surface():
    surface = surface_named("square")
    grid = quad_lattice(8.0, 17.0, (0.13, 0.29))
    if not hasattr(surface, "extended"):
        pytest.skip("Surface.extended not available")
    out = trim(grid, surface.extended(3.0))
    check_trimmed(out, grid, surface)


def test_wound_the_other_way():
    surface = surface_named("holed")
    grid = tri_lattice(9.0, 17.0, (0.13, 0.29))
    flipped = Grid(nodes=grid.nodes, rods=grid.rods, faces=grid.faces[:, ::-1], R=R, lattice=grid.lattice)
    out = trim(flipped, surface)
    assert signed_areas(out.nodes, out.faces).max() < 0 and signed_areas(out.nodes, out.boundary_faces).max() < 0
    total = signed_areas(out.nodes, out.faces).sum() + signed_areas(out.nodes, out.boundary_faces).sum()
    assert total == pytest.approx(-surface.area, rel=1e-9)


def test_trim_of_a_closed_surface_is_the_grid_itself():
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=5.0))
    grid = tri_lattice(3.0)
    assert trim(grid, sphere) is grid


@pytest.mark.parametrize("merge", [-0.1, 0.5, 0.7, float("nan")])
def test_bad_merge_raises(merge):
    with pytest.raises(GridError, match="merge must be in"):
        trim(tri_lattice(3.0), surface_named("square"), merge=merge)


def test_trimmed_grid_saves_and_loads(tmp_path):
    out = trim(tri_lattice(8.0, 17.0, (0.13, 0.29)), surface_named("square"))
    back = Grid.load(out.save(tmp_path / "g.json"))
    assert [f.tolist() for f in back.boundary_faces] == [f.tolist() for f in out.boundary_faces]
    np.testing.assert_array_equal(back.node_ids, out.node_ids)
    np.testing.assert_array_equal(back.boundary_rods, out.boundary_rods)
    assert back.meta["trim"] == out.meta["trim"]
    obj = out.save(tmp_path / "g.obj").read_text().splitlines()
    assert sum(line.startswith("f ") for line in obj) == len(out.faces) + len(out.boundary_faces)
    # a file from before boundary faces existed still loads
    data = json.loads((tmp_path / "g.json").read_text())
    del data["boundary_faces"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    assert Grid.load(tmp_path / "old.json").boundary_faces == []
    assert "boundary faces" in repr(out)
    # USD: whole quads and boundary polygons in one mesh
    from warpgrid.usd import read_frame

    quads = trim(quad_lattice(8.0, 17.0, (0.13, 0.29)), surface_named("square"))
    path = quads.save(tmp_path / "g.usda")
    nodes, _, faces = read_frame(path)
    assert len(nodes) == len(quads.nodes)
    assert len(faces) == len(quads.faces) + len(quads.boundary_faces)


def test_trim_is_fast_enough():
    import time

    surface = disc(30.0, 720)
    grid = tri_lattice(33.0, 17.0, (0.13, 0.29))
    assert len(grid.nodes) > 5000
    start = time.perf_counter()
    out = trim(grid, surface)
    assert time.perf_counter() - start < 10.0  # about 1.5 s on a 2-core CPU
    assert out.meta["trim"]["short_rods"] == 0 and out.meta["trim"]["repaired_faces"] == 0


def test_trim_measures_only_the_boundary_band(monkeypatch):
    # a 30 x 30 m square under a lattice 3 R wider: nodes more than a few R inside are classified
    # without a nearest-boundary query (no point that far is ever one's subject), so trimming
    # costs what the boundary band holds, not what the grid holds
    from warpgrid.boundary.classify import BoundaryLoops

    surface = squares(-15.0, 15.0, 6)
    grid = quad_lattice(18.0, 17.0, (0.13, 0.29))
    asked = []
    real = BoundaryLoops.nearest

    def recording(self, x):
        asked.append(np.asarray(x, dtype=float).reshape(-1, 3))
        return real(self, x)

    monkeypatch.setattr(BoundaryLoops, "nearest", recording)
    out = trim(grid, surface)
    check_trimmed(out, grid, surface)
    points = np.concatenate(asked)
    assert surface.distance_to_boundary(points).max() < 4.0 * R
    assert np.count_nonzero(surface.distance_to_boundary(grid.nodes) > 4.0 * R) > 0.3 * len(grid.nodes)


def test_node_ids_survive_trimming():
    # ids as a growth gives them (unique, not 0..N-1); trimming renumbers the rows, not the ids
    grid = tri_lattice(8.0, 17.0, (0.13, 0.29))
    grid.node_ids = 1000 + 3 * np.arange(len(grid.nodes))
    out = trim(grid, surface_named("square"))
    assert len(np.unique(out.node_ids)) == len(out.nodes)
    by_position = {tuple(np.round(p, 9).tolist()): i for i, p in enumerate(grid.nodes)}
    kept = 0
    for p, node_id, born in zip(out.nodes, out.node_ids, out.rounds, strict=True):
        source = by_position.get(tuple(np.round(p, 9).tolist()))
        if source is not None:  # an input node where it was: its id
            assert node_id == grid.node_ids[source]
            kept += 1
        elif born == -1:  # a node the trimming added: a new id above the input's
            assert node_id > grid.node_ids.max()
    assert 0 < kept < len(out.nodes)
