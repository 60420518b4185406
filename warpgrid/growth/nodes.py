"""The growing lattice: capacity-sized node buffers on the device plus their host bookkeeping.

Both methods add nodes round by round through this one class. Device arrays (positions, motion
anchors, links, rest lengths, states) are allocated once and grown geometrically; a round uploads
only the rows it touched, so its cost follows the front, not the whole grid.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..arrays import distinct
from ..grid import Grid
from ..kernels import buffers
from ..kernels.buffers import NODE_FIXED, NODE_FREE, NODE_UNBORN, gather_points_kernel
from ..kernels.mirror import mirror_predict_kernel
from .lattice import LatticeIndex, cell_steps, face_walks

__all__ = ["Growth", "NODE_FIXED", "NODE_FREE", "NODE_UNBORN"]

NODE_UNBORN, NODE_FIXED, NODE_FREE = int(NODE_UNBORN), int(NODE_FIXED), int(NODE_FREE)


class Growth:
    """Nodes of a lattice being grown on a surface.

    Parameters
    ----------
    lattice : HexLattice or QuadLattice
        The predetermined topology.
    device : warp device
    capacity : int
        Initial number of node slots; doubled whenever it runs out.
    """

    # device buffers, one row per node slot (capacity rows); what the kernels read and write
    node_x: wp.array  # (capacity,) vec3: positions [m], the surface's local frame
    node_anchor: wp.array  # (capacity,) vec3: centre of each node's motion limit (eq. 15) [m]
    node_state: wp.array  # (capacity,) int32: NODE_UNBORN or placed (a placed node's FIXED or FREE may
    # lag the host's `state`: no kernel asks which, see set_state)
    node_link: wp.array  # (capacity, links_per_node) int32: lattice neighbour per direction, -1 none
    node_rest: wp.array  # (capacity, links_per_node) float32: rest length R_ij of each link [m]
    # host bookkeeping, the same rows
    coords: np.ndarray  # (capacity, 2) int64: lattice coordinates
    rounds: np.ndarray  # (capacity,) int64: the ring or front that created the node, -1 unused
    state: np.ndarray  # (capacity,) int32: NODE_UNBORN, NODE_FIXED or NODE_FREE
    colour: np.ndarray  # (capacity,) int8: lattice.colour of the coordinates, for colour_classes
    link: np.ndarray  # (capacity, links_per_node) int32: as node_link
    rest: np.ndarray  # (capacity, links_per_node) float64: as node_rest, exact

    def __init__(self, lattice, *, device, capacity: int = 1024):
        self.lattice = lattice
        self.device = device
        self.links_per_node = len(lattice.directions)
        dirs = lattice.directions
        self._stencil_offsets = np.concatenate([dirs, dirs + np.roll(dirs, -1, axis=0), 2 * dirs])  # see stencils
        self._cell_steps = None  # lattice.cell_steps on the device, made when first asked
        self._face_walks = face_walks(lattice)  # see _faces
        self.count = 0
        self.alive_count = 0  # placed nodes (not unborn)
        self.index = LatticeIndex()
        self._topology = None  # topology(), while no node is added, placed or dropped
        self.coords = self.rounds = self.state = self.colour = self.link = self.rest = None
        self.node_x = self.node_anchor = self.node_state = self.node_link = self.node_rest = None
        self._allocate(max(int(capacity), 16))

    # ---- storage -----------------------------------------------------------------------------

    def _allocate(self, capacity: int):
        """(Re)allocate every buffer for `capacity` nodes, keeping the first `count` rows."""
        old, m, d = self.count, self.links_per_node, self.device
        self.capacity = capacity

        def host(previous, shape_tail, dtype, fill):
            array = np.full((capacity, *shape_tail), fill, dtype=dtype)
            if previous is not None:
                array[:old] = previous[:old]
            return array

        def device(previous, array):
            if previous is not None and old:
                wp.copy(array, previous, count=old * (m if array.ndim == 2 else 1))
            return array

        self.coords = host(self.coords, (2,), np.int64, 0)
        self.rounds = host(self.rounds, (), np.int64, -1)
        self.state = host(self.state, (), np.int32, NODE_UNBORN)
        self.colour = host(self.colour, (), np.int8, 0)
        self.link = host(self.link, (m,), np.int32, -1)
        self.rest = host(self.rest, (m,), np.float64, 0.0)  # float64 on the host: rod_rest is exact
        self.node_x = device(self.node_x, wp.zeros(capacity, dtype=wp.vec3, device=d))
        self.node_anchor = device(self.node_anchor, wp.zeros(capacity, dtype=wp.vec3, device=d))
        self.node_state = device(self.node_state, wp.zeros(capacity, dtype=wp.int32, device=d))
        self.node_link = device(self.node_link, wp.full((capacity, m), -1, dtype=wp.int32, device=d))
        self.node_rest = device(self.node_rest, wp.zeros((capacity, m), dtype=float, device=d))

    # ---- adding nodes ------------------------------------------------------------------------

    def add(self, coords: np.ndarray, round_index, rest, x=None, state: int = NODE_FIXED,
            rows: np.ndarray | None = None) -> np.ndarray:
        """Create nodes at lattice `coords` and link them to every existing or new lattice
        neighbour; unborn (not yet placed), or with `x` placed there in `state` in the same upload
        and launch (x and rows as for :meth:`place`).

        round_index : int or (M,) ints
            The round (ring, front) that creates each node.
        rest : float, (M,) array or callable
            Rest length [m] of the new rods: per new node (a rod to an older node takes the new
            node's, a rod inside the batch the mean of both), or ``rest(coords_a, coords_b)`` per
            rod, vectorised over (P, 2) coordinate arrays.

        Returns (M,) int64 node ids. Coordinates that already exist (or were dropped) are an error,
        and so are points (x, or rows) for another number of nodes.
        """
        coords = np.asarray(coords, dtype=np.int64).reshape(-1, 2)
        # the points first: a wrong count is refused before anything changes
        points = self._points(np.zeros((0, 3)) if x is None else x, rows, 0 if x is None else len(coords))
        rod_rest = rest if callable(rest) else None
        rest = None if rod_rest else np.broadcast_to(np.asarray(rest, dtype=np.float64), (len(coords),))
        n0, n1 = self.count, self.count + len(coords)
        if n1 > self.capacity:
            self._allocate(max(2 * self.capacity, n1))
        ids = np.arange(n0, n1)
        clash = self.index.insert(coords, ids)
        if clash >= 0:
            raise ValueError(f"lattice node {tuple(coords[clash].tolist())} exists already")
        self.coords[n0:n1] = coords
        self.rounds[n0:n1] = round_index
        self.colour[n0:n1] = self.lattice.colour(coords)
        self.count = n1
        m = self.links_per_node
        neighbour = self.index.around(coords, self.lattice.directions).T  # (M, m)
        self.link[n0:n1] = neighbour  # new rows (all -1 before): a rod inside the batch set from both ends
        at = np.flatnonzero(neighbour >= 0)  # row * m + k, so the rods' flat slots are n0 * m + at
        row, j = at // m, self.link[n0:n1].reshape(-1)[at].astype(np.int64)
        if rod_rest is not None:
            value = np.asarray(rod_rest(coords[row], self.coords[j]), dtype=np.float64)
        else:  # to an older node the new node's rest length, inside the batch the mean of both
            value = np.where(j < n0, rest[row], 0.5 * (rest[row] + rest[np.maximum(j - n0, 0)]))
        self.rest.reshape(-1)[n0 * m + at] = value
        older = np.flatnonzero(j < n0)
        j_older = j[older]
        back = j_older * m + (at[older] + m // 2) % m  # the older end's flat slot, direction k + m / 2
        self.link.reshape(-1)[back], self.rest.reshape(-1)[back] = n0 + row[older], value[older]
        if x is not None:
            self._count_alive(ids, state)
        self._scatter(np.concatenate([distinct(j_older), ids]).astype(np.int32), points, state)
        self._changed()
        return ids

    def _scatter(self, ids: np.ndarray, points: tuple[list, wp.array | None], state: int):
        """Write the link rows of nodes `ids` (int32) on the device and place the last of them at
        `points` (:meth:`_points`): one upload, one launch."""
        if not len(ids):
            return
        points, x = points
        views = self._upload((ids, wp.int32), (self.link[ids], wp.int32), (self.rest[ids].astype(np.float32), float),
                             *points)
        slots, links, rests, at = views[:4]
        wp.launch(buffers.scatter_rows_kernel, dim=(len(ids), self.links_per_node),
                  inputs=[slots, links, rests, len(ids) - len(at), at, views[4] if x is None else x, state],
                  outputs=[self.node_link, self.node_rest, self.node_x, self.node_anchor, self.node_state],
                  device=self.device)

    @staticmethod
    def _points(x, rows, count: int) -> tuple[list, wp.array | None]:
        """The parts to upload for placing `count` nodes at x (as :meth:`place` takes it, read at
        `rows` where given): their rows of x, then x where it is on the host (as vec4); and x where
        it is on the device already, else None. ValueError where x (or rows) holds another number."""
        if isinstance(x, wp.array):
            parts, on_device = [(np.asarray(rows, dtype=np.int32).reshape(-1), wp.int32)], x
        else:
            x = np.asarray(x, dtype=np.float32).reshape(-1, 3)
            x = x if rows is None else x[np.asarray(rows, dtype=np.int64)]
            parts = [(np.arange(len(x), dtype=np.int32), wp.int32), (np.c_[x, np.zeros(len(x), np.float32)], wp.vec4)]
            on_device = None
        if len(parts[0][0]) != count:
            raise ValueError(f"Growth: {len(parts[0][0])} positions for {count} nodes")
        return parts, on_device

    def _upload(self, *parts: tuple[np.ndarray, type]) -> list[wp.array]:
        """(host array, warp dtype) pairs of 4-byte items (int32, float32; a vector dtype takes the
        last axis) copied to the device in one upload: a view of each part, each holding the one
        buffer (as Warp's own slices do), so a round's rows cost one host-to-device step, not one
        per part."""
        flat = [np.ascontiguousarray(a).reshape(-1).view(np.int32) for a, _ in parts]
        buffer = wp.array(np.concatenate(flat), dtype=wp.int32, device=self.device)
        views, start = [], 0
        for (part, dtype), items in zip(parts, flat):
            shape = part.shape[:-1] if wp.types.type_is_vector(dtype) else part.shape
            view = wp.array(ptr=buffer.ptr + 4 * start, dtype=dtype, shape=shape, device=self.device)
            view._ref = buffer  # the view owns no memory: it keeps its buffer alive
            views.append(view)
            start += len(items)
        return views

    def place(self, ids: np.ndarray, x, state: int, rows: np.ndarray | None = None):
        """Put nodes `ids` at positions x (local frame); x is also their motion anchor. x: (M, 3) on
        the host, or on the device as ``fronts.project_front`` leaves its points ((P,) vec4, the
        position in xyz) read at `rows` (M,), so the points need not travel up again."""
        ids = np.asarray(ids, dtype=np.int32)
        if not len(ids):
            return
        self._count_alive(ids, state)
        points, x = self._points(x, rows, len(ids))
        views = self._upload((ids, wp.int32), *points)
        wp.launch(buffers.scatter_nodes_kernel, dim=len(ids), inputs=[*views[:2], views[2] if x is None else x, state],
                  outputs=[self.node_x, self.node_anchor, self.node_state], device=self.device)

    def set_state(self, ids: np.ndarray, state: int):
        """Fix, free or drop nodes `ids`. The kernels ask only whether a node is placed, so only
        the nodes dropped or placed by it are written on the device (fixing or freeing a ring
        costs no launch)."""
        ids = np.asarray(ids, dtype=np.int32)
        if not len(ids):
            return
        changed = ids[(self.state[ids] != NODE_UNBORN) != (state != NODE_UNBORN)]
        self._count_alive(ids, state)
        if len(changed):
            wp.launch(buffers.set_state_kernel, dim=len(changed),
                      inputs=[wp.array(changed, dtype=wp.int32, device=self.device), state],
                      outputs=[self.node_state], device=self.device)

    def _count_alive(self, ids: np.ndarray, state: int):
        """Set the host state of `ids` and keep `alive_count` in step."""
        before = np.count_nonzero(self.state[ids] != NODE_UNBORN)
        self.state[ids] = state
        after = len(ids) if state != NODE_UNBORN else 0
        if after != before:  # one state for all: some ids were placed or dropped
            self._changed()
        self.alive_count += after - before

    def _changed(self):
        """Nodes were added, placed or dropped: the cached topology is stale."""
        self._topology = None

    def anchor_here(self, ids: np.ndarray):
        """Re-centre the motion limit of nodes `ids` on where they are now."""
        ids = np.asarray(ids, dtype=np.int32)
        if len(ids):
            wp.launch(buffers.anchor_here_kernel, dim=len(ids),
                      inputs=[wp.array(ids, dtype=wp.int32, device=self.device), self.node_x],
                      outputs=[self.node_anchor], device=self.device)

    # ---- prediction --------------------------------------------------------------------------

    def stencils(self, coords: np.ndarray) -> np.ndarray:
        """(M, K, 3) mirror stencils (A, B, C) for new nodes at `coords`, from placed nodes only.

        Rhombus rule: B and C are neighbours of D in consecutive directions and A = B + C - D
        (Fig. 4b, Fig. 11d). Without any rhombus, line continuation (A, B, -1) with B = D + s and
        A = D + 2 s. Used slots come first, in direction order; unused slots have A = -1.
        """
        coords = np.asarray(coords, dtype=np.int64).reshape(-1, 2)
        m, n = self.links_per_node, len(coords)
        near = self.placed(coords, self._stencil_offsets[:2 * m])  # (2m, M): D + s_k, D + s_k + s_k+1
        b, a = near[:m], near[m:]
        c = b[(np.arange(m) + 1) % m]  # neighbour in direction k + 1
        use = (a >= 0) & (b >= 0) & (c >= 0)
        lines = np.flatnonzero(~use.any(axis=0))  # without a rhombus: (D + 2 s_k, B, -1), the lines
        if len(lines):
            a[:, lines] = self.placed(coords[lines], self._stencil_offsets[2 * m:])
            c[:, lines] = -1
            use[:, lines] = (a[:, lines] >= 0) & (b[:, lines] >= 0)
        slot = use.astype(np.int8)  # after the loop: 1 + the slot of each used stencil in its row
        for k in range(1, m):
            slot[k] += slot[k - 1]
        at = np.flatnonzero(use)  # k * M + row
        dest = 3 * (at % n * m + slot.reshape(-1)[at] - 1)
        out = np.full(n * m * 3, -1, dtype=np.int32)
        for corner, ids in enumerate((a, b, c)):
            out[dest + corner] = ids.reshape(-1)[at]
        return out.reshape(n, m, 3)

    def colour_classes(self, movers: np.ndarray) -> list[np.ndarray]:
        """`movers` split by lattice colour: no two nodes of a class are lattice neighbours."""
        colour = self.colour[movers]
        return [movers[colour == c] for c in range(self.lattice.colours)]

    def placed(self, coords: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
        """Ids of the placed nodes at `coords` (..., 2), -1 where none is (or it was dropped); with
        `offsets` (K, 2), at ``coords[m] + offsets[k]`` ((K, M), ``LatticeIndex.around``)."""
        ids = self.index.get(coords) if offsets is None else self.index.around(coords, offsets)
        return np.where(self.state[ids] != NODE_UNBORN, ids, -1)  # a -1 reads some slot's state and stays -1

    def cell_steps(self) -> tuple[wp.array, wp.array, wp.array]:
        """``lattice.cell_steps`` as int32 arrays on the device, made once."""
        if self._cell_steps is None:
            self._cell_steps = tuple(wp.array(a, dtype=wp.int32, device=self.device) for a in cell_steps(self.lattice))
        return self._cell_steps

    def predict(self, stencils: np.ndarray) -> wp.array:
        """(M,) vec3 predicted positions (local frame) from stencils, left on the device for the
        pull-back (``fronts.project_front``)."""
        out = wp.empty(len(stencils), dtype=wp.vec3, device=self.device)  # the kernel writes every entry
        wp.launch(mirror_predict_kernel, dim=len(stencils),
                  inputs=[self.node_x, wp.array(stencils, dtype=wp.int32, device=self.device)],
                  outputs=[out], device=self.device)
        return out

    # ---- reading back ------------------------------------------------------------------------

    def alive(self) -> np.ndarray:
        """(N,) ids of placed nodes."""
        return np.flatnonzero(self.state[: self.count] != NODE_UNBORN)

    def positions(self, ids=None) -> np.ndarray:
        """float64 positions (local frame), copied: of all slots (count, 3), or of node `ids`
        (any shape -> shape + (3,)), gathered on the device so only those travel to the host."""
        if ids is None:
            return np.array(self.node_x.numpy()[: self.count], dtype=np.float64)
        ids = np.asarray(ids, dtype=np.int64)
        if not ids.size:
            return np.zeros(ids.shape + (3,))
        return self.gather(ids.reshape(-1)).numpy().astype(np.float64).reshape(ids.shape + (3,))

    def gather(self, ids: np.ndarray) -> wp.array:
        """(M,) vec3 positions of nodes `ids` (M,), copied on the device."""
        out = wp.empty(len(ids), dtype=wp.vec3, device=self.device)
        if len(ids):
            wp.launch(gather_points_kernel, dim=len(ids), device=self.device,
                      inputs=[self.node_x, wp.array(np.asarray(ids, dtype=np.int32), dtype=wp.int32,
                                                    device=self.device)], outputs=[out])
        return out

    def topology(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(alive ids, rods, rod rest lengths, faces) of the placed nodes, with rods and faces
        indexing into the alive ids. Both come from the link table: each rod once, from its end of
        lower id, in link order; the faces of each cell face in turn (``face_walks``), anchor by anchor.
        Kept until a node is added, placed or dropped (CBPM asks for its quads, then the grid): the
        arrays are shared, not to be modified."""
        if self._topology is None:
            self._topology = self._make_topology()
        return self._topology

    def _make_topology(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        alive, m = self.alive(), self.links_per_node
        remap = np.full(self.count + 1, -1, dtype=np.int32)  # the last slot, -1, is what a link -1 reads
        remap[alive] = np.arange(len(alive), dtype=np.int32)
        link = remap[self.link[alive]]  # (N, m) placed neighbours as alive indices (remap keeps the ids' order)
        at = np.flatnonzero(link > np.arange(len(alive), dtype=np.int32)[:, None])
        rods = np.empty((len(at), 2), dtype=np.int64)
        rods[:, 0], rods[:, 1] = at // m, link.reshape(-1)[at]
        return alive, rods, self.rest[alive].reshape(-1)[at], self._faces(link)

    def _faces(self, link: np.ndarray) -> np.ndarray:
        """(F, C) faces of the placed nodes, from their links as alive indices (N, m): a face where
        each corner's walk from its anchor ends at a placed node (a walk of two steps passes
        another corner of the face, so one broken at its first step is dropped anyway)."""
        anchors = np.arange(len(link), dtype=np.int32)
        faces = []
        for walks in self._face_walks.tolist():
            corners = []
            for first, second in walks:
                at = anchors if first < 0 else link[:, first]
                corners.append(at if second < 0 else np.where(at >= 0, link[at, second], -1))
            faces.append((corners, np.flatnonzero(np.logical_and.reduce([c >= 0 for c in corners]))))
        out = np.empty((sum(len(rows) for _, rows in faces), len(self._face_walks[0])), dtype=np.int64)
        start = 0
        for corners, rows in faces:
            for c, corner in enumerate(corners):
                out[start:start + len(rows), c] = corner[rows]
            start += len(rows)
        return out

    def to_grid(self, surface, R: float, *, method: str, meta: dict) -> Grid:
        """The placed nodes as a Grid in world coordinates; a node's id is its slot (stable from
        birth, whatever nodes are dropped before it)."""
        alive, rods, rest, faces = self.topology()
        self._changed()  # the grid owns these arrays now: its edits must not reach a later topology()
        nodes = surface.to_world(self.positions()[alive])
        return Grid(nodes=nodes, rods=rods, faces=faces, R=R, rod_rest=rest, lattice=self.coords[alive],
                    rounds=self.rounds[alive], method=method, meta=meta, node_ids=alive)
