"""fit_rod_types' grouping from the rods that keep their lengths (sorted once) and the few at the
boundary nodes: the same types, counts and retyped rods, bit for bit, as rod_types of every rod."""

import numpy as np
import pytest

from warpgrid.quality.schedule import _FitTypes, _greedy, length_types, rod_types


def grid_lengths(rng, n):
    """Lengths on a coarse 5 mm grid around 2 m (ties and spans of exactly 2 mu often) and some
    spread ones."""
    return np.concatenate([2.0 + 0.005 * rng.integers(-30, 31, n), rng.uniform(1.0, 3.0, n // 4)])


@pytest.mark.parametrize("seed", range(8))
def test_the_greedy_over_two_sorted_arrays_groups_as_over_their_union(seed):
    rng = np.random.default_rng(seed)
    tolerance = float(rng.choice([0.0, 0.005, 0.01]))
    tolerance = np.float32(tolerance) if seed % 2 else tolerance  # the sums stay float64 either way
    a, b = (np.sort(grid_lengths(rng, int(rng.integers(0, 200)))) for _ in range(2))
    nominal, starts, other_starts = _greedy(a, b, tolerance)
    labels, expected = length_types(np.concatenate([a, b]), tolerance)
    np.testing.assert_array_equal(nominal, expected)
    T = len(nominal)
    np.testing.assert_array_equal(labels[:len(a)], np.repeat(np.arange(T), np.diff(starts)))
    np.testing.assert_array_equal(labels[len(a):], np.repeat(np.arange(T), np.diff(other_starts)))


@pytest.mark.parametrize("a, b", [([1.0, 1.001, 2.0, 3.0], [np.nan]), ([1.0, np.nan], [0.5, 2.0, np.nan]),
                                  ([np.nan], [1.0, 1.5])])
def test_the_greedy_puts_nan_lengths_last_as_one_sort_does(a, b):
    """A broken placement's NaN lengths form the last type, as in length_types of the union."""
    nominal, starts, other_starts = _greedy(np.array(a), np.array(b), 0.01)
    labels, expected = length_types(np.concatenate([a, b]), 0.01)
    np.testing.assert_array_equal(nominal, expected)
    T = len(nominal)
    np.testing.assert_array_equal(labels[:len(a)], np.repeat(np.arange(T), np.diff(starts)))
    np.testing.assert_array_equal(labels[len(a):], np.repeat(np.arange(T), np.diff(other_starts)))


def plain_retyped(before, after, nominal_before, nominal_after, tolerance):
    return int(np.count_nonzero(np.abs(nominal_after[after] - nominal_before[before]) > tolerance))


@pytest.mark.parametrize("seed", range(8))
def test_a_fits_grouping_is_rod_types_of_every_rod(seed):
    """Still (interior) rods and moving rods of both kinds, moved between two groupings: the same
    nominals, kinds, counts and moving rods' types as rod_types of all of them, and the same count
    of rods whose type's nominal changed by more than the tolerance."""
    rng = np.random.default_rng(seed)
    tolerance = float(rng.choice([0.0, 0.005, 0.01]))
    still = grid_lengths(rng, 400)
    kinds = rng.integers(0, 2, 120)
    before_moving = grid_lengths(rng, 96)
    after_moving = np.where(rng.random(120) < 0.5, before_moving, before_moving + 0.005 * rng.integers(-4, 5, 120))
    flags = np.concatenate([np.zeros(len(still), dtype=bool), kinds == 1])
    fits, plain = [], []
    for moving in (before_moving, after_moving):
        fit = _FitTypes.of(np.sort(still), moving, kinds, tolerance)
        rod_type, nominal, boundary = rod_types(np.concatenate([still, moving]), flags, tolerance)
        np.testing.assert_array_equal(fit.nominal, nominal)
        np.testing.assert_array_equal(fit.boundary, boundary)
        np.testing.assert_array_equal(fit.count, np.bincount(rod_type, minlength=len(nominal)))
        np.testing.assert_array_equal(fit.moving_type, rod_type[len(still):])
        fits.append(fit)
        plain.append((rod_type, nominal))
    (before_type, before_nominal), (after_type, after_nominal) = plain
    assert fits[0].retyped(fits[1], tolerance) == plain_retyped(before_type, after_type, before_nominal,
                                                                after_nominal, tolerance)
    assert fits[1].retyped(fits[0], tolerance) == plain_retyped(after_type, before_type, after_nominal,
                                                                before_nominal, tolerance)


def test_a_fits_grouping_of_no_still_or_no_moving_rods():
    kinds = np.array([1, 1, 0])
    fit = _FitTypes.of(np.zeros(0), np.array([2.0, 2.5, 2.0]), kinds, 0.01)
    assert fit.nominal.tolist() == [2.0, 2.0, 2.5] and fit.boundary.tolist() == [False, True, True]
    assert fit.retyped(fit, 0.01) == 0
    fit = _FitTypes.of(np.array([1.0, 2.0]), np.zeros(0), np.zeros(0, dtype=np.int64), 0.01)
    assert fit.count.tolist() == [1, 1] and fit.still_starts.tolist() == [0, 1, 2]
