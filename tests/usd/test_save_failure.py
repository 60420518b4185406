"""A save that fails (a full disk) stops the recording with an OSError, never a crash: the layer of
a failed crate save must not be saved or read again (pxr segfaults), so the recorder lets go of
it, removes the incomplete file, and closing again is safe."""

import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from meshes import hex_patch

from warpgrid.usd import UsdRecorder, read_time_codes


def full_disk_after(monkeypatch, saves: int):
    """Make every save after the first ``saves`` fail as pxr does when the disk is full."""
    real = UsdRecorder._write_layer
    done = []

    def write_layer(self):
        if len(done) >= saves:
            raise RuntimeError("Error in 'ArFilesystemWritableAsset::Write': No space left on device")
        done.append(1)
        real(self)

    monkeypatch.setattr(UsdRecorder, "_write_layer", write_layer)


def test_a_failed_periodic_save_raises_oserror_and_closes(tmp_path, monkeypatch):
    full_disk_after(monkeypatch, 1)
    nodes, rods, tris = hex_patch(2)
    path = tmp_path / "grid.usdc"
    with pytest.raises(OSError, match=r"saving .*grid.usdc failed \(.*No space left on device\).*removed"):
        with UsdRecorder(path, save_every=2) as rec:
            for _ in range(10):
                rec.record(nodes, rods, tris)
    assert rec.closed and rec.stage is None and rec.frames == 4
    assert not path.exists()
    rec.close()  # closing again is safe, and does nothing
    with pytest.raises(RuntimeError, match="recorder is closed .saving failed"):
        rec.record(nodes, rods, tris)
    # the same path records again afterwards
    monkeypatch.undo()
    with UsdRecorder(path) as again:
        again.record(nodes, rods, tris)
    assert read_time_codes(path) == [0]


def test_a_failed_final_save_raises_from_close_or_warns_beside_another_error(tmp_path, monkeypatch):
    nodes, rods, tris = hex_patch(1)
    full_disk_after(monkeypatch, 0)
    with pytest.raises(OSError, match="No space left"):
        with UsdRecorder(tmp_path / "a.usdc", save_every=None) as rec:
            rec.record(nodes, rods, tris)
    assert rec.closed
    # an error already on its way is not hidden by the failed save: that one becomes a warning
    with pytest.warns(RuntimeWarning, match="No space left"), pytest.raises(KeyError, match="boom"):
        with UsdRecorder(tmp_path / "b.usdc", save_every=None) as rec:
            rec.record(nodes, rods, tris)
            raise KeyError("boom")


_FILL_THE_DISK = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from meshes import hex_patch
    from warpgrid.usd import UsdRecorder
    nodes, rods, tris = hex_patch(20)
    rng = np.random.default_rng(0)
    try:
        with UsdRecorder({path!r}, save_every=10, rod_tolerance=0.0) as rec:
            for _ in range(400):
                rec.record(nodes + rng.normal(scale=0.1, size=nodes.shape), rods, tris)
    except OSError as err:
        print("OSError:", err)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux") or shutil.which("mount") is None, reason="needs mount")
def test_a_really_full_disk_does_not_crash(tmp_path):
    """On a 1 MiB tmpfs (where this machine lets us mount one): the recording fills it."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        tests = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        script = _FILL_THE_DISK.format(tests=tests, path=str(disk / "grid.usdc"))
        # in a child: a regression would crash the interpreter (rc 139), not fail a test
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        assert "OSError: UsdRecorder: saving" in done.stdout and "No space left on device" in done.stdout
        assert not (disk / "grid.usdc").exists()
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)

