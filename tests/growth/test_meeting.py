"""Where a front meets another part of the grid (growth.fronts.meeting): two rows of a quad lattice
far apart in the lattice but close on the surface, relaxed by the real kernels."""

from types import SimpleNamespace

import numpy as np
import pytest
import warp as wp
from meshes import plane_mesh

from warpgrid.growth import (
    NODE_FIXED,
    NODE_FREE,
    NODE_UNBORN,
    Growth,
    HexLattice,
    QuadLattice,
    Relaxer,
    RelaxSettings,
    meeting,
)
from warpgrid.growth.fronts import (
    OVERLAP_FRACTION,
    check_front,
    close_pairs,
    find_folds,
    near_others,
    pinned_at_boundary,
)
from warpgrid.surface.mesh import boundary_sides

R = 1.0


def two_rows(device, gap: float, far: int = 10, movers_in_both: bool = False):
    """Row A, lattice (0..5, 0), fixed at y = 0; row B, lattice (0..5, far), new and free at
    y = gap (times R), both along x at spacing R; B (and A too with ``movers_in_both``) relaxed."""
    growth = Growth(QuadLattice, device=device, capacity=16)
    x = np.zeros((6, 3))
    x[:, 0] = np.arange(6) * R
    a = growth.add(np.stack([np.arange(6), np.zeros(6, int)], axis=1), 0, R)
    growth.place(a, x, NODE_FREE if movers_in_both else NODE_FIXED)
    b = growth.add(np.stack([np.arange(6), np.full(6, far)], axis=1), 1, R)
    growth.place(b, x + [0.0, gap * R, 0.0], NODE_FREE)
    relaxer = Relaxer(growth, plane_mesh(device), R, np.array([[-20, -20, -1], [20, 20, 1.0]]), RelaxSettings(),
                      seed=0)
    movers = np.concatenate([a, b]) if movers_in_both else b
    relaxer.relax(movers, np.concatenate([a, b]), round_index=1)
    return growth, relaxer, a, b


def test_rows_far_apart_in_the_lattice_but_close_on_the_surface_meet(device):
    growth, relaxer, a, b = two_rows(device, 0.5)
    met = meeting(growth, b, np.concatenate([a, b]), R, relaxer)
    np.testing.assert_array_equal(met, b)  # every new node met the old row
    gaps = np.abs(growth.positions(b)[:, 1] - growth.positions(a)[:, 1])
    assert gaps.max() < 0.7 * R  # the relaxation pushed them apart, but not out of reach


def test_both_new_nodes_of_a_meeting_stop(device):
    growth, relaxer, a, b = two_rows(device, 0.5, movers_in_both=True)
    met = meeting(growth, np.concatenate([a, b]), np.concatenate([a, b]), R, relaxer)
    np.testing.assert_array_equal(met, np.concatenate([a, b]))


@pytest.mark.parametrize("gap", [0.9, 1.2])
def test_rows_a_rod_apart_do_not_meet(device, gap):
    growth, relaxer, a, b = two_rows(device, gap)
    assert len(meeting(growth, b, np.concatenate([a, b]), R, relaxer)) == 0


def test_nodes_near_in_the_lattice_crowd_but_do_not_meet(device):
    """Two lattice steps apart and close on the surface is a fold (a shrinking ring), not a
    meeting: ``find_folds`` names it, ``meeting`` leaves it."""
    growth, relaxer, a, b = two_rows(device, 0.5, far=2)
    assert len(meeting(growth, b, np.concatenate([a, b]), R, relaxer)) == 0


