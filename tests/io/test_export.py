"""warpgrid.export: the format from the suffix or `to`, and clear errors."""

import pytest

import warpgrid


def test_suffix_picks_the_format(tmp_path, tri_grid):
    assert warpgrid.export(tri_grid, tmp_path / "a.json").read_text().startswith('{"schema_version": 2')
    assert warpgrid.export(tri_grid, tmp_path / "a.OBJ").read_text().startswith("# warpgrid pbpm grid")
    assert warpgrid.export(tri_grid, tmp_path / "a.usda").read_text().startswith("#usda")
    # `to` wins over the suffix, and Grid.save is export
    assert warpgrid.export(tri_grid, tmp_path / "a.txt", to="obj").read_text().startswith("# warpgrid")
    assert tri_grid.save(tmp_path / "b.json").read_text() == (tmp_path / "a.json").read_text()


def test_unknown_formats_are_refused(tmp_path, tri_grid):
    with pytest.raises(warpgrid.GridError, match="cannot tell the format.*to='csv'"):
        warpgrid.export(tri_grid, tmp_path / "grid.csv")
    with pytest.raises(warpgrid.GridError, match="cannot tell the format"):
        warpgrid.export(tri_grid, tmp_path / "folder")
    with pytest.raises(warpgrid.GridError, match="to must be one of"):
        warpgrid.export(tri_grid, tmp_path / "a.json", to="step")
    with pytest.raises(ValueError, match="USD path must end in"):
        warpgrid.export(tri_grid, tmp_path / "a.json", to="usd")
