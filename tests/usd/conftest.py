"""The USD tests' grids (tests/grids.py): `pbpm_grid`, a trimmed PBPM grid on `cap`."""

from grids import cap, pbpm_grid  # noqa: F401  (fixtures)
