"""What cosim is doing while a user waits: one logger, ``cosim``.

A first run can spend tens of seconds building FMUs with gcc and compiling the
loop with numba. The library says so on the ``cosim`` logger at INFO level; the
``cosim`` command shows these lines on stderr (not with ``--quiet``), and a
Python user sees them with ``logging.basicConfig(level=logging.INFO)``.
"""

from __future__ import annotations

import logging
import threading
from contextlib import contextmanager

LOGGER = logging.getLogger("cosim")


def notice(message: str) -> None:
    """Say what is happening (INFO on the ``cosim`` logger)."""
    LOGGER.info(message)


@contextmanager
def if_slow(message: str, after_s: float = 1.0):
    """Say ``message`` if the block inside takes longer than ``after_s`` seconds (a
    compile that the cache usually spares: silent when it is fast)."""
    timer = threading.Timer(after_s, notice, (message,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def show_on_stderr() -> None:
    """Print the ``cosim`` logger's notices on stderr, one plain line each."""
    if any(getattr(h, "_cosim_notices", False) for h in LOGGER.handlers):
        return
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler._cosim_notices = True
    LOGGER.addHandler(handler)
    LOGGER.setLevel(logging.INFO)