def test_only_the_nodes_that_came_close_meet(device):
    """Row B bent towards row A at one end: only the near end meets."""
    growth = Growth(QuadLattice, device=device, capacity=16)
    x = np.zeros((6, 3))
    x[:, 0] = np.arange(6) * R
    a = growth.add(np.stack([np.arange(6), np.zeros(6, int)], axis=1), 0, R)
    growth.place(a, x, NODE_FIXED)
    b = growth.add(np.stack([np.arange(6), np.full(6, 10)], axis=1), 1, R)
    bent = x + np.stack([np.zeros(6), np.array([0.45, 0.6, 1.0, 1.5, 2.0, 2.5]) * R, np.zeros(6)], axis=1)
    bent[:, 0] = np.cumsum(np.r_[0.0, np.sqrt(R ** 2 - np.diff(bent[:, 1]) ** 2)])  # rods of length R
    growth.place(b, bent, NODE_FREE)
    relaxer = Relaxer(growth, plane_mesh(device), R, np.array([[-20, -20, -1], [20, 20, 1.0]]), RelaxSettings(),
                      seed=0)
    relaxer.relax(b, np.concatenate([a, b]), round_index=1)
    met = meeting(growth, b, np.concatenate([a, b]), R, relaxer)
    assert 1 <= len(met) <= 3 and set(met.tolist()) <= set(b[:3].tolist())
    assert b[0] in met


def jittered_rings(device, seed: int, settings: RelaxSettings):
    """Hexagonal rings 0-2 fixed and ring 3 new, folded in over ring 2 (at 0.6-0.8 of its radius,
    jittered by up to 0.2 R: unlinked pairs come within half a rod), ring 3 relaxed; a run as
    find_folds reads it."""
    rng = np.random.default_rng(seed)
    growth = Growth(HexLattice, device=device, capacity=64)
    rings = []
    for k in range(4):
        coords = HexLattice.ring_coords(k)
        ids = growth.add(coords, k, R)
        x = np.zeros((len(ids), 3))
        x[:, :2] = HexLattice.planar(coords) * R * (rng.uniform(0.6, 0.8) if k == 3 else 1.0)
        x[:, :2] += rng.uniform(-0.2, 0.2, (len(ids), 2)) * R
        growth.place(ids, x, NODE_FREE if k == 3 else NODE_FIXED)
        rings.append(ids)
    mesh = plane_mesh(device)
    relaxer = Relaxer(growth, mesh, R, np.array([[-20, -20, -1], [20, 20, 1.0]]), settings, seed=seed)
    relaxer.relax(rings[3], np.concatenate(rings), round_index=3)
    growth.set_state(rings[3], NODE_FIXED)
    return SimpleNamespace(growth=growth, relaxer=relaxer, R=R, mesh=mesh, device=growth.device), rings[3]


def test_find_folds_asks_only_the_nodes_near_others_and_decides_as_asking_all(device):
    """find_folds given near_others (the meeting's flags) reports what asking every node does: with
    the default meeting radius (0.7 R) the overlaps (0.5 R) are among them; with a meeting radius
    below half a rod (0.4 R) it asks every node again (there the flags miss some overlaps)."""
    missed = found = 0
    for overlap in (0.6, 0.3):
        for seed in range(6):
            run, ids = jittered_rings(device, seed, RelaxSettings(overlap=overlap, skin=0.2))
            near = near_others(ids, R, run.relaxer)
            assert find_folds(run, ids, near) == find_folds(run, ids)
            overlaps = ids[run.relaxer.overlapping(ids, OVERLAP_FRACTION * R)]
            found += len(overlaps) > 0
            missed += len(np.setdiff1d(overlaps, near)) > 0
            assert overlap < 0.5 or not len(np.setdiff1d(overlaps, near))
    assert found and missed  # both cases arose


