"""Run directories that never mix two runs: staged, locked, renamed into place when done.

A run writes into ``<out>.incomplete`` (a sibling, so the final rename stays on one file system
and is atomic) while it holds the lock ``.<out>.lock``; when it ends, however it ends short of a
kill, the staging directory replaces ``<out>`` whole. So ``<out>`` only ever holds one complete
run (never a file of an older one), a second writer is refused instead of interleaving its
messages, and a killed run leaves ``<out>.incomplete`` for ``boundwalk recover``.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

from controller.errors import BoundwalkError

__all__ = ["RunDir", "RunDirError", "RunLock", "final_dir", "move_into_place", "staging_dir"]

STAGING_SUFFIX = ".incomplete"


class RunDirError(BoundwalkError):
    """An output directory that cannot take a run (exists, locked, not a directory)."""


def staging_dir(out: Path) -> Path:
    """Where a run into ``out`` writes until it ends (and a killed run's log stays)."""
    return out.with_name(out.name + STAGING_SUFFIX)


def final_dir(path: Path) -> Path:
    """The run directory a path names: ``out`` for ``out`` and for ``out.incomplete``."""
    name = path.name
    return path.with_name(name[: -len(STAGING_SUFFIX)]) if name.endswith(STAGING_SUFFIX) else path


class RunLock:
    """An exclusive lock on run directory ``out`` (flock on ``.<out>.lock``).

    flock, not an O_EXCL marker file: the kernel drops it when its holder dies, so a killed run
    leaves no lock behind to be cleared by hand.
    """

    def __init__(self, out: Path):
        self.out = Path(out)
        self.path = self.out.with_name(f".{self.out.name}.lock")
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise RunDirError(
                    f"{self.out}: another run is writing it (pid {holder}, lock {self.path})"
                ) from None
            # the holder before us may have unlinked the file after we opened it: a lock on
            # that unlinked inode excludes no one, so retry on the file now at the path
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, str(os.getpid()).encode())
                self._fd = fd
                return self
            os.close(fd)

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            self.path.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None


class RunDir:
    """The output directory of one run, used as ``with RunDir(out, force) as rd:`` and written
    through ``rd.path`` (the staging directory); ``rd.commit()`` moves it into place.

    Refused (before anything is written): ``out`` a file; ``out`` a non-empty directory or a
    killed run's staging directory present, unless ``force`` (which replaces them whole); ``out``
    locked by another run. Leaving the block without ``commit`` (an exception) keeps the staging
    directory, marked incomplete by its name, once ``keep`` is set; before, removes it.
    """

    def __init__(self, out: Path, force: bool = False):
        self.out = Path(out)
        self.path = staging_dir(self.out)
        self.force = force
        self.keep = False  # set once the run has logged something: then kept on an error
        self._lock = RunLock(self.out)

    def __enter__(self) -> RunDir:
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self._lock.__enter__()
        try:
            self._claim()
        except BaseException:
            self._lock.__exit__()
            raise
        return self

    def _claim(self) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise RunDirError(f"{self.out}: exists and is not a directory; give another --out")
        if self.out.is_dir() and any(self.out.iterdir()) and not self.force:
            raise RunDirError(f"{self.out}: exists and is not empty; give another --out, or "
                              "--force to replace it")
        if self.path.exists():
            if not self.force:
                raise RunDirError(
                    f"{self.path}: a killed run's log; `boundwalk recover {self.out}` keeps it, "
                    "--force replaces it")
            _remove(self.path)
        self.path.mkdir()

    def commit(self) -> Path:
        """Replace ``out`` with the staging directory; return ``out``."""
        return move_into_place(self.path, self.out)

    def __exit__(self, exc_type, *exc) -> None:
        # an error before the run logged anything (its set-up failed) leaves nothing to recover
        if exc_type is not None and not self.keep and self.path.exists():
            _remove(self.path)
        self._lock.__exit__()


def move_into_place(staging: Path, out: Path) -> Path:
    """Rename ``staging`` to ``out``, replacing whatever ``out`` was (the caller holds its
    lock); return ``out``. The old one is renamed aside first: a rename cannot replace a
    non-empty directory, and ``out`` is never a mix of both."""
    if out.exists() or out.is_symlink():
        trash = out.with_name(f".{out.name}.replaced")
        _remove(trash)
        os.rename(out, trash)
        os.rename(staging, out)
        _remove(trash)
    else:
        os.rename(staging, out)
    return out


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()
