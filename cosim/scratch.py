"""Temporary folders a process owns, removed on every way out.

An unpacked FMU or a sweep worker's copies of the diagram's files live in a
folder ``cosim-<kind>-<pid>-XXXX`` of the temporary directory. It goes

* when its owner removes it (an FMU block when it closes: the plan closes every
  block on success, failure and Ctrl-C);
* at interpreter exit, for any this process still holds (a plan nobody closed);
* when any later process makes a folder, if the process that made it no longer
  exists (killed by a signal, SIGKILL included, or a Dask worker that died).
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from pathlib import Path

_PATTERN = re.compile(r"^cosim-[a-z]+-(\d+)-")
_held: set[Path] = set()
_swept = False


def folder(kind: str) -> Path:
    """A fresh folder ``cosim-<kind>-<pid>-XXXX`` that this process owns."""
    _sweep_stale()
    made = Path(tempfile.mkdtemp(prefix=f"cosim-{kind}-{os.getpid()}-"))
    _held.add(made)
    return made


def remove(path: Path | None) -> None:
    """Remove a folder made by :func:`folder` (nothing if None or already gone)."""
    if path is None:
        return
    shutil.rmtree(path, ignore_errors=True)
    _held.discard(Path(path))


@atexit.register
def _remove_held() -> None:
    for path in list(_held):
        remove(path)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's process: alive, and not ours to clean
        return True
    return True


def _sweep_stale() -> None:
    """Remove the folders of processes that no longer exist (once per process)."""
    global _swept
    if _swept:
        return
    _swept = True
    try:
        entries = list(Path(tempfile.gettempdir()).iterdir())
    except OSError:
        return
    for entry in entries:
        match = _PATTERN.match(entry.name)
        if match and int(match.group(1)) != os.getpid() and not _alive(int(match.group(1))):
            shutil.rmtree(entry, ignore_errors=True)
