"""warpgrid.usd.style: rod colours by length deviation, by hand."""

import numpy as np
import pytest

from warpgrid.usd.style import (
    DEVIATION_SCALE,
    DEVIATION_STEPS,
    NODE_WIDTH,
    ROD_PALETTE,
    ROD_WIDTH,
    STATE_COLORS,
    STATE_NAMES,
    rod_color_index,
    rod_deviation,
)


def test_deviation_is_relative_to_each_rods_rest_length():
    nodes = np.array([[0, 0, 0], [2.1, 0, 0], [2.1, 1.5, 0]], float)
    rods = np.array([[0, 1], [1, 2]])
    np.testing.assert_allclose(rod_deviation(nodes, rods, [2.0, 1.6]), [0.05, -0.0625])


def test_palette_runs_from_blue_through_dark_grey_to_red():
    assert len(ROD_PALETTE) == 2 * DEVIATION_STEPS + 1
    short, exact, long = np.array(ROD_PALETTE[0]), np.array(ROD_PALETTE[DEVIATION_STEPS]), np.array(ROD_PALETTE[-1])
    assert short[2] > 0.9 and short[0] < 0.2  # blue
    assert long[0] > 0.9 and long[2] < 0.2  # red
    assert np.ptp(exact) == 0 and exact[0] < 0.2  # dark grey: reads on the light surface
    # linear per channel from the middle outwards
    half = np.array(ROD_PALETTE[DEVIATION_STEPS + DEVIATION_STEPS // 2])
    np.testing.assert_allclose(half, 0.5 * (exact + long), atol=1e-6)


@pytest.mark.parametrize("d, index", [
    (0.0, DEVIATION_STEPS),
    (DEVIATION_SCALE, 2 * DEVIATION_STEPS),  # saturated at +scale ...
    (10 * DEVIATION_SCALE, 2 * DEVIATION_STEPS),  # ... and beyond
    (-DEVIATION_SCALE, 0),
    (-0.7, 0),  # a short boundary rod
    (DEVIATION_SCALE / DEVIATION_STEPS, DEVIATION_STEPS + 1),  # one step
    (0.4 * DEVIATION_SCALE / DEVIATION_STEPS, DEVIATION_STEPS),  # rounds to the nearest step
])
def test_color_index(d, index):
    got = rod_color_index(np.array([d]))
    assert got.dtype == np.int32 and got.tolist() == [index]


def test_states_and_widths():
    assert STATE_NAMES == ("fixed", "moving", "boundary") and len(STATE_COLORS) == 3
    assert len({tuple(c) for c in STATE_COLORS}) == 3
    assert NODE_WIDTH >= 3 * ROD_WIDTH  # nodes read as joints, larger than the rods
