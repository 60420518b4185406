"""A round's uploads (warpgrid.growth.nodes, kernels.buffers): the scatter kernels against numpy,
the packed upload's views, add() placing its nodes as add-then-place does, and the topology kept
only while no node changes."""

from types import SimpleNamespace

import numpy as np
import pytest
import warp as wp
from warpgrid.kernels.buffers import scatter_nodes_kernel, scatter_rows_kernel

from warpgrid.growth import NODE_FIXED, NODE_FREE, NODE_UNBORN, Growth, HexLattice, QuadLattice
from warpgrid.growth.lattice import unique_coords


def buffers(rng, n, m, device):
    """Random node buffers (host copies and device arrays): links, rests, positions, anchors, states."""
    host = [rng.integers(-1, n, (n, m)).astype(np.int32), rng.uniform(0, 2, (n, m)).astype(np.float32),
            rng.normal(size=(n, 3)).astype(np.float32), rng.normal(size=(n, 3)).astype(np.float32),
            rng.integers(0, 3, n).astype(np.int32)]
    dtypes = [wp.int32, float, wp.vec3, wp.vec3, wp.int32]
    return host, [wp.array(a, dtype=t, device=device) for a, t in zip(host, dtypes)]


def test_scatter_rows_writes_links_and_places_the_last_rows_as_numpy(device):
    rng = np.random.default_rng(1)
    n, m, k, first = 40, 6, 15, 9
    (link, rest, x, anchor, state), out = buffers(rng, n, m, device)
    ids = rng.choice(n, k, replace=False).astype(np.int32)
    links, rests = rng.integers(-1, n, (k, m)).astype(np.int32), rng.uniform(0, 2, (k, m)).astype(np.float32)
    points = rng.normal(size=(12, 4)).astype(np.float32)
    rows = rng.choice(12, k - first, replace=False).astype(np.int32)
    wp.launch(scatter_rows_kernel, dim=(k, m), device=device,
              inputs=[wp.array(ids, dtype=wp.int32, device=device), wp.array(links, dtype=wp.int32, device=device),
                      wp.array(rests, dtype=float, device=device), first,
                      wp.array(rows, dtype=wp.int32, device=device), wp.array(points, dtype=wp.vec4, device=device),
                      NODE_FREE], outputs=out)
    link[ids], rest[ids] = links, rests
    x[ids[first:]] = anchor[ids[first:]] = points[rows, :3]
    state[ids[first:]] = NODE_FREE
    for want, got in zip((link, rest, x, anchor, state), out, strict=True):
        np.testing.assert_array_equal(got.numpy(), want)


def test_scatter_nodes_places_ids_at_their_rows_as_numpy(device):
    rng = np.random.default_rng(2)
    (_, _, x, anchor, state), out = buffers(rng, 30, 4, device)
    ids = rng.choice(30, 10, replace=False).astype(np.int32)
    rows = rng.choice(16, 10, replace=False).astype(np.int32)
    points = rng.normal(size=(16, 4)).astype(np.float32)
    wp.launch(scatter_nodes_kernel, dim=10, device=device,
              inputs=[wp.array(ids, dtype=wp.int32, device=device), wp.array(rows, dtype=wp.int32, device=device),
                      wp.array(points, dtype=wp.vec4, device=device), NODE_FIXED], outputs=out[2:])
    x[ids] = anchor[ids] = points[rows, :3]
    state[ids] = NODE_FIXED
    for want, got in zip((x, anchor, state), out[2:], strict=True):
        np.testing.assert_array_equal(got.numpy(), want)


def test_one_upload_gives_back_each_part(device):
    rng = np.random.default_rng(3)
    growth = Growth(HexLattice, device=device, capacity=16)
    parts = [(rng.integers(-9, 9, 7).astype(np.int32), wp.int32), (rng.normal(size=(5, 6)).astype(np.float32), float),
             (np.zeros(0, dtype=np.int32), wp.int32), (rng.normal(size=(3, 4)).astype(np.float32), wp.vec4)]
    views = growth._upload(*parts)
    assert views[0]._ref.size == 7 + 30 + 12 and all(v._ref is views[0]._ref for v in views)  # one buffer, held
    for (part, _), view in zip(parts, views, strict=True):
        np.testing.assert_array_equal(view.numpy().reshape(part.shape), part)


