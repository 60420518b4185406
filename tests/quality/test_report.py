"""The Markdown report: it says what it should, with and without matplotlib."""

import subprocess
import sys

import pytest

from warpgrid.quality import plots, report

pytest.importorskip("matplotlib", reason="pictures need matplotlib: pip install warpgrid[plot]")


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
    assert "## Rods within tolerance (the paper's Table 2)" in text
    assert "| rods | count | mu = 1 cm | mu = 3 cm | mu = 5 cm | mu = 8 cm |" in text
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
        plots.plot_grid(pbpm_grid, cap, tmp_path / "grid.png")


def test_importing_report_does_not_import_matplotlib(tmp_path):
    code = "import sys, warpgrid.quality.report, warpgrid.quality.plots; print('matplotlib' in sys.modules)"
    # run outside the checkout, so the installed package is imported (as in the other tests)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert out.stdout.strip() == "False"


def test_the_table_2_rows_split_the_rods_by_part(pbpm_grid, cap):
    """All rods, the interior, the rods along the boundary and the cut rods, as counted by hand."""
    import numpy as np

    import warpgrid as wg
    from warpgrid.quality.figures import within_tolerance

    quality = wg.evaluate(pbpm_grid, cap)
    rows = report.tolerance_rows(pbpm_grid, quality)
    along = pbpm_grid.boundary_rods
    ends = np.unique(pbpm_grid.rods[along].ravel())
    cut = ~along & np.isin(pbpm_grid.rods, ends).any(axis=1)
    deviation = np.abs(pbpm_grid.rod_lengths - pbpm_grid.rod_rest)
    assert rows["all"][0] == len(pbpm_grid.rods) and rows["interior"][0] == quality.interior.rods
    assert rows["boundary"][0] == along.sum() > 0 and rows["cut"][0] == cut.sum() > 0
    for k, mu in enumerate(report.TABLE2_TOLERANCES):
        assert rows["boundary"][1][k] == within_tolerance(deviation[along], mu).mean()
        assert rows["cut"][1][k] == within_tolerance(deviation[cut], mu).mean()
        assert rows["all"][1][k] == quality.full.tolerance_shares[mu]
        assert rows["types"][k] == wg.rod_schedule(pbpm_grid, mu).types
    assert rows["types"] == sorted(rows["types"], reverse=True)
    table = report.tolerance_table(pbpm_grid, quality)
    assert table.count("\n") == 6 and "| rod types, whole grid |" in table
