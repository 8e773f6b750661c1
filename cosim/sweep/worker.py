"""The worker side of a sweep: run one point from a self-contained task, return its row.

A :class:`Task` holds the resolved document of one point; the files it names
(``.fmu`` archives, file parameters) arrive as bytes, keyed by their sha256.
:func:`run_point` writes each file once per worker process into a private
temporary directory (``<tmp>/cosim-sweep-*/<sha256>/<name>``; a later task
naming the same content reuses it), points the document at it, rebuilds the
:class:`~cosim.diagram.model.Diagram`, runs it and returns the row: status,
wall time and the audit's headline figures. It never raises: an FMU error, a
NaN, a timeout or any Python exception becomes the row's ``status``.

**Plans kept.** Each worker thread keeps the plan of the point it ran last
(:data:`_KEPT`); a point of the same structure renews it
(:meth:`cosim.pipeline.Prepared.renew`: FMU instances reset, not loaded again,
the compiled loop kept) and gives the bits a new plan gives. A run that did not
end ok drops its plan, and ``Task.reuse`` False plans every point anew.

**Timeout and Ctrl-C.** Dask runs a task in a worker *thread*, where
``SIGALRM`` cannot reach, and the loop cannot be edited to poll a deadline.
Each run is therefore guarded by a watcher thread that raises an exception in
the simulating thread with ``PyThreadState_SetAsyncExc``: :class:`RunTimeout`
once ``timeout_s`` has passed, or :class:`RunAborted` when the client, after
Ctrl-C, calls :func:`abort_running` on every worker. Both are
``BaseException`` subclasses, so no ``except Exception`` in the loop or in a
block swallows them. The exception arrives at the next Python bytecode the
simulating thread runs. The Python loop calls into blocks and FMUs from Python,
once per block and step, so it stops within one block or FMU call. The compiled
loop returns to Python only between chunks: at each timed event, every
:data:`~cosim.engine.runtime.CHECK_EVERY` (8192) recorded rows and every
:data:`~cosim.engine.runtime.CHUNK_STEPS` base steps, so it stops at the end of
the chunk it is in (typically milliseconds; longer with slow FMUs). The plan is
then closed (FMU instances freed) and the worker takes the next point. The
exception is re-sent every :data:`RESEND_S` seconds until seen (a bare
``except:`` somewhere could swallow one) and withdrawn when the run ends in
time. A single FMU call that never returns (an FMU stuck in C) cannot be
interrupted this way: once the run has made no progress (no other step or
block, :func:`cosim.engine.runtime.where_running`) for :data:`STUCK_S` seconds
after the timeout or the abort, the watcher ends the worker process, if it is a
worker of one thread (whose process runs nothing else): exit
:data:`STUCK_EXIT`, after telling the scheduler which task it was. Its nanny
starts a new one, and the point's row says ``timeout`` (a point is tried on a
second worker after a death, as after any other).
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from cosim.engine.runtime import where_running
from cosim.errors import RunAborted, RunTimeout
from cosim.pipeline import Prepared, Simulation
from cosim.scratch import folder
from cosim.sweep.headline import headline

#: Seconds between two attempts to interrupt a run past its deadline.
RESEND_S = 1.0
#: Seconds a run may go on after it was asked to stop (its timeout, Ctrl-C of the client),
#: the interruption sent and not seen, before its worker process is ended: a block stuck
#: in a call that never returns (an FMU in C).
STUCK_S = 10.0
#: The exit status of a worker process ended so (that of ``cosim run --timeout``).
STUCK_EXIT = 124
#: The Dask event topic that names the task of a worker process ended so.
STUCK_TOPIC = "cosim-stuck"


class _Dropped(Exception):
    """A run that did not end with status ok: its plan is not kept."""


@dataclass
class Task:
    """Everything a worker needs to run one point, with no file system shared.

    Attributes
    ----------
    index : int
        The point's index.
    doc : LocatedDoc
        The resolved document (includes, uses, overrides applied; no ``sweep:``).
    source : str or None
        The experiment file on the client (for the record only).
    overrides : dict
        The overrides of the point (fixed ones and the swept values).
    files : list of (yaml path, sha256, file name)
        Where in ``doc`` to write the path of each shipped file.
    timeout_s : float or None
        Wall-clock limit of the run.
    keep_series : bool
        Return the recorded time series too.
    sweep : str or None
        Identifier of the sweep (set by the client), for :func:`abort_running`.
    reuse : bool
        Run the point on the plan of the worker's previous point when it has the same
        structure (:meth:`cosim.pipeline.Prepared.renew`), instead of planning anew.
    """

    index: int
    doc: object
    source: str | None
    overrides: dict
    files: list = field(default_factory=list)
    timeout_s: float | None = None
    keep_series: bool = False
    sweep: str | None = None
    reuse: bool = True


def dask_setup(worker) -> None:
    """Dask preload hook of the embedded cluster's workers: leave Ctrl-C to the client.

    A terminal's Ctrl-C reaches every process of its process group, the worker
    processes of the embedded LocalCluster too; ignoring it there lets the
    client stop the runs (:func:`abort_running`) and close the cluster itself,
    so the rows finished are kept and no worker prints a traceback.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


