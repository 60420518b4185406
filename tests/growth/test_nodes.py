"""Growth's bookkeeping (warpgrid.growth.nodes) against plain per-node loops on small random
lattices: the links and rest lengths of new nodes, the mirror stencils, the ids of placed nodes."""

import numpy as np
import pytest

from warpgrid.growth import NODE_FIXED, NODE_FREE, NODE_UNBORN, Growth, HexLattice, QuadLattice
from warpgrid.growth.lattice import unique_coords


def batches(rng, lattice):
    """Three batches of distinct random coordinates, with their three kinds of rest length."""
    coords = unique_coords(rng.integers(-7, 8, size=(160, 2)))
    coords = coords[rng.permutation(len(coords))]
    parts = np.array_split(coords, 3)
    symmetric = lambda a, b: 1.0 + 0.1 * np.abs(a + b).sum(axis=1)  # noqa: E731
    return [(parts[0], 1.5), (parts[1], rng.uniform(0.5, 2.0, len(parts[1]))), (parts[2], symmetric)]


def plain_links(lattice, steps):
    """Links and rest lengths as the per-node rule says: every pair of lattice neighbours linked;
    a rod to an older node takes the new node's rest length, one inside its batch the mean of
    both, or ``rest(a, b)``."""
    at, links, rests, count = {}, {}, {}, 0
    m = len(lattice.directions)
    for coords, rest in steps:
        ids = range(count, count + len(coords))
        at.update({tuple(c): i for c, i in zip(coords.tolist(), ids)})
        own = dict(zip(ids, np.broadcast_to(rest, len(coords)).tolist())) if not callable(rest) else {}
        for c, i in zip(coords.tolist(), ids):
            for k, d in enumerate(lattice.directions.tolist()):
                j = at.get((c[0] + d[0], c[1] + d[1]))
                if j is None:
                    continue
                if callable(rest):
                    value = float(rest(np.array([c]), np.array([[c[0] + d[0], c[1] + d[1]]]))[0])
                else:
                    value = own[i] if j < count else 0.5 * (own[i] + own[j])
                links[i, k], links[j, (k + m // 2) % m] = j, i
                rests[i, k] = rests[j, (k + m // 2) % m] = value
        count += len(coords)
    link = np.full((count, m), -1)
    rest = np.zeros((count, m))
    for key, j in links.items():
        link[key], rest[key] = j, rests[key]
    return link, rest


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_new_nodes_link_to_every_neighbour_as_the_plain_rule(device, lattice):
    rng = np.random.default_rng(6)
    steps = batches(rng, lattice)
    growth = Growth(lattice, device=device, capacity=8)
    for round_index, (coords, rest) in enumerate(steps):
        ids = growth.add(coords, round_index, rest)
        np.testing.assert_array_equal(growth.coords[ids], coords)
    link, rest = plain_links(lattice, steps)
    n = growth.count
    np.testing.assert_array_equal(growth.link[:n], link)
    np.testing.assert_array_equal(growth.rest[:n], rest)
    np.testing.assert_array_equal(growth.node_link.numpy()[:n], link)
    np.testing.assert_array_equal(growth.node_rest.numpy()[:n], rest.astype(np.float32))


def test_a_coordinate_taken_or_repeated_is_refused_and_the_index_kept(device):
    growth = Growth(HexLattice, device=device, capacity=8)
    growth.add(np.array([[0, 0], [1, 0]]), 0, 1.0)
    with pytest.raises(ValueError, match=r"\(1, 0\) exists already"):
        growth.add(np.array([[2, 0], [1, 0]]), 1, 1.0)
    with pytest.raises(ValueError, match=r"\(3, 0\) exists already"):
        growth.add(np.array([[2, 0], [3, 0], [3, 0]]), 1, 1.0)
    assert growth.count == 2
    np.testing.assert_array_equal(growth.index.get(np.array([[2, 0], [3, 0]])), [-1, -1])
    np.testing.assert_array_equal(growth.add(np.array([[2, 0], [3, 0]]), 1, 1.0), [2, 3])


def plain_stencils(growth, coords):
    """Per new node, per direction k: the rhombus (A, B, C) where B = D + s_k, C = D + s_k+1 and
    A = B + C - D are placed; without any, the lines (D + 2 s_k, D + s_k, -1); used ones first."""
    dirs = growth.lattice.directions.tolist()
    m = len(dirs)
    out = np.full((len(coords), m, 3), -1)

    def placed(c):
        return int(growth.placed(np.array(c)))

    for row, (q, r) in enumerate(coords.tolist()):
        rhombi, lines = [], []
        for k in range(m):
            (dq, dr), (eq, er) = dirs[k], dirs[(k + 1) % m]
            a, b, c = placed([q + dq + eq, r + dr + er]), placed([q + dq, r + dr]), placed([q + eq, r + er])
            if a >= 0 and b >= 0 and c >= 0:
                rhombi.append((a, b, c))
            beyond = placed([q + 2 * dq, r + 2 * dr])
            if beyond >= 0 and b >= 0:
                lines.append((beyond, b, -1))
        used = rhombi or lines
        if used:
            out[row, :len(used)] = used
    return out


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_stencils_are_the_plain_rhombi_or_lines_of_placed_nodes(lattice):
    rng = np.random.default_rng(7)
    growth = Growth(lattice, device="cpu", capacity=8)
    coords = unique_coords(rng.integers(-6, 7, size=(110, 2)))
    ids = growth.add(coords, 0, 1.0)
    growth.place(ids, rng.normal(size=(len(ids), 3)), NODE_FIXED)
    growth.set_state(rng.choice(ids, 20, replace=False), NODE_UNBORN)
    queries = unique_coords(rng.integers(-8, 9, size=(150, 2)))
    want = plain_stencils(growth, queries)
    np.testing.assert_array_equal(growth.stencils(queries), want)
    assert (want[:, 0, 2] >= 0).any() and ((want[:, 0, 0] >= 0) & (want[:, 0, 2] < 0)).any()


def test_placed_is_minus_one_where_no_node_is_or_it_was_dropped():
    growth = Growth(HexLattice, device="cpu", capacity=16)
    coords = np.stack(np.meshgrid(np.arange(4), np.arange(4), indexing="ij"), axis=-1).reshape(-1, 2)
    ids = growth.add(coords, 0, 1.0)
    assert growth.count == growth.capacity  # the last slot is a placed node: a -1 reads its state
    growth.place(ids, np.zeros((len(ids), 3)), NODE_FIXED)
    growth.set_state(ids[1:2], NODE_UNBORN)
    got = growth.placed(np.array([[[0, 0], [0, 1]], [[3, 3], [9, 9]], [[5, 5], [-9, 0]]]))
    np.testing.assert_array_equal(got, [[0, -1], [15, -1], [-1, -1]])


def test_the_device_knows_which_nodes_are_placed_after_any_state_changes(device):
    """set_state writes the device only where a node is dropped or placed; the kernels' one
    question, placed or not, has the host's answer after any sequence of fixing, freeing and
    dropping (repeated ids included)."""
    rng = np.random.default_rng(3)
    growth = Growth(HexLattice, device=device, capacity=16)
    ids = growth.add(unique_coords(rng.integers(-5, 6, size=(80, 2))), 0, 1.0)
    growth.place(ids[: len(ids) // 2], rng.normal(size=(len(ids) // 2, 3)), NODE_FREE)
    for _ in range(30):
        growth.set_state(rng.choice(ids, rng.integers(1, 12)), int(rng.choice([NODE_UNBORN, NODE_FIXED, NODE_FREE])))
        placed = growth.node_state.numpy()[: growth.count] != NODE_UNBORN
        np.testing.assert_array_equal(placed, growth.state[: growth.count] != NODE_UNBORN)
    assert growth.alive_count == np.count_nonzero(growth.state != NODE_UNBORN)


def plain_topology(growth):
    """Rods and faces of the placed nodes as coordinates say: a rod for each pair of placed
    lattice neighbours, from its end of lower id in direction order; a face for each cell face
    (``cell_faces``) whose corners are all placed, the faces of one kind anchor by anchor."""
    alive = [i for i in range(growth.count) if growth.state[i] != NODE_UNBORN]
    new = {i: n for n, i in enumerate(alive)}
    at = {tuple(growth.coords[i].tolist()): new[i] for i in alive}
    rods, rest = [], []
    for i in alive:
        for k, d in enumerate(growth.lattice.directions.tolist()):
            j = at.get((growth.coords[i, 0] + d[0], growth.coords[i, 1] + d[1]))
            if j is not None and j > new[i]:
                rods.append((new[i], j))
                rest.append(growth.rest[i, k])
    cells = growth.lattice.cell_faces(np.zeros((1, 2), dtype=np.int64)).tolist()
    faces = []
    for face in cells:
        for i in alive:
            corners = [at.get((growth.coords[i, 0] + a, growth.coords[i, 1] + b)) for a, b in face]
            if None not in corners:
                faces.append(corners)
    return np.array(alive), np.array(rods).reshape(-1, 2), np.array(rest), np.array(faces).reshape(-1, len(cells[0]))


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_topology_is_the_plain_rods_and_faces_of_the_placed_nodes(lattice):
    """From the link table, as the coordinates give them: dropped nodes and never placed ones
    are no corners (a quad's far corner is reached through a dropped one too)."""
    rng = np.random.default_rng(11)
    coords = np.stack(np.meshgrid(np.arange(-5, 6), np.arange(-5, 6), indexing="ij"), axis=-1).reshape(-1, 2)
    growth = Growth(lattice, device="cpu", capacity=8)
    for part in np.array_split(coords[rng.permutation(len(coords))], 3):
        growth.add(part, 0, rng.uniform(0.5, 2.0, len(part)))
    ids = np.arange(growth.count)
    growth.place(ids[10:], rng.normal(size=(growth.count - 10, 3)), NODE_FIXED)
    growth.set_state(rng.choice(ids[10:], 25, replace=False), NODE_UNBORN)
    got, want = growth.topology(), plain_topology(growth)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)
    assert got[1].dtype == got[3].dtype == np.int64 and len(got[3]) > 20


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_colour_classes_split_the_movers_by_the_colour_of_their_coordinates(lattice):
    """The colours kept from add (through the buffers' growth) are the lattice's of the coordinates."""
    rng = np.random.default_rng(12)
    growth = Growth(lattice, device="cpu", capacity=8)
    for round_index, (coords, rest) in enumerate(batches(rng, lattice)):
        growth.add(coords, round_index, rest)
    movers = np.sort(rng.choice(growth.count, 60, replace=False))
    colour = lattice.colour(growth.coords[movers])
    got = growth.colour_classes(movers)
    assert len(got) == lattice.colours
    for c, ids in enumerate(got):
        np.testing.assert_array_equal(ids, movers[colour == c])
