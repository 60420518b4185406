"""An output folder that never holds half a run: files are written into a staging folder beside it
and moved in, complete, at the end.

A run of `warpgrid run` takes minutes and is killed, interrupted, or meets a full disk; scripts run
two at once into one folder. :class:`OutputFolder` makes each of these leave the earlier run's
files as they were:

- before the run: OUT must be (or become) a writable folder, and no other run may hold it (an
  advisory lock on the folder); a staging folder is made in OUT's parent (inside OUT where the
  parent is read-only), on the same file system, so that moving a file in is one atomic rename;
- during the run: every file goes into the staging folder (:meth:`OutputFolder.path`);
- at the end (:meth:`OutputFolder.commit`): each file is renamed into OUT, replacing the earlier
  run's (a symbolic link in OUT is replaced, never followed), and the earlier run's outputs that
  this run did not write are removed, so OUT holds one run;
- on a failure (:meth:`OutputFolder.abandon`): the staging folder goes, OUT is untouched; after
  SIGKILL a later run removes the staging folder left behind by a dead process;
- on an interruption (:meth:`OutputFolder.keep_partial`): what was written so far moves into
  ``OUT/partial/`` with a note saying so, beside the earlier run's files.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from .errors import GridError

__all__ = ["OUTPUTS", "OutputFolder", "PARTIAL"]

OUTPUTS = ("grid.json", "grid.obj", "grid.usdc", "grid_final.usdc", "report.md", "grid.png", "rods.png",
           "surface.obj", "rods.csv", "types.csv")
"""The files a run writes: one run's set, the earlier run's removed when a new one lands."""

PARTIAL = "partial"
"""The folder in OUT that keeps an interrupted run's files."""

_STAGING = ".warpgrid-staging-"


class OutputFolder:
    """The output folder ``out`` of one run, written atomically (see the module notes).

    Parameters
    ----------
    out : str or Path
        The folder; made (with its parents) if missing.
    outputs : tuple of str
        The names a run writes (:data:`OUTPUTS`): those of an earlier run that this one did not
        write are removed on :meth:`commit`.
    replaces_run : bool
        Whether a commit replaces a whole run, so an interrupted run's OUT/partial/ goes too
        (not for `warpgrid report`, which redraws the pictures of a run it leaves as it is).

    Raises
    ------
    GridError
        ``out`` is a file, cannot be made or written, or another run is writing it.
    """

    def __init__(self, out, *, outputs: tuple[str, ...] = OUTPUTS, replaces_run: bool = True):
        self.out = Path(os.path.abspath(os.fspath(out)))
        self.outputs, self.replaces_run = outputs, replaces_run
        self.created = _make_folder(self.out)
        self._lock = _lock(self.out)
        _sweep(self.out)
        self.staging = Path(_staging_folder(self.out))

    def path(self, name: str) -> Path:
        """Where the run writes ``name`` (a plain file name) now: in the staging folder."""
        if Path(name).name != name or name in ("", ".", ".."):
            raise GridError(f"output file name must be a plain name, got {name!r}")
        return self.staging / name

    def commit(self) -> list[Path]:
        """Move every file of the staging folder into OUT (one atomic rename each), drop the earlier
        run's other outputs (and, replacing a run, an old partial result), remove the staging
        folder; returns the files in OUT."""
        moved = []
        written = sorted(p.name for p in self.staging.iterdir() if p.is_file() and not p.is_symlink())
        for name in written:
            source, target = self.staging / name, self.out / name
            if target.is_dir() and not target.is_symlink():
                raise GridError(f"{target} is a folder; warpgrid writes a file of that name there: move it away")
            os.replace(source, target)  # replaces a symbolic link itself, never what it points to
            moved.append(target)
        self.created = False  # OUT holds this run now
        for name in self.outputs:
            stale = self.out / name
            if name not in written and (stale.is_file() or stale.is_symlink()):
                stale.unlink()
        if self.replaces_run:
            _remove(self.out / PARTIAL)
        self.abandon()
        return moved

    def keep_partial(self, note: str) -> Path:
        """Move what was written so far into OUT/partial/ with ``note`` in PARTIAL.txt, beside the
        earlier run's files (which stay); returns that folder."""
        (self.staging / "PARTIAL.txt").write_text(note.rstrip() + "\n")
        target = self.out / PARTIAL
        _remove(target)
        os.replace(self.staging, target)
        self.created = False
        self.close()
        return target

    def abandon(self):
        """Remove the staging folder; OUT stays as it was (and goes, if this run made it and it is
        still empty)."""
        _remove(self.staging)
        if self.created:
            try:
                self.out.rmdir()
            except OSError:
                pass  # not empty: it holds this run's files now
        self.close()

    def close(self):
        """Release the lock (idempotent)."""
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._lock is not None:
            self.abandon()
        return False


def _make_folder(out: Path) -> bool:
    """Make ``out`` if missing (True if made); GridError if it is a file or not writable."""
    if out.exists() and not out.is_dir():
        raise GridError(f"output folder {out} is a file; pass a folder with -o")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GridError(f"cannot make the output folder {out} ({err.strerror}); pass another -o") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise GridError(f"the output folder {out} is not writable; pass another -o")
    return created


def _lock(out: Path) -> int:
    """An exclusive advisory lock on the folder itself (no lock file in it); GridError if taken."""
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        os.close(fd)
        if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
            raise GridError(f"another warpgrid run is writing {out}; wait for it to end or pass another -o") from None
        raise
    return fd


def _staging_folder(out: Path) -> str:
    """A fresh staging folder on OUT's file system: in its parent, else (a read-only parent, or OUT a
    mount point) in OUT."""
    prefix = f".{out.name}{_STAGING}{os.getpid()}-"
    umask = os.umask(0)
    os.umask(umask)
    same_disk = out.parent.stat().st_dev == out.stat().st_dev  # OUT may be a mount point: rename within it
    for where in (out.parent, out) if same_disk else (out,):
        try:
            folder = tempfile.mkdtemp(prefix=prefix, dir=where)
        except OSError:
            continue
        os.chmod(folder, 0o777 & ~umask)  # mkdtemp's 0700 would carry into OUT/partial/
        return folder
    raise GridError(f"cannot write in the output folder {out} or beside it; pass another -o")


def _sweep(out: Path):
    """Remove staging folders of ``out`` left by runs that died (SIGKILL): their process is gone."""
    prefix = f".{out.name}{_STAGING}"
    for where in (out.parent, out):
        try:
            entries = list(where.iterdir())
        except OSError:
            continue
        for entry in entries:
            if entry.name.startswith(prefix) and entry.is_dir() and not entry.is_symlink():
                pid = entry.name[len(prefix):].split("-", 1)[0]
                if pid.isdigit() and not _alive(int(pid)):
                    _remove(entry)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove(path: Path):
    """Remove a file, link or folder tree (a link is removed, not followed); nothing if absent."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
