"""The recording as it streams to disk, so that a run killed by anything keeps its samples.

While ``cosim run`` runs, the recorder's rows do not live in the process's own
memory but in a file of the run's staging folder mapped into it
(``recording.f64``: float64, C order, one row per sample), and the number of
complete rows in a second mapped file (``recording.rows``: int64). Both loops
write them through the mapping as they record. A page written through a shared
mapping belongs to the kernel's page cache, not to the process, so it reaches
the disk whatever ends the process short of a machine crash: SIGKILL, a
segfaulting FMU, the out-of-memory killer, the watchdog giving up on a call that
never returns.

Before the loop starts, the staging folder gets a ``run.json`` with ``status:
incomplete`` and a ``journal`` entry saying how to read the rows
(:func:`read_journal`); the finished run's ``Result.save`` into that folder
writes its series and final run.json over them and removes the journal
(:func:`remove`). The space is
reserved with ``posix_fallocate`` first: a full disk is known before the run and
never kills it with SIGBUS halfway; a recording that would not leave room for the
time series written after it is not streamed either (it then stays in memory, with
a notice, as it always did).
"""

from __future__ import annotations

import json
import mmap
import os
import shutil
from pathlib import Path

import numpy as np

from cosim.files import atomic_path, jsonable
from cosim.notices import notice

#: The mapped sample rows and the mapped row count, in the run folder.
DATA = "recording.f64"
ROWS = "recording.rows"
#: What the disk keeps free: a recording streams only where twice its size (the journal,
#: then the time series written from it) leaves this much [bytes].
DISK_RESERVE = 2**30
#: madvise(2)'s "populate (prefault) page tables writable" (Linux 5.14).
MADV_POPULATE_WRITE = getattr(mmap, "MADV_POPULATE_WRITE", 23)
#: What ``run.json`` says while the run is not finished.
INCOMPLETE = ("the run did not finish: cosim ended before it wrote the final run.json "
              "(killed, crashed, out of memory, or stuck in a block's call); the samples "
              "recorded until then are kept")


