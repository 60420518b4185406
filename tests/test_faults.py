"""The `warpgrid` command under bad input and faults: one-line errors with a non-zero exit, an
output folder that never holds half a run (failures, SIGINT, SIGKILL, a full disk, two runs at
once, symbolic links), the recording budget, and the first hour's flags. tests/README.md lists
every case with the message it gets."""

import errno
import hashlib
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from pxr import Usd
from scene_files import SMALL_CAP, write

import warpgrid as wg
from warpgrid.cli import main
from warpgrid.outputs import OutputFolder
from warpgrid.scene import Scene
from warpgrid.usd import read_frame, read_time_codes

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROOF = ROOT / "scenes" / "roof.toml"

CAP = SMALL_CAP.replace("footprint_radius = 8.0", "footprint_radius = 6.0") + """
[variants.fine.pbpm]
R = 2.0
"""


def digest(folder):
    """{name: sha1} of the files in ``folder``: what a failed run must leave as it was."""
    return {p.name: hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def staging_left(folder):
    return [p for p in folder.parent.iterdir() if ".warpgrid-staging-" in p.name] + \
           [p for p in folder.iterdir() if ".warpgrid-staging-" in p.name]


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """A folder holding a finished run of the small cap scene, and that scene."""
    base = tmp_path_factory.mktemp("earlier")
    scene = write(base, CAP)
    assert main(["run", str(scene), "-o", str(base / "out"), "--quiet"]) == 0
    return scene, base / "out"


def copy_of(earlier, tmp_path):
    """A fresh copy of the earlier run's folder (tests change theirs)."""
    import shutil

    scene, out = earlier
    shutil.copytree(out, tmp_path / "out")
    return scene, tmp_path / "out"


# ---- the first hour ---------------------------------------------------------------------------


def test_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"warpgrid {wg.__version__}"


def test_the_first_hour_command(tmp_path, capsys):
    scene = write(tmp_path, CAP)
    out = tmp_path / "out"
    assert main(["run", str(scene), "-o", str(out), "-R", "2", "--alpha", "30", "--method", "cbpm", "--no-record",
                 "--quiet"]) == 0
    grid = wg.Grid.load(out / "grid.json")
    assert grid.method == "cbpm" and grid.R == 2.0 and grid.faces.shape[1] == 4
    assert not (out / "grid.usdc").exists()
    captured = capsys.readouterr()
    assert captured.out.startswith("cap: Grid(cbpm") and f"-> {out}/" in captured.out  # the summary, on stdout
    assert captured.err == ""  # quiet: no progress, no Warp banner


def test_progress_names_the_round_and_keeps_warnings_on_their_own_line(tmp_path, capsys):
    scene = write(tmp_path, CAP.replace("[pbpm]\nR = 2.5\nalpha = 90.0", "[cbpm]\nR = 2.0\n[cbpm.curves]\n"
                                        'kind = "plane_sections"\n').replace("[variants.fine.pbpm]\nR = 2.0", ""))
    scene.write_text(scene.read_text() + "\n[record]\nmax_mb = 0.03\n")
    assert main(["run", str(scene), "-o", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert "cap: front " in err and " ring " not in err
    warning = next(line for line in err.splitlines() if "warning:" in line)
    assert warning.startswith("warpgrid: warning: the recording reached its budget")
    assert "warnings.warn" not in err and "GrowthWarning" not in err


def test_run_writes_the_schedule_csvs_and_a_static_final_usd(earlier):
    _, out = earlier
    grid = wg.Grid.load(out / "grid.json")
    rods = (out / "rods.csv").read_text().splitlines()
    assert rods[0] == "id,node_i,node_j,length,type" and len(rods) == len(grid.rods) + 1
    types = (out / "types.csv").read_text().splitlines()
    assert len(types) - 1 == wg.rod_schedule(grid, 0.01).types
    assert read_time_codes(out / "grid_final.usdc") == []  # one frame, default values
    stage = Usd.Stage.Open(str(out / "grid_final.usdc"))
    points = np.array(stage.GetPrimAtPath("/World/Grid/Nodes").GetAttribute("points").Get())
    np.testing.assert_allclose(points, grid.nodes, atol=1e-4)
    assert "rod types" in (out / "report.md").read_text()


@pytest.mark.parametrize("to, name", [("csv", "tables"), ("obj", "grid.obj"), ("usd", "grid.usdc"),
                                      ("json", "grid.json"), ("3dm", "grid.3dm")])
def test_export_command(earlier, tmp_path, capsys, to, name):
    _, out = copy_of(earlier, tmp_path)
    (out / "grid.obj").unlink()
    (out / "grid.json").rename(out / "saved.json")
    target = tmp_path / "exports" / name
    target.parent.mkdir()
    assert main(["export", str(out / "saved.json"), "--to", to, "-o", str(target)]) == 0
    assert str(target) in capsys.readouterr().out
    grid = wg.Grid.load(out / "saved.json")
    if to == "csv":
        assert sorted(p.name for p in target.iterdir()) == ["members.csv", "nodes.csv", "rods.csv", "types.csv"]
    elif to == "obj":
        assert sum(line.startswith("v ") for line in target.read_text().splitlines()) == len(grid.nodes)
    elif to == "usd":
        frame = read_frame(target, None)
        np.testing.assert_allclose(frame[0], grid.nodes, atol=1e-4)
    elif to == "json":
        np.testing.assert_allclose(wg.Grid.load(target).nodes, grid.nodes)
    else:
        rhino3dm = pytest.importorskip("rhino3dm")
        assert len(rhino3dm.File3dm.Read(str(target)).Objects) >= len(grid.nodes)
    assert list(target.parent.iterdir()) == [target]  # no temporary file left


def test_export_beside_the_grid_by_default(earlier, tmp_path):
    _, out = copy_of(earlier, tmp_path)
    assert main(["export", str(out / "grid.json"), "--to", "csv"]) == 0
    assert (out / "tables" / "members.csv").is_file()


def test_import_from_a_checkout():
    code = "import sys; sys.path.insert(0, '.'); import warpgrid, warpgrid.kernels.coulomb; print(warpgrid.__file__)"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith(str(ROOT / "warpgrid"))
    assert "Warp 1." not in done.stdout + done.stderr  # no banner on import


# ---- one-line errors -----------------------------------------------------------------------------


def _cases(tmp):
    """(argv, message) of bad input a new user gives; each must print one line and exit 2."""
    cap = write(tmp, CAP)
    bad_utf8 = tmp / "latin1.toml"
    bad_utf8.write_bytes(CAP.replace("cap", "c\xe4p").encode("latin-1"))
    noise = tmp / "noise.obj"
    noise.write_bytes(np.random.default_rng(0).bytes(3000))
    txt = tmp / "mesh.txt"
    txt.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    nan = tmp / "nan.json"
    nan.write_text('{"schema_version": 1, "nodes": [[NaN, 0, 0]], "rods": [], "faces": [], "R": 1.0}')
    null = tmp / "null.json"
    null.write_text("null")
    a_file = tmp / "a_file"
    a_file.write_text("x")

    def scene(old, new, name):
        return str(write(tmp, CAP.replace(old, new), name))

    def mesh_scene(mesh, name):
        return str(write(tmp, CAP.replace('builder = "sphere_cap"', f'file = "{mesh.name}"')
                         .replace("[surface.params]\nradius = 30.0\nfootprint_radius = 6.0\n", ""), name))

    out = str(tmp / "out")
    return [
        (["run", str(tmp / "nope.toml"), "-o", out], "nope.toml: no such scene file"),
        (["run", str(bad_utf8), "-o", out], "not a UTF-8 text file"),
        (["run", scene("R = 2.5", 'R = "two"', "s1.toml"), "-o", out], r"\[pbpm\]: pbpm: R must be a number"),
        (["run", scene("alpha = 90.0", 'alpha = "x"', "s2.toml"), "-o", out], "pbpm: alpha must be a number"),
        (["run", scene("alpha = 90.0", "max_rings = [3]", "s3.toml"), "-o", out], "max_rings must be an integer"),
        (["run", scene("radius = 30.0", 'radius = "big"', "s4.toml"), "-o", out],
         "surface.params.radius must be a number"),
        (["run", scene("[record]", "[record]", "s5.toml") + "x", "-o", out], "no such scene file"),
        (["run", mesh_scene(noise, "s6.toml"), "-o", out], "cannot read .*noise.obj as a mesh"),
        (["run", mesh_scene(txt, "s7.toml"), "-o", out], "cannot tell the mesh format of 'mesh.txt'"),
        (["run", str(cap), "-o", out, "--device", "cuda:0"] if not _has_cuda() else ["run", str(cap), "-o", out,
                                                                                     "--device", "cuda:9"],
         r"--device: no Warp device 'cuda:\d'"),
        (["run", str(cap), "-o", out, "--device", "gpu"], "--device: no Warp device 'gpu'"),
        (["run", str(cap), "-o", str(a_file)], "output folder .*a_file is a file"),
        (["run", str(cap), "-o", "/proc/warpgrid-test/out"], "cannot make the output folder"),
        (["run", str(cap), "-o", out, "-R", "0.001"], r"about [\d,]+ nodes at R = 0.001 m.*over max_nodes"),
        (["run", str(cap), "-o", out, "-R", "100"], "R = 100 m is too large for this surface"),
        (["run", str(cap), "-o", out, "--max-nodes", "10"], "over max_nodes = 10"),
        (["run", scene("[variants.fine.pbpm]", '[variants."../../x".pbpm]', "s8.toml"), "-o", out, "--all"],
         r"variant name '../../x' is not a plain folder name"),
        (["run", scene("[variants.fine.pbpm]", '[variants."/abs/dir".pbpm]', "s9.toml"), "-o", out, "--all"],
         r"variant name '/abs/dir' is not a plain folder name"),
        (["run", str(cap), "-o", out, "--variant", "nope"], "no variant 'nope'"),
        (["run", scene("[surface.params]", 'units = "mm"\n[surface.params]', "s10.toml"), "-o", out],
         "surface.units applies to a surface.file, not a builder"),
        (["run", str(cap), "-o", out, "--record-every", "0"],
         "record.every must be a whole number >= 1"),
        (["report", str(tmp / "nonexist.json")], "report: no such file: .*nonexist.json$"),
        (["report", str(tmp)], "is a folder; pass the grid file"),
        (["report", str(nan)], "Grid.load: .*nan.json"),
        (["report", str(null)], "null.json is not a warpgrid grid file"),
        (["export", str(tmp / "nonexist.json"), "--to", "obj"], "export: no such file"),
    ]


def _has_cuda():
    import warp as wp

    return wp.get_cuda_device_count() > 0


def test_bad_input_gets_one_line_and_exit_2(tmp_path, capsys):
    for argv, message in _cases(tmp_path):
        start = time.perf_counter()
        status = main(argv)
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert status == 2, (argv, err)
        assert len(lines) == 1 and lines[0].startswith("warpgrid: error: "), (argv, err)
        assert re.search(message, lines[0]), (message, lines[0])
        assert "--surface" not in lines[0] or "surface" in message
        assert time.perf_counter() - start < 30.0
        assert not (tmp_path / "out").exists()  # a failed first run leaves no folder behind


def test_report_without_its_surface_says_pass_surface(earlier, tmp_path, capsys):
    _, out = copy_of(earlier, tmp_path)
    (out / "surface.obj").unlink()
    assert main(["report", str(out / "grid.json")]) == 2
    assert "pass the surface mesh with --surface" in capsys.readouterr().err


def test_debug_shows_the_traceback(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "out"), "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().endswith("no such scene file")


# ---- nothing lost --------------------------------------------------------------------------------


@pytest.mark.parametrize("flags", [["-R", "-1"], ["--alpha", "nan"], ["--device", "nope"], ["--method", "cbpm",
                                                                                              "--alpha", "1e400"]])
def test_a_failed_run_leaves_the_earlier_run_intact(earlier, tmp_path, flags):
    scene, out = copy_of(earlier, tmp_path)
    before = digest(out)
    assert main(["run", str(scene), "-o", str(out), "--quiet", *flags]) == 2
    assert digest(out) == before and not staging_left(out)


def test_a_read_only_file_in_out_is_replaced(earlier, tmp_path):
    scene, out = copy_of(earlier, tmp_path)
    (out / "grid.json").chmod(0o444)
    assert main(["run", str(scene), "-o", str(out), "--quiet", "-R", "2.2", "--no-record"]) == 0
    assert wg.Grid.load(out / "grid.json").R == 2.2
    assert not (out / "grid.usdc").exists()  # the earlier run's recording is not left beside this run


def test_symlinks_in_out_are_replaced_not_followed(earlier, tmp_path):
    scene, out = copy_of(earlier, tmp_path)
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    (out / "grid.json").unlink()
    (out / "grid.json").symlink_to(target)
    assert main(["run", str(scene), "-o", str(out), "--quiet", "--no-record"]) == 0
    assert target.read_text() == "keep me"
    assert not (out / "grid.json").is_symlink() and wg.Grid.load(out / "grid.json").R == 2.5


def test_all_does_not_write_through_a_linked_variant_folder(tmp_path, capsys):
    scene = write(tmp_path, CAP)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "fine").symlink_to(elsewhere)
    assert main(["run", str(scene), "-o", str(tmp_path / "out"), "--all", "--quiet", "--no-record"]) == 2
    assert "is a symbolic link" in capsys.readouterr().err and list(elsewhere.iterdir()) == []


def test_two_runs_into_one_folder_at_once(earlier, tmp_path, capsys):
    scene, out = copy_of(earlier, tmp_path)
    before = digest(out)
    with OutputFolder(out):  # another run holds the folder
        assert main(["run", str(scene), "-o", str(out), "--quiet"]) == 2
    assert "another warpgrid run is writing" in capsys.readouterr().err
    assert digest(out) == before


def test_a_killed_runs_staging_folder_is_swept(earlier, tmp_path):
    scene, out = copy_of(earlier, tmp_path)
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = tmp_path / f".out.warpgrid-staging-{done.stdout.strip()}-abcd"
    dead.mkdir()
    (dead / "grid.usdc").write_bytes(b"half a file")
    assert main(["run", str(scene), "-o", str(out), "--quiet", "--no-record"]) == 0
    assert not dead.exists()


def _full_disk(monkeypatch):
    """Every text file written from now on fails as on a full disk."""
    real = pathlib.Path.write_text

    def write_text(self, *args, **kwargs):
        if self.name == "report.md":
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "write_text", write_text)


def test_a_full_disk_mocked_leaves_the_earlier_run(earlier, tmp_path, capsys, monkeypatch):
    scene, out = copy_of(earlier, tmp_path)
    before = digest(out)
    _full_disk(monkeypatch)
    assert main(["run", str(scene), "-o", str(out), "--quiet", "-R", "2.2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0] and "as they were" in err[0]
    assert digest(out) == before and not staging_left(out)


def test_a_failed_usd_save_is_not_saved_again(earlier, tmp_path, capsys, monkeypatch):
    scene, out = copy_of(earlier, tmp_path)
    before = digest(out)
    saves = []

    def save(self):
        saves.append(1)
        raise RuntimeError("\n\tError in 'Write' at line 78 : 'Error occurred writing file: No space left on device'")

    monkeypatch.setattr(wg.UsdRecorder, "_save", save)
    assert main(["run", str(scene), "-o", str(out), "--quiet"]) == 1
    assert "'" not in capsys.readouterr().err.split("error: ")[1].split(";")[0]  # the reason, not pxr's C++ place
    assert len(saves) == 1 and digest(out) == before


def _can_mount_tmpfs(path):
    if os.geteuid() != 0:
        return False
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(path)], capture_output=True)
    return done.returncode == 0


def test_a_full_disk_on_a_small_tmpfs(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if not _can_mount_tmpfs(disk):
        pytest.skip("mounting a tmpfs needs root (the mocked full disk runs everywhere)")
    try:
        scene = write(tmp_path, CAP)
        out = disk / "out"
        run = [sys.executable, "-m", "warpgrid.cli", "run", str(scene), "-o", str(out), "--quiet"]
        assert subprocess.run(run + ["--no-record"], capture_output=True, timeout=120).returncode == 0
        before = digest(out)
        done = subprocess.run(run + ["-R", "0.7"], capture_output=True, text=True, timeout=120)
        assert done.returncode == 1, done.stderr  # not 139: no segfault saving again after a failed save
        assert "No space left on device" in done.stderr and len(done.stderr.strip().splitlines()) == 1
        assert digest(out) == before and not staging_left(out)
    finally:
        subprocess.run(["umount", str(disk)])


def _interrupt(tmp_path, sig):
    """A CLI run of the roof at R = 0.5 m (minutes long), sent ``sig`` once ring 5 shows; the folder
    held an earlier run. Returns (process, stderr, folder, digest before)."""
    out = tmp_path / "out"
    assert main(["run", str(ROOF), "-o", str(out), "--quiet", "-R", "3"]) == 0
    before = digest(out)
    process = subprocess.Popen([sys.executable, "-m", "warpgrid.cli", "run", str(ROOF), "-o", str(out), "-R", "0.5"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    seen, start = b"", time.perf_counter()
    while b"ring   5/" not in seen and time.perf_counter() - start < 60:
        chunk = process.stderr.read(1)
        if not chunk:
            break
        seen += chunk
    process.send_signal(sig)
    _, rest = process.communicate(timeout=60)
    return process, (seen + rest).decode(), out, before


def test_sigint_keeps_a_partial_recording_apart_from_the_earlier_run(tmp_path):
    process, err, out, before = _interrupt(tmp_path, signal.SIGINT)
    assert process.returncode == 130, err
    assert "warpgrid: interrupted" in err and "Traceback" not in err
    assert {k: v for k, v in digest(out).items()} == before  # every earlier file as it was
    partial = out / "partial"
    assert "interrupted" in (partial / "PARTIAL.txt").read_text()
    stage = Usd.Stage.Open(str(partial / "grid.usdc"))
    assert stage.GetRootLayer().customLayerData["warpgrid"]["partial"] is True
    assert len(read_time_codes(partial / "grid.usdc")) > 5
    assert not staging_left(out)


def test_sigkill_leaves_the_earlier_run_and_no_cut_file(tmp_path):
    process, _, out, before = _interrupt(tmp_path, signal.SIGKILL)
    assert process.returncode == -signal.SIGKILL
    assert digest(out) == before and not (out / "partial").exists()
    assert staging_left(out)  # the dead run's staging folder, swept by the next run:
    assert main(["run", str(ROOF), "-o", str(out), "--quiet", "-R", "3", "--no-record"]) == 0
    assert not staging_left(out)


def test_a_scene_reads_a_millimetre_mesh_with_its_units(tmp_path, capsys):
    import trimesh

    cap = wg.scenes.builders.sphere_cap(radius=30.0, footprint_radius=6.0)
    trimesh.Trimesh(cap.vertices * 1000.0, cap.faces).export(tmp_path / "cap_mm.stl")
    text = CAP.replace('builder = "sphere_cap"', 'file = "cap_mm.stl"\nunits = "mm"')
    scene = write(tmp_path, text.replace("[surface.params]\nradius = 30.0\nfootprint_radius = 6.0\n", ""))
    assert main(["run", str(scene), "-o", str(tmp_path / "out"), "--quiet", "--no-record"]) == 0
    surface = wg.Surface.load(tmp_path / "out" / "surface.obj")
    assert surface.area == pytest.approx(cap.area, rel=1e-4)


# ---- budgets -------------------------------------------------------------------------------------


def test_the_recording_keeps_to_its_budget(tmp_path, capsys):
    scene = write(tmp_path, CAP + "\n[record]\nmax_mb = 0.3\n")
    assert main(["run", str(scene), "-o", str(tmp_path / "out"), "--quiet"]) == 0
    assert re.search(r"warpgrid: warning: the recording reached its budget of 0.3 MB .* record every \d+th iteration "
                     r"\(--record-every", capsys.readouterr().err)
    usd = tmp_path / "out" / "grid.usdc"
    assert usd.stat().st_size <= 0.3e6
    grid = wg.Grid.load(tmp_path / "out" / "grid.json")
    nodes, _, _ = read_frame(usd, read_time_codes(usd)[-1])
    np.testing.assert_allclose(nodes, grid.nodes, atol=1e-4)  # the final grid is recorded
    assert "reached its budget" in (tmp_path / "out" / "report.md").read_text()


def test_record_every_flag(tmp_path):
    scene = write(tmp_path, CAP)
    assert main(["run", str(scene), "-o", str(tmp_path / "a"), "--quiet"]) == 0
    assert main(["run", str(scene), "-o", str(tmp_path / "b"), "--quiet", "--record-every", "5"]) == 0
    a, b = (len(read_time_codes(tmp_path / x / "grid.usdc")) for x in "ab")
    assert b < a / 2


# ---- the README ----------------------------------------------------------------------------------


def test_the_readme_scene_example_is_a_valid_scene(tmp_path):
    text = (ROOT / "README.md").read_text()
    block = text.split("## Scene files", 1)[1].split("```toml", 1)[1].split("```", 1)[0]
    path = write(tmp_path, block, "shell.toml")
    scene = Scene.load(path)  # checks every variant too
    assert scene.method == "cbpm" and scene.record_mb == 500 and scene.surface_spec["units"] == "mm"
    assert Scene.load(path, variant="quads90").params["curves"]["angle"] == 90.0


def test_the_readme_two_commands_are_two():
    text = (ROOT / "README.md").read_text()
    block = text.split("## Two commands", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    commands = [line for line in block.strip().splitlines() if line.strip()]
    assert len(commands) == 2
    assert "pip install" in commands[0] and "warpgrid demo" in commands[0]
    assert "pip install" in commands[1] and "pytest" in commands[1]
    assert "A novel progressive grid generation method for free-form grid" in text


def test_report_and_export_leave_a_partial_result_alone(earlier, tmp_path):
    _, out = copy_of(earlier, tmp_path)
    (out / "partial").mkdir()
    (out / "partial" / "PARTIAL.txt").write_text("interrupted")
    assert main(["report", str(out / "grid.json")]) == 0
    assert main(["export", str(out / "grid.json"), "--to", "obj", "-o", str(out / "copy.obj")]) == 0
    assert (out / "partial" / "PARTIAL.txt").read_text() == "interrupted"


def test_out_as_a_mount_point_stages_inside_it(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if not _can_mount_tmpfs(disk):
        pytest.skip("mounting a tmpfs needs root")
    try:
        scene = write(tmp_path, CAP)
        assert main(["run", str(scene), "-o", str(disk), "--quiet", "--no-record"]) == 0  # no cross-device rename
        assert (disk / "grid.json").is_file() and not staging_left(disk)
    finally:
        subprocess.run(["umount", str(disk)])
