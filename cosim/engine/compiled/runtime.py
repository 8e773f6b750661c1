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


@njit(cache=True, inline="always")
def take(s, runs, row) -> bool:
    """One phase of a recorded sample: each run (s start, column start, length)
    copies consecutive elements of ``s`` into ``row``. Returns whether a copied
    value is NaN or infinite."""
    bad = False
    for r in range(runs.shape[0]):
        a, c = runs[r, 0], runs[r, 1]
        for q in range(runs[r, 2]):
            v = s[a + q]
            row[c + q] = v
            bad |= (v - v) != 0.0  # NaN for NaN and +-inf only
    return bad


@njit(cache=True, inline="always")
def gather(s, src, dst, begin, end) -> None:
    """``s[dst] = s[src]`` over connections ``begin`` to ``end`` (unit gains)."""
    for q in range(begin, end):
        s[dst[q]] = s[src[q]]


@njit(cache=True, inline="always")
def gather_scaled(s, src, dst, gain, begin, end) -> None:
    """``s[dst] = s[src] * gain`` over connections ``begin`` to ``end``."""
    for q in range(begin, end):
        s[dst[q]] = s[src[q]] * gain[q]
