"""One process at a time in librosa's numba kernels, so their compile cache is never written twice at once.

librosa's kernels are numba functions compiled on first use and cached on disk (beside
librosa's sources, or in ``NUMBA_CACHE_DIR``). Two processes that fill an empty cache at
the same moment can leave a guvectorize wrapper's file from one and the kernel's file from
the other (numba/numba#10128, open): every later process that loads the pair segfaults, so
one unlucky pair of concurrent first runs (two `sequence check` with `tempo auto`, a farm
of score renders starting together) would break the install for good. Seen in this
project's CI, where two test workers did exactly that.

``numba_cache_lock()`` holds an exclusive ``flock`` on ``lock_path()`` (in the cache
folder numba uses, or the temporary folder) for the duration of a beat analysis, so the
processes of this program take turns; an analysis on a warm cache takes a second or two,
a cold one (compiling) tens of seconds once. Where the lock cannot be had at all (no
``fcntl``, a folder that cannot hold the file) the analysis runs without it, as before.
Hand-written (a dozen lines over ``fcntl``) rather than a file-lock package: the project
needs one blocking exclusive lock on Linux and macOS, nothing more.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["lock_path", "numba_cache_lock", "LOCK_NAME"]

LOCK_NAME = "sequencer-numba.lock"


def lock_path() -> Path:
    """The lock file: in ``NUMBA_CACHE_DIR`` when it is set (processes sharing that cache
    share the lock), else in the temporary folder (every process on the machine)."""
    folder = os.environ.get("NUMBA_CACHE_DIR") or tempfile.gettempdir()
    return Path(folder) / LOCK_NAME


def _open(path: Path) -> int | None:
    """A descriptor on the lock file (created if need be; read-only when another user
    made it: flock needs no write access), or None."""
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
    for flags in (os.O_RDWR | os.O_CREAT, os.O_RDONLY):
        try:
            return os.open(path, flags, 0o666)
        except OSError:
            continue
    return None


@contextlib.contextmanager
def numba_cache_lock():
    """Hold the lock (waiting for it) for the block; without fcntl or a lock file, just
    run the block."""
    try:
        import fcntl
    except ImportError:          # not POSIX: no lock
        yield
        return
    fd = _open(lock_path())
    if fd is None:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            os.close(fd)
            fd = None
        yield
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