def test_check_front_decides_as_the_checks_one_by_one(device):
    """check_front's flags give the pinned nodes, the nodes near others and the folds that
    pinned_at_boundary, near_others and find_folds find asking one by one; the edge is a plane of
    side 4 R, which ring 3 straddles."""
    edges = folds = 0
    for overlap in (0.6, 0.3):
        for seed in range(6):
            run, ids = jittered_rings(device, seed, RelaxSettings(overlap=overlap, skin=0.2))
            run.mesh = plane_mesh(device, size=2.0 * R)
            run.face_sides = wp.array(boundary_sides(run.mesh.indices.numpy().reshape(-1, 3)), dtype=wp.int32,
                                      device=device)
            checks = check_front(run, ids)
            np.testing.assert_array_equal(run.relaxer.movers().numpy(), ids)  # as the round left them
            reused = check_front(run, ids, run.relaxer.movers())
            for name in ("ids", "on_edge", "near", "overlap", "flipped"):
                np.testing.assert_array_equal(getattr(reused, name), getattr(checks, name))
            later = check_front(run, ids[3:], run.relaxer.movers(3))  # as PBPM asks: the ring after the older ones
            alone = check_front(run, ids[3:])
            for name in ("ids", "on_edge", "near", "overlap", "flipped"):
                np.testing.assert_array_equal(getattr(later, name), getattr(alone, name))
            with pytest.raises(ValueError, match="ascending"):
                check_front(run, ids[::-1], run.relaxer.movers())  # flags would be misaligned
            for error in (0.0, 0.05 * R):
                np.testing.assert_array_equal(pinned_at_boundary(run, ids, error=error, on_edge=checks.on_edge),
                                              pinned_at_boundary(run, ids, error=error))
            np.testing.assert_array_equal(ids[checks.near], near_others(ids, R, run.relaxer))
            assert find_folds(run, ids, checks=checks) == find_folds(run, ids)
            edges += checks.on_edge.any() and not checks.on_edge.all()
            folds += find_folds(run, ids) is not None
    assert edges and folds


def test_close_pairs_hold_every_pair_closer_than_the_radius_once():
    rng = np.random.default_rng(5)
    for scale in (1.0, 5.0):
        x, y = rng.uniform(-scale, scale, (40, 3)), rng.uniform(-scale, scale, (300, 3))
        i, j = close_pairs(x, y, 0.7)
        pairs = set(zip(i.tolist(), j.tolist()))
        assert len(pairs) == len(i)  # no pair twice
        near = np.argwhere(np.linalg.norm(x[:, None] - y[None], axis=2) < 0.7)
        assert len(near) and {tuple(p) for p in near.tolist()} <= pairs
    assert close_pairs(x[:0], y, 0.7)[0].shape == (0,)


def test_meeting_is_the_plain_test_of_every_flagged_node_against_every_context_node():
    """meeting (cells around the flagged nodes) against the dense distance and step matrices of
    the flagged and context nodes written plainly, on nodes of a hexagonal patch scattered over a
    few rods (many close pairs, near and far in the lattice)."""
    rng = np.random.default_rng(11)
    relaxer = SimpleNamespace(settings=RelaxSettings())
    radius = min(0.7, 0.6 + 0.5 * 0.2) * R
    hits = 0
    for _ in range(8):
        growth = Growth(HexLattice, device="cpu", capacity=128)
        coords = np.concatenate([HexLattice.ring_coords(k) for k in range(5)])
        ids = growth.add(coords, 0, R)
        growth.place(ids, rng.uniform(-3, 3, (len(ids), 3)) * [R, R, 0.2 * R], NODE_FIXED)
        growth.set_state(ids[rng.random(len(ids)) < 0.1], NODE_UNBORN)
        new = ids[-24:]  # ring 4
        flagged = np.sort(rng.choice(new, 10, replace=False))
        context = ids[growth.state[ids] != NODE_UNBORN]
        gap = np.linalg.norm(growth.positions(flagged)[:, None] - growth.positions(context)[None], axis=2)
        far = HexLattice.steps(growth.coords[flagged][:, None], growth.coords[context][None]) >= 3
        met = (gap < radius) & far
        want = np.union1d(flagged[met.any(axis=1)], np.intersect1d(context[met.any(axis=0)], new))
        got = meeting(growth, new, ids, R, relaxer, flagged)
        np.testing.assert_array_equal(got, want)
        hits += len(want)
    assert hits
