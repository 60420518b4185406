"""The shipped scenes grow exactly the stored reference grids (tests/golden.py wrote them)."""

import numpy as np
import pytest
from golden import DATA, SCENES, arrays, grow


@pytest.mark.parametrize("name", sorted(SCENES))
def test_scene_grows_the_stored_grid(name):
    expected = np.load(DATA / f"golden_{name}.npz")
    got = arrays(grow(name)[0])
    for key in ("rods", "faces"):
        np.testing.assert_array_equal(got[key], expected[key], err_msg=f"{name}: {key} moved")
    np.testing.assert_array_equal(got["nodes"], expected["nodes"], err_msg=f"{name}: node positions moved")