def device_rows(growth):
    n = growth.count
    return (growth.node_link.numpy()[:n], growth.node_rest.numpy()[:n], growth.node_x.numpy()[:n],
            growth.node_anchor.numpy()[:n], growth.node_state.numpy()[:n] != NODE_UNBORN)


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_add_with_points_is_add_then_place(device, lattice):
    """Placing in add (host points, or the device's at rows) leaves every buffer as add, then
    place: the device links those of the host, the placed nodes where they were put."""
    rng = np.random.default_rng(4)
    coords = unique_coords(rng.integers(-6, 7, size=(120, 2)))
    parts = np.array_split(coords[rng.permutation(len(coords))], 4)
    plain, packed = Growth(lattice, device=device, capacity=8), Growth(lattice, device=device, capacity=8)
    for k, part in enumerate(parts):
        points = rng.normal(size=(len(part) + 5, 4)).astype(np.float32)
        rows = rng.choice(len(points), len(part), replace=False)
        state = NODE_FIXED if k % 2 else NODE_FREE
        rest = rng.uniform(0.5, 2.0, len(part))
        ids = plain.add(part, k, rest)
        plain.place(ids, points[rows, :3], state)
        if k == 3:  # unborn
            packed.add(part, k, rest)
            plain.set_state(ids, NODE_UNBORN)
        elif k == 2:
            packed.add(part, k, rest, points[rows, :3].astype(np.float64), state)
        else:
            packed.add(part, k, rest, wp.array(points, dtype=wp.vec4, device=device), state, rows=rows)
    got, want = device_rows(packed), device_rows(plain)
    np.testing.assert_array_equal(got[0], packed.link[: packed.count])
    np.testing.assert_array_equal(got[1], packed.rest[: packed.count].astype(np.float32))
    for a, b in zip(got[:2], want[:2]):
        np.testing.assert_array_equal(a, b)
    placed = got[4]
    np.testing.assert_array_equal(placed, want[4])
    for a, b in zip(got[2:4], want[2:4]):
        np.testing.assert_array_equal(a[placed], b[placed])
    np.testing.assert_array_equal(packed.state, plain.state)
    assert packed.alive_count == plain.alive_count


def test_place_reads_host_points_at_rows_and_refuses_a_wrong_count(device):
    """Host points are read at `rows` as the device's are; points for another number of nodes than
    are placed (in place or in add) are an error, not a silent shift."""
    rng = np.random.default_rng(6)
    coords = unique_coords(rng.integers(-4, 5, size=(30, 2)))
    at_rows, plain = Growth(HexLattice, device=device, capacity=8), Growth(HexLattice, device=device, capacity=8)
    points = rng.normal(size=(len(coords) + 3, 3))
    rows = rng.choice(len(points), len(coords), replace=False)
    for growth in (at_rows, plain):
        ids = growth.add(coords, 0, 1.0)
    at_rows.place(ids, points, NODE_FIXED, rows=rows)
    plain.place(ids, points[rows], NODE_FIXED)
    np.testing.assert_array_equal(at_rows.node_x.numpy(), plain.node_x.numpy())
    with pytest.raises(ValueError, match="positions for"):
        plain.place(ids, points, NODE_FIXED)
    with pytest.raises(ValueError, match="positions for"):
        plain.add(coords + 20, 1, 1.0, points, NODE_FIXED)


def test_topology_is_kept_only_while_no_node_changes(device):
    """A cached topology is the one made afresh after any add, place, drop or fix (the cache would
    go stale otherwise); asked twice with nothing changed it is the same object."""
    rng = np.random.default_rng(5)
    growth = Growth(HexLattice, device=device, capacity=8)
    coords = unique_coords(rng.integers(-5, 6, size=(90, 2)))
    for part in np.array_split(coords, 3):
        ids = growth.add(part, 0, 1.0)
        growth.topology()
        growth.place(ids[5:], rng.normal(size=(len(ids) - 5, 3)), NODE_FIXED)
        for _ in range(4):
            first = growth.topology()
            assert growth.topology() is first
            for a, b in zip(first, growth._make_topology(), strict=True):
                np.testing.assert_array_equal(a, b)
            state = int(rng.choice([NODE_UNBORN, NODE_FIXED, NODE_FREE]))
            growth.set_state(rng.choice(growth.count, 6, replace=False), state)
    first = growth.topology()
    growth.to_grid(SimpleNamespace(to_world=lambda x: x), 1.0, method="test", meta={})
    assert growth.topology() is not first  # the grid took the arrays: a later edit of it cannot reach here
