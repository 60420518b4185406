"""Which time codes get the rods' end points: :class:`RodKeys`, keyframe reduction with a bound.

USD has no index-based curves: a BasisCurves prim holds its own points, two per rod, so writing
them at every time code costs about five times the nodes themselves. But a viewer interpolates a
point array linearly between two time samples of the same size, and a relaxing grid moves
smoothly. So the rods are written only at *keys*: the first and last frame of each topology
(a round, the final grid) and, in between, wherever linear interpolation between the keys would
put a node more than ``tolerance`` metres from where it is. At every time code each rod end then
lies within the tolerance of its node (at a key, exactly on it); the nodes themselves are written
at every time code, exactly.

The choice is greedy and online: a frame extends the current stretch while the interpolation from
the last key to it reproduces every frame in between; when it does not, the frame before becomes
a key. A stretch holds at most :data:`MAX_STRETCH` frames, which bounds the memory (frames x nodes)
and the work per frame.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_STRETCH", "RodKeys"]

MAX_STRETCH = 64
"""Most frames between two keys (each kept in memory until the next key is chosen)."""


class RodKeys:
    """Keys for one recording; feed it every written frame of a topology, flush at a change.

    Parameters
    ----------
    tolerance : float
        Largest distance [m] between a rod end, as a viewer interpolates it, and its node.
    """

    def __init__(self, tolerance: float):
        self.tolerance = float(tolerance)
        self._key = None  # (time, nodes) of the last key
        self._stretch = []  # (time, nodes) of the frames after it, the last one the candidate

    def add(self, time: int, nodes: np.ndarray) -> list:
        """Take the frame at ``time`` (nodes (N, 3) float32 [m], same topology as the frames
        before it since the last :meth:`flush`); returns the keys now due, ``[(time, nodes)]``."""
        if self._key is None:
            self._key = (time, nodes)
            return [self._key]
        if len(self._stretch) < MAX_STRETCH and self._fits(time, nodes):
            self._stretch.append((time, nodes))
            return []
        keys = []
        if self._stretch:
            self._key = self._stretch[-1]
            keys.append(self._key)
        self._stretch = [(time, nodes)]
        return keys

    def flush(self) -> list:
        """The last frame taken becomes a key (a topology ends, or the recording); returns the
        keys due, ``[(time, nodes)]`` or none."""
        keys = [self._stretch[-1]] if self._stretch else []
        self._key, self._stretch = None, []
        return keys

    def _fits(self, time: int, nodes: np.ndarray) -> bool:
        """Whether interpolating from the key to (time, nodes) stays within the tolerance at
        every frame of the stretch (the candidate's predecessors)."""
        if not self._stretch:
            return True
        t0, x0 = self._key
        times = np.array([t for t, _ in self._stretch], dtype=np.float64)
        between = np.stack([x for _, x in self._stretch]).astype(np.float64)  # (S, N, 3)
        a = ((times - t0) / (time - t0))[:, None, None]
        shown = (1.0 - a) * x0.astype(np.float64) + a * nodes.astype(np.float64)
        return float(np.max(np.sum((shown - between) ** 2, axis=2), initial=0.0)) <= self.tolerance**2
