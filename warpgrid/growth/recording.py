"""Feeds a UsdRecorder from a Growth: the surfaces once, the topology once per round (with the
nodes' stable ids, states and rounds, the rods' rest lengths), positions every recorded iteration,
the finished grid last."""

from __future__ import annotations

import time

import numpy as np

from ..usd.style import STATE_FIXED, STATE_MOVING

__all__ = ["GrowthRecording"]


class GrowthRecording:
    """Records a growth run; every method is a no-op without a recorder.

    Parameters
    ----------
    growth : Growth
        The node buffers; a node's id in the recording is its slot, stable from birth.
    surface : Surface
        The true surface (``/World/Surface``).
    recorder : UsdRecorder or None
    R : float
        The run's rod length [m], the recording's display scale.
    grown_on : Surface, optional
        The surface the grid grows on; when it extends ``surface``, its extension band is the
        recording's growth surface, shown until the final grid.
    """

    def __init__(self, growth, surface, recorder, *, R: float, grown_on=None):
        self.growth, self.surface, self.recorder = growth, surface, recorder
        self.alive = self.rods = self.faces = self.values = None
        self.seconds = 0.0  # wall time spent recording [s], reported apart from the relaxation
        if recorder is None:
            return
        start = time.perf_counter()
        recorder.set_scale(R)
        recorder.set_surface(surface.vertices, surface.faces, normals=surface.vertex_normals)
        if grown_on is not None and grown_on is not surface and len(grown_on.faces) > len(surface.faces):
            band = grown_on.faces[~grown_on.core_faces]
            used, faces = np.unique(band, return_inverse=True)
            recorder.set_growth_surface(grown_on.vertices[used], faces.reshape(band.shape),
                                        normals=grown_on.vertex_normals[used])
        self.seconds += time.perf_counter() - start

    @property
    def recording(self) -> bool:
        """Whether there is a recorder (iterations then run one at a time, to be recorded)."""
        return self.recorder is not None

    def begin(self, label: str, movers=None):
        """A new round (ring, front, final relaxation) starts with the nodes placed now; ``movers``
        (node ids) are the nodes it relaxes, shown as moving, the others as fixed."""
        if self.recorder is None:
            return
        start = time.perf_counter()
        self._topology(movers)
        self.recorder.begin_round(label)
        self.seconds += time.perf_counter() - start

    def show(self, label: str):
        """A labelled frame of the nodes placed now that is no relaxation iteration (the base
        curves of CBPM)."""
        if self.recorder is None:
            return
        start = time.perf_counter()
        self._topology(None)
        self.recorder.show(self._nodes(), self.rods, self.faces, label=label, **self.values)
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
        self.recorder.record(self._nodes(), self.rods, self.faces, **self.values)
        self.seconds += time.perf_counter() - start

    def finish(self, grid, *, trimmed: bool):
        """The finished grid is the last time code, labelled "trim" when it was trimmed."""
        if self.recorder is not None:
            start = time.perf_counter()
            self.recorder.record_final(grid, label="trim" if trimmed else "final grid")
            self.seconds += time.perf_counter() - start

    def _topology(self, movers):
        self.alive, self.rods, rest, self.faces = self.growth.topology()
        state = np.full(len(self.alive), STATE_FIXED, dtype=np.int32)
        if movers is not None:
            state[np.isin(self.alive, movers)] = STATE_MOVING
        self.values = {"ids": self.alive, "state": state, "rounds": self.growth.rounds[self.alive], "rest": rest}

    def _nodes(self) -> np.ndarray:
        return self.surface.to_world(self.growth.positions()[self.alive])
