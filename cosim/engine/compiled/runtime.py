"""Small compiled helpers the generated loops call."""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from ctypes import CFUNCTYPE, c_int, c_size_t

from numba import njit

CLOCK_MONOTONIC = time.CLOCK_MONOTONIC

_libc = ctypes.CDLL(ctypes.util.find_library("c"))
#: int clock_gettime(clockid_t, struct timespec *), the timespec as two int64.
CLOCK_GETTIME = CFUNCTYPE(c_int, c_int, c_size_t)(
    ctypes.cast(_libc.clock_gettime, ctypes.c_void_p).value)


@njit(cache=True)
def now(clock, ts) -> float:
    """Monotonic time [ns], read through ``clock`` (CLOCK_GETTIME) into scratch ``ts``."""
    clock(CLOCK_MONOTONIC, ts.ctypes.data)
    return ts[0] * 1e9 + ts[1]
