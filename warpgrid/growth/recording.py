"""Feeds a UsdRecorder from a Growth: topology once per round, positions every iteration."""

from __future__ import annotations

import time

__all__ = ["GrowthRecording"]


class GrowthRecording:
    """Records a growth run; every method is a no-op without a recorder."""

    def __init__(self, growth, surface, recorder):
        self.growth, self.surface, self.recorder = growth, surface, recorder
        self.alive = self.rods = self.faces = None
        self.seconds = 0.0  # wall time spent recording [s], reported apart from the relaxation
        if recorder is not None:
            start = time.perf_counter()
            recorder.set_surface(surface.mesh.vertices, surface.mesh.faces)
            self.seconds += time.perf_counter() - start

    @property
    def recording(self) -> bool:
        """Whether there is a recorder (iterations then run one at a time, to be recorded)."""
        return self.recorder is not None

    def begin(self, label: str):
        """A new round (ring, front, final relaxation) starts with the nodes placed now."""
        if self.recorder is None:
            return
        start = time.perf_counter()
        self.alive, self.rods, _, self.faces = self.growth.topology()
        self.recorder.begin_round(label)
        self.seconds += time.perf_counter() - start

    def iteration(self, _iteration: int):
        """One relaxation iteration: record where the nodes are now, reading them back from the
        device only when the recorder will write this iteration."""
        if self.recorder is None:
            return
        if not self.recorder.due:
            self.recorder.skip()
            return
        start = time.perf_counter()
        nodes = self.surface.to_world(self.growth.positions()[self.alive])
        self.recorder.record(nodes, self.rods, self.faces)
        self.seconds += time.perf_counter() - start

    def finish(self, grid):
        """The final grid is the last time code."""
        if self.recorder is not None:
            start = time.perf_counter()
            faces = (grid.faces, *(face[None] for face in grid.boundary_faces))
            self.recorder.record(grid.nodes, grid.rods, faces, force=True)
            self.seconds += time.perf_counter() - start
