"""Feeds a UsdRecorder from a Growth: topology once per round, positions every iteration."""

from __future__ import annotations

__all__ = ["GrowthRecording"]


class GrowthRecording:
    """Records a growth run; every method is a no-op without a recorder."""

    def __init__(self, growth, surface, recorder):
        self.growth, self.surface, self.recorder = growth, surface, recorder
        self.alive = self.rods = self.faces = None
        if recorder is not None:
            recorder.set_surface(surface.mesh.vertices, surface.mesh.faces)

    @property
    def recording(self) -> bool:
        """Whether there is a recorder (iterations then run one at a time, to be recorded)."""
        return self.recorder is not None

    def begin(self, label: str):
        """A new round (ring, front, final relaxation) starts with the nodes placed now."""
        if self.recorder is None:
            return
        self.alive, self.rods, _, self.faces = self.growth.topology()
        self.recorder.begin_round(label)

    def iteration(self, _iteration: int):
        """One relaxation iteration: record where the nodes are now."""
        if self.recorder is None:
            return
        nodes = self.surface.to_world(self.growth.positions()[self.alive])
        self.recorder.record(nodes, self.rods, self.faces)

    def finish(self, grid):
        """The final grid is the last time code."""
        if self.recorder is not None:
            boundary = getattr(grid, "boundary_faces", None)
            faces = (grid.faces, boundary) if boundary is not None and len(boundary) else grid.faces
            self.recorder.record(grid.nodes, grid.rods, faces, force=True)
