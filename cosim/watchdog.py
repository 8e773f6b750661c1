"""A run that does not stop when asked is stopped: ``--timeout`` and a watchdog.

Python runs its signal handlers in the main thread between bytecodes, so a loop
stuck inside a foreign call (an FMU's ``fmi2DoStep`` that never returns) is deaf to
Ctrl-C, SIGTERM and SIGHUP. :func:`watched` wraps the loop:

* after ``timeout_s`` of wall time it raises :class:`~cosim.errors.Terminated`
  (``stopped by --timeout ...``) in the main thread, through SIGALRM, so that the
  loop stops as on Ctrl-C and what was recorded is written;
* a watchdog thread learns of every stop signal the moment it arrives (the C-level
  handler writes it to a wakeup pipe, whatever the main thread is doing); if the
  loop has neither stopped nor moved on to another step or block (``locate``) for
  ``grace_s`` seconds (a compiled chunk of slow steps is not stuck), it calls
  ``abandon`` (which
  keeps what the run streamed so far as a run folder marked incomplete), says on
  stderr that the loop is stuck and where the samples are, and ends the process:
  exit 124 after a timeout, 128 + the signal otherwise.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager

from cosim.errors import Terminated

#: Seconds a loop has to act on a stop signal before the watchdog ends the process.
GRACE_S = 10.0
#: The signals that stop a run.
STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGALRM)


@contextmanager
def watched(timeout_s: float | None = None, grace_s: float = GRACE_S,
            abandon: Callable[[str, tuple | None], object] | None = None,
            locate: Callable[[], tuple | None] | None = None):
    """Run the block inside under a timeout and a watchdog (see the module).

    Parameters
    ----------
    timeout_s : float, optional
        Wall-clock limit [s]; None: none.
    grace_s : float
        How long the loop has to stop after a stop signal [s].
    abandon : callable, optional
        ``abandon(error, where)``, called by the watchdog before it ends the process
        (settle what is unfinished: ``error`` says what happened, ``where`` is what
        ``locate`` found); must not block; may return the folder it kept, which the
        message names.
    locate : callable, optional
        ``(block, time [s], step)`` of the stuck loop, or None
        (:func:`cosim.engine.runtime.where_running`).
    """
    if timeout_s is not None and not timeout_s > 0:
        raise ValueError(f"the timeout must be positive, got {timeout_s}")
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    previous_fd = signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)

    def timed_out(signum, frame):
        raise Terminated(f"stopped by --timeout after {timeout_s:g} s of wall time")

    previous_alarm = signal.signal(signal.SIGALRM, timed_out)
    done = threading.Event()
    thread = threading.Thread(target=_watch, name="cosim-watchdog", daemon=True,
                              args=(read_end, done, timeout_s, grace_s, abandon, locate))
    thread.start()
    try:
        yield
    finally:
        done.set()
        os.write(write_end, b"\0")          # wake the watchdog so that it sees done
        thread.join()
        signal.set_wakeup_fd(previous_fd)
        signal.signal(signal.SIGALRM, previous_alarm)
        os.close(read_end)
        os.close(write_end)


def _watch(read_end: int, done: threading.Event, timeout_s: float | None, grace_s: float,
           abandon: Callable[[str, tuple | None], object] | None,
           locate: Callable[[], tuple | None] | None) -> None:
    deadline = time.monotonic() + timeout_s if timeout_s is not None else None
    asked = None          # (signal, when) of the first stop signal, or of the last progress
    last = None           # where the loop was then (locate)
    while not done.is_set():
        now = time.monotonic()
        waits = [t - now for t in (deadline, asked and asked[1] + grace_s) if t is not None]
        ready, _, _ = select.select([read_end], [], [], max(0.0, min(waits)) if waits else None)
        if done.is_set():
            return
        if ready:
            for number in os.read(read_end, 64):
                if number in STOPS and asked is None:
                    asked = (signal.Signals(number), time.monotonic())
                    last = _located(locate)
        now = time.monotonic()
        if deadline is not None and now >= deadline:
            deadline = None
            os.kill(os.getpid(), signal.SIGALRM)      # the main thread's handler stops it
        if asked is not None and now >= asked[1] + grace_s and not done.is_set():
            here = _located(locate)
            if here is not None and here != last:   # the loop goes on: a long chunk
                last, asked = here, (asked[0], now)
                continue
            _give_up(asked[0], grace_s, timeout_s, abandon, locate)


def _located(locate: Callable[[], tuple | None] | None) -> tuple | None:
    try:
        return locate() if locate is not None else None
    except Exception:  # noqa: BLE001 - no place: judged as no progress
        return None


def _give_up(stop: signal.Signals, grace_s: float, timeout_s: float | None,
             abandon: Callable[[str, tuple | None], object] | None,
             locate: Callable[[], tuple | None] | None) -> None:
    what = f"--timeout {timeout_s:g} s" if stop == signal.SIGALRM else stop.name
    where = _located(locate)
    who = (f"block '{where[0]}' is stuck at t = {where[1]:g} s (step {where[2]})"
           if where and where[0] else "a block is stuck")
    error = (f"the loop did not stop within {grace_s:g} s of {what}: {who} in a call "
             "that never returns (an FMU's step?)")
    kept = None
    try:
        if abandon is not None:
            kept = abandon(error, where)
    finally:
        sys.stderr.write(
            f"error: {error}; ending the process"
            + (f"; what was recorded until then is in {kept}/ (`cosim audit {kept}`)"
               if kept else " without the recording")
            + " (run it again with --engine python and a shorter --stop-time to see "
            "where)\n")
        sys.stderr.flush()
        os._exit(124 if stop == signal.SIGALRM else 128 + int(stop))