# ============================================================================ files

_DIR: Path | None = None
_WRITTEN: dict[str, Path] = {}
_LOCK = threading.Lock()


def _worker_dir() -> Path:
    global _DIR
    if _DIR is None or not _DIR.is_dir():
        _DIR = folder("sweep")
    return _DIR


def materialize(sha: str, name: str, data: bytes) -> Path:
    """The path of a file with content ``data`` in this process's directory, written once."""
    with _LOCK:
        path = _WRITTEN.get(sha)
        if path is not None and path.is_file():
            return path
        target = _worker_dir() / sha / name
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{name}.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, target)
        _WRITTEN[sha] = target
        return target


def _set(data, path: tuple, value) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


# ============================================================================ guard

class _Guard:
    """Interrupts the thread that made it: at its deadline, or when aborted.

    A watcher thread raises the chosen exception (RunTimeout, RunAborted) in
    the guarded thread with ``PyThreadState_SetAsyncExc``, again every
    RESEND_S seconds until :meth:`stop`, which withdraws one not yet seen. All
    of it under one lock, so nothing is sent once the guard is stopped.
    """

    def __init__(self, seconds: float | None, sweep: str | None = None):
        self.thread = threading.get_ident()
        self.task = _current_task()
        self.sweep = sweep
        self.cond = threading.Condition()
        self.done = False
        self.reason = None
        self.since = None     # when the reason was chosen, or the run last moved on [s]
        self.where = None     # where the run was then (where_running)
        self.told = False     # said that it is stuck, in a process that cannot end
        self.sent = False
        self.deadline = None if seconds is None else time.monotonic() + float(seconds)
        threading.Thread(target=self._watch, daemon=True, name="cosim-sweep-guard").start()

    def _send(self, exc) -> None:
        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(self.thread), ctypes.py_object(exc) if exc is not None else None)

    def _watch(self) -> None:
        with self.cond:
            while not self.done:
                if self.reason is None:
                    left = None if self.deadline is None else self.deadline - time.monotonic()
                    if left is not None and left <= 0:
                        self.reason, self.since = RunTimeout, time.monotonic()
                        self.where = where_running(self.thread)
                    else:
                        self.cond.wait(left)
                else:
                    if self.sent and not self.told and \
                            time.monotonic() >= self.since + STUCK_S:
                        here = where_running(self.thread)
                        if here is not None and here != self.where:  # slow, not stuck
                            self.where, self.since = here, time.monotonic()
                        else:     # returns only where the process must not be ended
                            _end_stuck_process(self.task)
                            self.told = True
                    self._send(self.reason)
                    self.sent = True
                    self.cond.wait(RESEND_S)

    def abort(self) -> None:
        """Interrupt the run now (RunAborted) unless it is over."""
        with self.cond:
            if self.reason is None and not self.done:
                self.reason, self.since = RunAborted, time.monotonic()
                self.where = where_running(self.thread)
            self.cond.notify_all()

    def stop(self) -> None:
        """No interruption from now on; a pending one is withdrawn."""
        with self.cond:
            self.done = True
            if self.sent:
                self._send(None)
            self.cond.notify_all()
        _ACTIVE.pop(self.thread, None)


def _current_task() -> tuple | None:
    """``(worker, key)`` of the Dask task this thread runs, or None outside a worker
    (a Dask worker is known only in its task's thread)."""
    try:
        from distributed import get_worker
        worker = get_worker()
        return worker, worker.get_current_task()
    except (ImportError, ValueError):
        return None


def _end_stuck_process(task: tuple | None) -> None:
    """End this worker process: its run is stuck in a call no exception reaches.

    The scheduler learns which task it was (a :data:`STUCK_TOPIC` event, sent before
    the end), the embedded cluster's nanny starts a new worker process, and the
    client makes the point's row say ``timeout`` (:func:`cosim.sweep.run.run_tasks`).
    """
    key = task[1] if task else "this point"
    alone = task is not None and getattr(task[0], "nthreads", 1) == 1
    said = (f"cosim sweep worker {os.getpid()}: the run of {key} is stuck in a call that "
            f"never returns, {STUCK_S:g} s after it was asked to stop; "
            + ("ending this worker process\n" if alone else
               "this process runs other work too, so it is not ended: restart it\n"))
    os.write(2, said.encode())
    if not alone:      # outside Dask, or a worker of several threads: theirs would die too
        return
    task[0].log_event(STUCK_TOPIC, key)
    time.sleep(1.0)                  # the event goes out with the worker's next batch
    os._exit(STUCK_EXIT)


#: thread ident -> the guard of the run in that thread (stopped when run_point returns).
_ACTIVE: dict[int, _Guard] = {}