class Journal:
    """Where one run's recording streams to: a staging folder and its provisional run.json.

    Parameters
    ----------
    folder : Path
        The run's staging folder (it exists).
    info : dict
        The content of ``run.json`` as far as it is known before the loop runs.
    """

    def __init__(self, folder: Path, info: dict):
        self.folder = Path(folder)
        self.info = info
        self.opened = False
        self._rows = None

    def open(self, rows: int, columns: list[str], every: int):
        """Map the recording (``rows`` x ``len(columns)`` float64) and its row counts.

        Returns
        -------
        (ndarray, ndarray, callable) or None
            The sample rows, the row counts (int64[2]: the recorder's, then a
            spare the compiled loop's metering store uses) and :meth:`prepare`; None
            when the disk has no room for them (the caller keeps the recording in
            memory).
        """
        size = rows * len(columns) * 8
        free = shutil.disk_usage(self.folder).free
        if 2 * size > free - DISK_RESERVE:
            notice(f"the recording ({size / 2**20:,.0f} MiB) does not stream to "
                   f"{self.folder}: with the time series written after it, it would leave "
                   f"less than {DISK_RESERVE / 2**30:g} GiB of the disk's "
                   f"{free / 2**30:,.1f} GiB free; it is held in memory, and a run that is "
                   "killed loses it")
            return None
        try:
            data = self._mapped(DATA, size, np.float64, (rows, len(columns)))
            progress = self._mapped(ROWS, 16, np.int64, (2,))
            self._rows = data.base if isinstance(data.base, np.memmap) else None
        except OSError as exc:
            self.remove()
            notice(f"the recording ({size / 2**20:,.0f} MiB) cannot stream to {self.folder} "
                   f"({exc.strerror}): it is held in memory, and a run that is killed "
                   "loses it")
            return None
        info = dict(self.info, status="incomplete", error=INCOMPLETE,
                    journal={"data": DATA, "rows": ROWS, "shape": [rows, len(columns)],
                             "columns": list(columns), "every": every})
        self.info = info
        self._write_info()
        self.opened = True
        return data, progress, self.prepare

    def _write_info(self) -> None:
        with atomic_path(self.folder / "run.json") as tmp:
            tmp.write_text(json.dumps(self.info, indent=2) + "\n")

    def note_events(self, events: list[dict]) -> None:
        """Put the timed events applied so far, with the work each did, into run.json:
        the audit of an unfinished run needs them as a finished run's does."""
        if self.opened:
            self.info = dict(self.info, events=jsonable(events))
            self._write_info()

    def prepare(self, begin: int, end: int) -> None:
        """Map rows ``begin`` to ``end`` before the loop writes them.

        A first write to a page of a file mapping faults; one ``madvise
        (MADV_POPULATE_WRITE)`` over the rows a loop chunk records does the same
        work in one call (measured: 0.05 s for 192 MB against 0.2 s of faults in the
        loop). Kernels without it (before Linux 5.14) fault as usual.
        """
        mapping = self._rows
        if mapping is None or end <= begin:
            return
        row = mapping.strides[0]
        first = begin * row // mmap.PAGESIZE * mmap.PAGESIZE
        last = min(end * row, mapping.nbytes)
        try:
            mapping._mmap.madvise(MADV_POPULATE_WRITE, mapping.offset + first, last - first)
        except (OSError, ValueError):
            self._rows = None

    def _mapped(self, name: str, size: int, dtype, shape) -> np.ndarray:
        """A zero-filled file of ``size`` bytes, its blocks reserved, mapped read-write."""
        path = self.folder / name
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            if size:
                os.posix_fallocate(fd, 0, size)
        finally:
            os.close(fd)
        if not size:
            return np.zeros(shape, dtype)
        return np.memmap(path, dtype=dtype, mode="r+", shape=shape).view(np.ndarray)

    def remove(self) -> None:
        """Delete the journal's files."""
        remove(self.folder)


def note_stop(folder: Path, error: str, where: tuple | None = None) -> None:
    """Say in the provisional run.json of ``folder`` why and where the run ended
    (``where``: block, time [s], step), when the run cannot say it itself (stuck)."""
    path = Path(folder) / "run.json"
    info = json.loads(path.read_text())
    info["error"] = error
    if where is not None:
        info["error_at"] = {"block": where[0], "time_s": where[1], "step": where[2]}
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(info, indent=2) + "\n")


def remove(folder: Path) -> None:
    """Delete the journal files in ``folder``: its run has written its series."""
    for name in (DATA, ROWS):
        try:
            (Path(folder) / name).unlink()
        except FileNotFoundError:
            pass


def read_journal(directory: Path, info: dict):
    """The time series a journal holds: ``time`` [s] and the complete rows, as a frame.

    ``info`` is the folder's ``run.json``; times are computed as the loop computes
    them (start + n h), so they are bit-identical to a finished run's.

    Raises
    ------
    OSError, ValueError
        If a journal file is missing or shorter than ``run.json`` says.
    """
    import pandas as pd
    entry = info["journal"]
    rows, width = (int(v) for v in entry["shape"])
    with open(Path(directory) / entry["rows"], "rb") as f:
        done = int(np.frombuffer(f.read(8), dtype=np.int64)[0])
    if not 0 <= done <= rows:
        raise ValueError(f"{entry['rows']} says {done} rows of {rows}")
    path = Path(directory) / entry["data"]
    if path.stat().st_size < rows * width * 8:
        raise ValueError(f"{path.name} is shorter than its {rows} x {width} samples")
    data = np.memmap(path, dtype=np.float64, mode="r", shape=(rows, width))[:done]
    frame = pd.DataFrame(np.array(data), columns=entry["columns"], copy=False)
    steps = np.arange(done, dtype=np.int64) * int(entry["every"])
    frame.insert(0, "time", info["time"]["start"] + steps * info["time"]["step"])
    return frame
