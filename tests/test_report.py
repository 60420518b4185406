"""Pictures and the Markdown report: files that exist, are not empty plots, and say what they should."""

import subprocess
import sys

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid
from warpgrid import report
from warpgrid.methods.mapping import mapping

matplotlib = pytest.importorskip("matplotlib", reason="pictures need matplotlib: pip install warpgrid[plot]")
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib import image as mimage  # noqa: E402


@pytest.fixture(scope="module")
def cap():
    return builders.sphere_cap(radius=30.0, footprint_radius=8.0)


@pytest.fixture(scope="module")
def pbpm_grid(cap):
    return warpgrid.pbpm(cap, 2.0)


@pytest.fixture(scope="module")
def mapping_grid(cap):
    """A trimmed grid (where trimming exists): it has boundary rods."""
    return mapping(cap, 2.0, lattice="quad")


def _rgb(path):
    image = mimage.imread(path)
    return image[..., :3].astype(np.float64)


def _share_near(image, colour, tol=0.06):
    """Share of the pixels within ``tol`` (RGB, 0-1) of ``colour``."""
    rgb = np.array(mcolors.to_rgb(colour))
    return float((np.abs(image - rgb).max(axis=-1) < tol).mean())


def _not_white(image):
    return float((image.min(axis=-1) < 0.97).mean())


def _rod_colours(grid):
    """The colours plot_grid gives the non-boundary rods (its colour levels)."""
    target = grid.rod_rest
    error = (grid.rod_lengths - target) / target
    limit = report._colour_limit(error[~grid.boundary_rods])
    cmap = mcolors.LinearSegmentedColormap.from_list("x", report._ERROR_COLOURS)
    level = np.clip(np.rint((error / limit + 1.0) / 2.0 * (report._LEVELS - 1)), 0, report._LEVELS - 1)
    return [cmap(k / (report._LEVELS - 1))[:3] for k in np.unique(level[~grid.boundary_rods])]


def test_plot_grid_draws_the_rods_over_the_surface(tmp_path, pbpm_grid, cap):
    path = report.plot_grid(pbpm_grid, cap, tmp_path / "grid.png", title="PBPM on a cap")
    assert path == tmp_path / "grid.png" and path.stat().st_size > 20_000
    image = _rgb(path)
    assert _not_white(image) > 0.05  # the surface and the grid, not an empty frame
    assert _share_near(image, "#e4e6e9", tol=0.02) > 0.05  # the light grey surface of the top view
    rods = sum(_share_near(image, c, tol=0.05) for c in _rod_colours(pbpm_grid))
    assert rods > 0.005  # the rods' own colours


def test_plot_grid_draws_boundary_rods_dark(tmp_path, mapping_grid, cap):
    if not mapping_grid.boundary_rods.any():
        pytest.skip("warpgrid.boundary.trim is not available: the mapping grid has no boundary rods")
    path = report.plot_grid(mapping_grid, cap, tmp_path / "grid.png")
    image = _rgb(path)
    assert _share_near(image, report._DARK, tol=0.05) > 0.002


def test_plot_grid_without_surface(tmp_path, pbpm_grid):
    path = report.plot_grid(pbpm_grid, None, tmp_path / "sub" / "alone.png", R=2.0)
    assert path.stat().st_size > 20_000
    assert _not_white(_rgb(path)) > 0.02


def test_plot_rod_lengths_highlights_rods_within_mu(tmp_path, mapping_grid):
    path = report.plot_rod_lengths(mapping_grid, tmp_path / "rods.png", tolerances=(0.01, 0.03, 0.05, 0.08))
    assert path.stat().st_size > 20_000
    image = _rgb(path)
    assert _not_white(image) > 0.05
    assert _share_near(image, report._GREEN) > 0.002  # rods within mu
    assert _share_near(image, report._GREY) > 0.002  # rods outside mu (the mapping grid has many)


def test_plot_rod_lengths_one_tolerance_and_errors(tmp_path, pbpm_grid):
    path = report.plot_rod_lengths(pbpm_grid, tmp_path / "one.png", tolerances=(0.01,), title="one")
    assert path.stat().st_size > 20_000
    with pytest.raises(ValueError, match="tolerances"):
        report.plot_rod_lengths(pbpm_grid, tmp_path / "none.png", tolerances=())
    with pytest.raises(ValueError, match="tolerances"):
        report.plot_rod_lengths(pbpm_grid, tmp_path / "neg.png", tolerances=(-0.01,))


def test_write_report_embeds_pictures_and_table(tmp_path, pbpm_grid, cap):
    path = report.write_report(pbpm_grid, cap, tmp_path / "out", name="cap", extra="## Notes\n\nhello")
    assert path == tmp_path / "out" / "report.md"
    text = path.read_text()
    assert text.startswith("# cap: pbpm on sphere_cap")
    assert "![grid over the surface](grid.png)" in text
    assert "![rod length distribution](rods.png)" in text
    assert "equivalent std alpha'" in text and "| R = 2 m | full |" in text
    assert "method: **pbpm**, R = 2 m" in text
    assert "stop reason: " + pbpm_grid.meta["stop"] in text
    assert f"rings: {len(pbpm_grid.meta['rings'])}" in text
    assert text.rstrip().endswith("hello")
    for name in ("grid.png", "rods.png"):
        assert (tmp_path / "out" / name).stat().st_size > 20_000


def test_write_report_of_a_mapping_grid(tmp_path, mapping_grid, cap):
    text = report.write_report(mapping_grid, cap, tmp_path, title="Mapping").read_text()
    assert text.startswith("# Mapping\n")
    assert "method: **mapping**" in text and "lattice = quad" in text
    if "trim" in mapping_grid.meta:
        assert "trimmed at the boundary: boundary nodes" in text


def test_write_report_without_matplotlib(tmp_path, pbpm_grid, cap, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` now raises ImportError
    text = report.write_report(pbpm_grid, cap, tmp_path).read_text()
    assert "pip install warpgrid[plot]" in text
    assert "](grid.png)" not in text and "equivalent std alpha'" in text
    assert not (tmp_path / "grid.png").exists()
    with pytest.raises(ImportError, match=r"pip install warpgrid\[plot\]"):
        report.plot_grid(pbpm_grid, cap, tmp_path / "grid.png")


def test_importing_report_does_not_import_matplotlib(tmp_path):
    code = "import sys, warpgrid.report; print('matplotlib' in sys.modules)"
    # run outside the checkout, so the installed package is imported (as in the other tests)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert out.stdout.strip() == "False"