#: Sweeps interrupted by their client (see abort_running).
_ABORTED: set = set()


def _stop_guard() -> None:
    """Stop the guard of this thread, if one is still running."""
    while True:
        try:
            guard = _ACTIVE.get(threading.get_ident())
            if guard is not None:
                guard.stop()
            return
        except (RunTimeout, RunAborted):
            continue


def abort_running(sweep: str) -> int:
    """Interrupt every run of sweep ``sweep`` in this process; how many there were.

    The client calls it on every worker (``client.run``) after Ctrl-C, so that
    the runs being computed stop (see the module's description for how soon)
    and the workers are free.
    """
    _ABORTED.add(sweep)     # a task of it starting from now on stops at once
    guards = [g for g in list(_ACTIVE.values()) if g.sweep == sweep]
    for guard in guards:
        guard.abort()
    return len(guards)


def call_guarded(fn, seconds: float | None = None, sweep: str | None = None):
    """``(reason, value)``: run ``fn()`` in this thread under a :class:`_Guard`.

    ``reason`` is None when ``fn`` returned (``value`` is what it returned),
    else the exception class that stopped it (RunTimeout after ``seconds``,
    RunAborted after :func:`abort_running`) and ``value`` is None.
    """
    guard = _ACTIVE[threading.get_ident()] = _Guard(seconds, sweep)
    if sweep is not None and sweep in _ABORTED:
        guard.abort()
    reason, value, started = None, None, False
    while True:
        try:
            if not started:
                started = True
                value = fn()
            guard.stop()
            return reason, value
        except (RunTimeout, RunAborted) as exc:
            reason, value = type(exc), None


# ============================================================================ one point

def run_point(task: Task, blobs: dict) -> dict:
    """Run one point; never raises.

    Parameters
    ----------
    task : Task
    blobs : dict
        sha256 -> bytes of every file the task names.

    Returns
    -------
    dict
        ``index``, ``status`` ("ok" or the failure text), ``wall_time_s`` (the
        worker's time for the point: plan, run, audit), the headline figures
        (see :func:`cosim.sweep.headline.headline`), and ``series`` (a
        DataFrame, or None).
    """
    t0 = time.perf_counter()
    out: dict = {"index": task.index, "status": "ok", "series": None}
    try:
        try:
            out.update(_run(task, blobs, out))
        except RunTimeout:
            out["status"] = f"timeout: no result within {task.timeout_s:g} s wall"
        except RunAborted:
            out["status"] = "interrupted"
        except Exception as exc:  # noqa: BLE001 - a failure is a row, never a crashed sweep
            out["status"] = f"{type(exc).__name__}: {exc}"
    except BaseException as exc:  # noqa: BLE001 - a late interruption, a SystemExit
        out["status"] = f"{type(exc).__name__}: {exc}"
    _stop_guard()
    out["wall_time_s"] = time.perf_counter() - t0
    return out


#: thread ident -> the plan of the last point that thread ran, kept for the next one.
_KEPT: dict[int, Prepared] = {}


def _ready_for(simulation: Simulation) -> tuple[Prepared, bool]:
    """``(prepared, renewed)``: a plan of ``simulation`` ready to run, this thread's
    last one renewed when the point has its structure (FMU instances reset, not
    loaded again; ``renewed`` True), else a new one."""
    thread = threading.get_ident()
    kept = _KEPT.pop(thread, None)
    if kept is not None:
        try:
            if kept.renew(simulation):
                _KEPT[thread] = kept
                return kept, True
        except BaseException:
            kept.close()
            raise
        kept.close()
    ready = simulation.prepare()   # compiling is not the run's time
    _KEPT[thread] = ready
    return ready, False


def forget_kept() -> None:
    """Close the plan this thread kept (its FMU instances are freed)."""
    kept = _KEPT.pop(threading.get_ident(), None)
    if kept is not None:
        kept.close()


def _run(task: Task, blobs: dict, out: dict) -> dict:
    doc = task.doc
    for where, sha, name in task.files:
        _set(doc.data, tuple(where), str(materialize(sha, name, blobs[sha])))
    simulation = Simulation(doc, Path(task.source) if task.source else None,
                            dict(task.overrides))
    if not task.reuse:
        forget_kept()
    ready, renewed = _ready_for(simulation)
    out["plan"] = "renewed" if renewed else "new"
    try:
        reason, result = call_guarded(ready.run, task.timeout_s, task.sweep)
        if reason is not None or result.status != "ok":
            raise _Dropped
    except BaseException as exc:
        # A run that did not end well may leave an FMU in any state: plan anew.
        forget_kept()
        if not isinstance(exc, _Dropped):
            raise
    if not task.reuse:
        forget_kept()
    if reason is not None:
        raise reason
    figures: dict = {}
    if result.status != "ok":
        figures["status"] = f"{result.status}: {result.error}" if result.error else result.status
    else:
        figures.update(headline(result))
    if task.keep_series:
        figures["series"] = result.df
    return figures
