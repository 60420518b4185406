"""Pictures: files that exist, are not empty plots, and show what they should."""

import numpy as np
import pytest

from warpgrid.quality import plots

matplotlib = pytest.importorskip("matplotlib", reason="pictures need matplotlib: pip install warpgrid[plot]")
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib import image as mimage  # noqa: E402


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
    limit = plots._colour_limit(error[~grid.boundary_rods])
    cmap = mcolors.LinearSegmentedColormap.from_list("x", plots._ERROR_COLOURS)
    level = np.clip(np.rint((error / limit + 1.0) / 2.0 * (plots._LEVELS - 1)), 0, plots._LEVELS - 1)
    return [cmap(k / (plots._LEVELS - 1))[:3] for k in np.unique(level[~grid.boundary_rods])]


def test_plot_grid_draws_the_rods_over_the_surface(tmp_path, pbpm_grid, cap):
    path = plots.plot_grid(pbpm_grid, cap, tmp_path / "grid.png", title="PBPM on a cap")
    assert path == tmp_path / "grid.png" and path.stat().st_size > 20_000
    image = _rgb(path)
    assert _not_white(image) > 0.05  # the surface and the grid, not an empty frame
    assert _share_near(image, "#e4e6e9", tol=0.02) > 0.05  # the light grey surface of the top view
    rods = sum(_share_near(image, c, tol=0.05) for c in _rod_colours(pbpm_grid))
    assert rods > 0.005  # the rods' own colours


def test_plot_grid_draws_boundary_rods_dark(tmp_path, mapping_grid, cap):
    if not mapping_grid.boundary_rods.any():
        pytest.skip("warpgrid.boundary.trim is not available: the mapping grid has no boundary rods")
    path = plots.plot_grid(mapping_grid, cap, tmp_path / "grid.png")
    image = _rgb(path)
    assert _share_near(image, plots._DARK, tol=0.05) > 0.002


def test_plot_grid_without_surface(tmp_path, pbpm_grid):
    path = plots.plot_grid(pbpm_grid, None, tmp_path / "sub" / "alone.png", R=2.0)
    assert path.stat().st_size > 20_000
    assert _not_white(_rgb(path)) > 0.02


def test_plot_rod_lengths_highlights_rods_within_mu(tmp_path, mapping_grid):
    path = plots.plot_rod_lengths(mapping_grid, tmp_path / "rods.png", tolerances=(0.01, 0.03, 0.05, 0.08))
    assert path.stat().st_size > 20_000
    image = _rgb(path)
    assert _not_white(image) > 0.05
    assert _share_near(image, plots._GREEN) > 0.002  # rods within mu
    assert _share_near(image, plots._GREY) > 0.002  # rods outside mu (the mapping grid has many)


def test_plot_rod_lengths_one_tolerance_and_errors(tmp_path, pbpm_grid):
    path = plots.plot_rod_lengths(pbpm_grid, tmp_path / "one.png", tolerances=(0.01,), title="one")
    assert path.stat().st_size > 20_000
    with pytest.raises(ValueError, match="tolerances"):
        plots.plot_rod_lengths(pbpm_grid, tmp_path / "none.png", tolerances=())
    with pytest.raises(ValueError, match="tolerances"):
        plots.plot_rod_lengths(pbpm_grid, tmp_path / "neg.png", tolerances=(-0.01,))


def test_the_colour_scale_is_set_by_the_interior_rods(pbpm_grid, cap):
    nodes, rods, target, flagged = plots._rod_data(pbpm_grid, None, "test")
    error = (pbpm_grid.rod_lengths - target) / target
    cut, interior = plots._rod_classes(pbpm_grid, cap, nodes, rods, target, flagged)
    assert interior.sum() > 0.3 * len(rods) and not (interior & (cut | flagged)).any()
    limit = plots._colour_limit(error[interior])
    assert limit < 0.05 < np.abs(error[cut | flagged]).max()  # the boundary's pieces would swamp the interior
    far = cap.distance_to_boundary(nodes)[rods].min(axis=1) >= pbpm_grid.R
    assert np.array_equal(interior, far & ~cut & ~flagged)


def test_rods_cut_at_the_boundary_are_drawn_apart(tmp_path, pbpm_grid, cap):
    nodes, rods, target, flagged = plots._rod_data(pbpm_grid, None, "test")
    cut, _ = plots._rod_classes(pbpm_grid, cap, nodes, rods, target, flagged)
    assert cut.any()
    image = _rgb(plots.plot_grid(pbpm_grid, cap, tmp_path / "grid.png"))
    assert _share_near(image, plots._CUT, tol=0.05) > 0.0005


def test_the_3d_view_draws_far_to_near(tmp_path, pbpm_grid, cap, monkeypatch):
    """Painter's order: the nearer a rod (towards the camera at elevation 28, azimuth -60), the
    later it is drawn, and surface slices interleave with the rods (hidden lines)."""
    import matplotlib.pyplot as plt

    figures = []
    monkeypatch.setattr(plt, "close", lambda fig: figures.append(fig))
    plots.plot_grid(pbpm_grid, cap, tmp_path / "grid.png")
    ax3 = next(ax for ax in figures[0].axes if ax.name == "3d")
    eye = np.array([np.cos(np.radians(28)) * np.cos(np.radians(-60)), np.cos(np.radians(28)) * np.sin(np.radians(-60)),
                    np.sin(np.radians(28))])
    order = [(line.get_zorder(), float(np.nanmean(np.array(line.get_data_3d()), axis=1) @ eye)) for line in ax3.lines]
    zorder, depth = np.array(order).T
    slices = sorted(set(zorder))
    means = [depth[zorder == z].mean() for z in slices]
    assert len(slices) >= 6 and np.all(np.diff(means) > 0)
    surface_orders = {c.get_zorder() for c in ax3.collections}
    assert min(surface_orders) < max(slices) and max(surface_orders) > min(slices)


def test_the_rod_histogram_has_millimetre_bins():
    bins = plots._bins(2.85, 3.15, 3.0, (0.01, 0.03, 0.05, 0.08))
    np.testing.assert_allclose(np.diff(bins), 0.001, atol=1e-12)
    assert np.isclose(bins, 2.99).any() and np.isclose(bins, 3.01).any()  # R +- the smallest mu on edges
    coarse = plots._bins(0.0, 10.0, 5.0, (0.01,))
    assert len(coarse) == 71  # a 10 m axis would need 10,000 bins: about 70 instead
