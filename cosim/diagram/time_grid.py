"""The time grid of a run, t_n = start + n * step: what float64 and memory allow.

One check serves the YAML (``time:``) and the stop time a caller overrides
(``cosim run --stop-time``), so that both refuse the same grids.
"""

from __future__ import annotations

import math

import numpy as np

#: The most base steps one run may take.
MAX_STEPS = 1e9

#: Largest spread of the intervals t_n+1 - t_n, as a fraction of the step, for which the
#: times t_n = start + n * step count as evenly spaced.
MAX_RELATIVE_SPACING = 1e-6


def grid_problem(start: float, stop: float, step: float) -> tuple[str, str | None] | None:
    """``(message, suggestion)`` saying why the grid cannot be run, or None.

    Parameters
    ----------
    start, stop, step : float
        The run's start and stop times and base step [s].
    """
    for name, value in (("start", start), ("stop", stop), ("step", step)):
        if not math.isfinite(value):
            return f"time.{name} is {value}; it must be a finite number", None
    if step <= 0:
        return f"time.step is {step}; it must be > 0", None
    if stop <= start:
        return (f"stop time {stop} is not after start time {start}",
                "time.stop must be greater than time.start")
    if stop - start < step * (1.0 - 1e-9):
        return (f"time.step {step} s is longer than the run, {stop - start:g} s from "
                f"{start:g} to {stop:g} s", "make time.step at most time.stop - time.start")
    if (stop - start) / step > MAX_STEPS:
        return (f"{(stop - start) / step:.3g} base steps of {step} s: more than "
                f"{MAX_STEPS:.0e}", "shorten the run or lengthen time.step")
    far = max(abs(start), abs(stop))
    if _uneven(start, stop, step) > MAX_RELATIVE_SPACING:
        spacing = float(np.spacing(far))
        return (f"float64 cannot resolve a step of {step} s at t = {far:g} s: consecutive "
                f"doubles there are {spacing:g} s apart, so the times would not be evenly "
                "spaced (or would repeat)",
                "move the time origin (a smaller time.start) or lengthen time.step")
    return None


def _uneven(start: float, stop: float, step: float, probe: int = 64) -> float:
    """The spread of the intervals t_n+1 - t_n, over the step, where it is largest.

    Rounding grows with |t|, so the first and last ``probe`` intervals of the
    grid (as the plan computes its times) bound it; a step that is a power of
    two can be exact even far from 0.
    """
    n = int(round((stop - start) / step))
    index = np.unique(np.concatenate([np.arange(min(probe, n) + 1),
                                      np.arange(max(n - probe, 0), n + 1)]))
    times = start + index * step
    intervals = np.diff(times)[np.diff(index) == 1]
    return float(np.ptp(intervals) / step) if np.all(intervals > 0) else math.inf
