"""warpgrid.usd.keys: the rods' key time codes, against a brute-force check of the bound."""

import numpy as np
import pytest

from warpgrid.usd.keys import MAX_STRETCH, RodKeys


def keys_of(frames, tolerance):
    """The key times RodKeys picks for one topology's frames (T, N, 3)."""
    return [t for t, _ in frames_keys(RodKeys(tolerance), frames)]


def frames_keys(keys, frames):
    out = []
    for t, x in enumerate(frames):
        out += keys.add(t, x)
    return out + keys.flush()


def worst_gap(frames, key_times):
    """Largest distance, over every frame and node, between the linear interpolation of the keys
    (as a USD viewer shows the rods' ends) and the true node."""
    frames = np.asarray(frames, dtype=np.float64)
    worst = 0.0
    for a, b in zip(key_times, key_times[1:], strict=False):
        for t in range(a, b + 1):
            w = (t - a) / (b - a)
            shown = (1 - w) * frames[a] + w * frames[b]
            worst = max(worst, float(np.linalg.norm(shown - frames[t], axis=1).max()))
    return worst


def relaxing(T=40, N=30, seed=0):
    """Nodes settling like a relaxation: big early steps, decaying, plus a little noise."""
    rng = np.random.default_rng(seed)
    target = rng.normal(size=(N, 3))
    start = target + rng.normal(scale=0.5, size=(N, 3))
    decay = np.exp(-np.arange(T) / 6.0)[:, None, None]
    return (target + decay * (start - target) + 0.0005 * rng.normal(size=(T, N, 3))).astype(np.float32)


@pytest.mark.parametrize("tolerance", [0.005, 0.02, 0.1])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_frame_within_the_tolerance_of_the_keys(tolerance, seed):
    frames = relaxing(seed=seed)
    times = keys_of(frames, tolerance)
    assert times[0] == 0 and times[-1] == len(frames) - 1
    assert times == sorted(set(times))
    assert worst_gap(frames, times) <= tolerance * (1 + 1e-6)
    # fewer keys than frames, and fewer still for a looser bound
    assert len(times) < len(frames)


def test_looser_tolerance_needs_no_more_keys():
    frames = relaxing(T=60, seed=4)
    counts = [len(keys_of(frames, tol)) for tol in (0.001, 0.01, 0.05, 0.5)]
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]


def test_straight_motion_needs_two_keys():
    t = np.arange(25, dtype=np.float32)[:, None, None]
    frames = np.zeros((25, 4, 3), np.float32) + t * np.array([0.1, 0.0, -0.2], np.float32)
    assert keys_of(frames, 1e-4) == [0, 24]


def test_a_single_frame_is_one_key_and_a_stretch_is_bounded():
    assert keys_of(relaxing(T=1), 0.01) == [0]
    still = np.zeros((3 * MAX_STRETCH, 2, 3), np.float32)
    times = keys_of(still, 0.01)
    assert max(np.diff(times)) <= MAX_STRETCH + 1 and times[-1] == len(still) - 1


def test_keys_carry_the_frames_nodes():
    frames = relaxing(T=12)
    for t, nodes in frames_keys(RodKeys(0.01), frames):
        np.testing.assert_array_equal(nodes, frames[t])
