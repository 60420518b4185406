"""The export tests' grids (tests/grids.py): `grid`, a trimmed quad grid with boundary rods and
triangles; `tri_grid`, a PBPM triangle grid; `cap`, their surface."""

import grids
import pytest
from grids import cap  # noqa: F401  (fixture)


@pytest.fixture
def grid():
    return grids.mapping_on_cap()


@pytest.fixture
def tri_grid():
    return grids.pbpm_on_cap()
