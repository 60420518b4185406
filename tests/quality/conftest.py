"""The quality tests' grids: `cap`, `pbpm_grid` and the trimmed `mapping_grid` (tests/grids.py)."""

from grids import cap, mapping_grid, pbpm_grid  # noqa: F401  (fixtures)
