"""The `warpgrid` command and scene files: the demo's four files, and clear errors for bad scenes."""

import json

import numpy as np
import pytest
from scene_files import SMALL_CAP, write

import warpgrid as wg
from warpgrid.cli import main
from warpgrid.scene import Scene, SceneError
from warpgrid.usd import read_frame, read_time_codes


def test_demo_writes_its_four_files(tmp_path):
    assert main(["demo", "-o", str(tmp_path), "--quiet"]) == 0
    for name in ("grid.json", "grid.obj", "grid.usdc", "report.md"):
        assert (tmp_path / name).stat().st_size > 0
    grid = wg.Grid.load(tmp_path / "grid.json")
    assert grid.method == "pbpm" and len(grid.nodes) > 200
    nodes, _, _ = read_frame(tmp_path / "grid.usdc", read_time_codes(tmp_path / "grid.usdc")[-1])
    np.testing.assert_allclose(nodes, grid.nodes, atol=1e-4)
    report = (tmp_path / "report.md").read_text()
    assert "alpha'" in report and "roof" in report
    obj = (tmp_path / "grid.obj").read_text().splitlines()
    assert sum(line.startswith("v ") for line in obj) == len(grid.nodes)
    assert sum(line.startswith("l ") for line in obj) == len(grid.rods)


def test_run_a_scene_file(tmp_path, capsys):
    scene = write(tmp_path, SMALL_CAP)
    assert main(["run", str(scene), "-o", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out" / "grid.json").read_text())
    assert data["meta"]["alpha"] == 90.0
    assert "ring" in capsys.readouterr().err  # the progress bar


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: s.replace("R = 2.5", ""), "missing field pbpm.R"),
        (lambda s: s.replace("alpha = 90.0", "alpah = 90.0"), "unknown field 'pbpm.alpah'; did you mean 'alpha'"),
        (lambda s: s.replace("builder", "bulder"), "unknown field 'surface.bulder'"),
        (lambda s: s.replace("[pbpm]", "[pbmp]"), "unknown field 'pbmp'"),
        (lambda s: s.replace('builder = "sphere_cap"', 'builder = "blob"'), "blob"),
        (lambda s: s.replace("radius = 30.0", "radios = 30.0"), "radios"),
        (lambda s: s.replace("R = 2.5", "R = -1.0"), "R must be > 0"),
        (lambda s: s + "\n[relax]\neta = 2.0\n", "eta"),
        (lambda s: s.replace("[scene]", "[scene"), "not valid TOML"),
    ],
)
def test_bad_scene_gets_an_error_naming_the_field(tmp_path, edit, message):
    scene = write(tmp_path, edit(SMALL_CAP))
    with pytest.raises(SceneError, match=message.replace("(", r"\(").replace("'", "'")):
        loaded = Scene.load(scene)
        loaded.run()


def test_cli_reports_a_bad_scene_without_a_traceback(tmp_path, capsys):
    scene = write(tmp_path, SMALL_CAP.replace("R = 2.5", ""))
    assert main(["run", str(scene), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "missing field pbpm.R" in err and "Traceback" not in err


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="no such scene file"):
        Scene.load(tmp_path / "nope.toml")


CBPM_CAP = SMALL_CAP.replace("[pbpm]\nR = 2.5\nalpha = 90.0\n", """[cbpm]
R = 2.5

[cbpm.curves]
kind = "plane_sections"
angle = 90.0

[variants.tri60.cbpm]
triangulate = true
[variants.tri60.cbpm.curves]
angle = 60.0
""")


def test_cbpm_scene_and_its_variants(tmp_path):
    scene = write(tmp_path, CBPM_CAP)
    assert Scene.variants(scene) == ["tri60"]
    assert main(["run", str(scene), "-o", str(tmp_path / "out"), "--all", "--quiet"]) == 0
    quads = wg.Grid.load(tmp_path / "out" / "base" / "grid.json")
    tris = wg.Grid.load(tmp_path / "out" / "tri60" / "grid.json")
    assert quads.method == tris.method == "cbpm"
    assert quads.faces.shape[1] == 4 and tris.faces.shape[1] == 3
    assert "cap-tri60" in (tmp_path / "out" / "tri60" / "report.md").read_text()


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: s.replace('kind = "plane_sections"', 'kind = "spline"'), "cbpm.curves.kind must be one of"),
        (lambda s: s.replace("angle = 90.0", "angel = 90.0"), "unknown field 'cbpm.curves.angel'"),
        (lambda s: s.replace("[variants.tri60.cbpm]\ntriangulate", "[variants.tri60.cbpm]\ntriangulat"),
         "unknown field 'cbpm.triangulat'.*variant 'tri60'"),
        (lambda s: s.replace("[cbpm.curves]", "[cbpm.curve]"), "unknown field 'cbpm.curve'"),
    ],
)
def test_bad_cbpm_scene_names_the_field(tmp_path, edit, message):
    with pytest.raises(SceneError, match=message):
        Scene.load(write(tmp_path, edit(CBPM_CAP)))


def test_unknown_variant(tmp_path):
    with pytest.raises(SceneError, match="no variant 'nope'"):
        Scene.load(write(tmp_path, CBPM_CAP), variant="nope")


def test_report_command_rebuilds_the_report_with_pictures(tmp_path):
    assert main(["run", str(write(tmp_path, SMALL_CAP)), "-o", str(tmp_path / "out"), "--quiet"]) == 0
    for name in ("grid.png", "rods.png"):
        assert (tmp_path / "out" / name).stat().st_size > 10_000
    surface = wg.Surface.load(tmp_path / "out" / "surface.obj")
    assert len(surface.boundary_loops) == 1 and surface.area > 150.0  # the 8 m footprint cap
    assert main(["report", str(tmp_path / "out" / "grid.json"), "-o", str(tmp_path / "again")]) == 0
    text = (tmp_path / "again" / "report.md").read_text()
    assert "![grid over the surface](grid.png)" in text and "alpha'" in text
    assert (tmp_path / "again" / "grid.png").stat().st_size > 10_000


def test_report_command_without_a_surface_says_so(tmp_path, capsys):
    grid = wg.pbpm(wg.scenes.builders.plane(size=(8.0, 8.0)), 2.0)
    grid.save(tmp_path / "g.json")
    assert main(["report", str(tmp_path / "g.json")]) == 2
    assert "--surface" in capsys.readouterr().err
