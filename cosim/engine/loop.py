"""The fixed-step loop (Python version).

Per base step n, at time t_n:

1. timed events due at n are applied;
2. output pass, in evaluation order: every block due at n computes its
   outputs at t_n, gathering first the inputs they depend on directly (a block
   due every k steps holds its outputs in between: zero-order hold); then every
   block that will not gather again before its update samples its inputs, now
   that all outputs of t_n are known;
3. observers take the outputs at t_n (recording, power metering);
4. update pass: every due block advances its state from t_n to t_{n+k}.
   Jacobi: with the inputs of step 2. Gauss-Seidel: each continuous-time block
   gathers its inputs again first, so it sees the new outputs of the blocks
   updated before it (a discrete-time block keeps its samples of t_n), and a
   block stepping at the base rate publishes its new outputs at once;
5. observers take the inputs the blocks applied over the step.

After the last update, steps 1-3 and 5 run once more at the stop time. The loop
does only array work and calls into blocks; faults stop it cleanly with the
recording up to the last complete sample.
"""

from __future__ import annotations

import sys
import time as _time

import numpy as np

from cosim.engine.observers import Recorder, make_observers
from cosim.engine.passes import plan_passes
from cosim.engine.plan import Plan
from cosim.errors import SimulationError
from cosim.result import Result

#: Recorded rows between two checks for NaN/Inf (and meterings, progress updates). The
#: compiled loop returns to Python at each check, so this also sets its chunk length.
CHECK_EVERY = 8192


def _apply_event(plan: Plan, event) -> None:
    slot = plan.slots[event.slot]
    if event.parameter is not None:
        slot.block.set_parameter(event.parameter, event.value, slot.p)
    else:
        plan.s[event.input_index] = event.value


def run_plan(plan: Plan, progress: bool = False) -> Result:
    """Run a plan from start to stop.

    Parameters
    ----------
    plan : Plan
    progress : bool
        Show a progress bar on a terminal (simulated time and real-time factor).

    Returns
    -------
    Result
        With ``status`` ``"ok"``, ``"failed"`` (``error`` says where and when)
        or ``"interrupted"`` (Ctrl-C); the recording up to the last complete
        sample is kept in every case.
    """
    s = plan.s
    times = plan.times.tolist()  # Python floats: cheaper than numpy scalars in the loop
    steps = [b - a for a, b in zip(times, times[1:])]
    n_steps = plan.n_steps
    recorder, store, meter = make_observers(plan)
    observers = [recorder] if store is recorder else [recorder, store]
    see_outputs = [o.sample_outputs for o in observers]
    see_inputs = [o.sample_inputs for o in observers]
    passes = plan_passes(plan)
    slots = plan.slots
    first_pass = [(slots[i], ratio, g, c) for i, ratio, g, c in passes.first]
    output_pass = [(slots[i], ratio, g, c) for i, ratio, g, c in passes.output]
    sampling_pass = [(slots[i], ratio) for i, ratio in passes.sampling]
    update_pass = [(slots[i], ratio, g, r) for i, ratio, g, r in passes.update]
    events = list(plan.events)
    next_event = events[0].step if events else -1
    status, error = "ok", None
    current = None
    n = at = 0  # at: the step whose time the running call computes
    checked = 0
    wall0 = _time.perf_counter()
    bar = ProgressBar(plan, wall0) if progress else None
    try:
        for current in plan.slots:  # FMUs leave initialization mode here
            current.block.initialize(plan.start, plan.stop, current.u, current.x, current.p)
        entries = first_pass
        while True:
            t = times[n]
            at = n
            while n == next_event:
                event = events.pop(0)
                current = plan.slots[event.slot]
                _apply_event(plan, event)
                # The change shows from t_n on, also where the output pass would skip it.
                current.output(t, current.u, current.x, current.p, current.y)
                next_event = events[0].step if events else -1
            for sl, ratio, gathers, computes in entries:
                if ratio != 1 and n % ratio:
                    continue
                current = sl
                if gathers:
                    sl.gather(s)
                if computes or n == 0:
                    sl.output(t, sl.u, sl.x, sl.p, sl.y)
            entries = output_pass
            for sl, ratio in sampling_pass:
                if ratio == 1 or n % ratio == 0:
                    sl.gather(s)
            current = None
            for observe in see_outputs:
                observe(n, s)
            if n == n_steps:
                for observe in see_inputs:
                    observe(n, s)
                break
            for sl, ratio, gathers, refresh in update_pass:
                if ratio == 1:
                    h = steps[n]
                elif n % ratio:
                    continue
                else:
                    h = times[min(n + ratio, n_steps)] - t
                current = sl
                if gathers:
                    sl.gather(s)
                sl.update(t, h, sl.u, sl.x, sl.p)
                if refresh:
                    at = n + 1
                    sl.output(times[at], sl.u, sl.x, sl.p, sl.y)
                    at = n
            current = None
            for observe in see_inputs:
                observe(n, s)
            if recorder.rows - checked >= CHECK_EVERY:
                _check_finite(plan, recorder, checked)
                checked = recorder.rows
                meter.consume(store.rows)
                if bar is not None:
                    bar.show(times[n])
            n += 1
        _check_finite(plan, recorder, checked)
    except KeyboardInterrupt:
        status = "interrupted"
        error = SimulationError("interrupted by the user (Ctrl-C)",
                                current.block.name if current else None, float(times[at]), at)
    except _NonFinite as bad:
        status, error = "failed", bad.error
        recorder.truncate(bad.row)
        store.truncate(bad.step_row if store is not recorder else bad.row)
    except Exception as exc:  # a block or an FMU failed: stop cleanly, say where
        status = "failed"
        error = SimulationError(f"{type(exc).__name__}: {exc}",
                                current.block.name if current else None, float(times[at]), at)
        error.__cause__ = exc
    meter.consume(store.rows)
    if bar is not None:
        bar.close(times[n])
    wall = _time.perf_counter() - wall0
    return Result(plan, recorder, meter, status, error, wall, n)


class ProgressBar:
    """A tqdm bar over simulated time with the real-time factor, on terminals only."""

    def __init__(self, plan: Plan, wall0: float):
        self.bar = None
        if not sys.stderr.isatty():
            return
        from tqdm import tqdm
        self.start, self.wall0 = plan.start, wall0
        self.bar = tqdm(total=plan.stop - plan.start, unit="s", unit_scale=False,
                        bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s sim {postfix}",
                        leave=False, file=sys.stderr, mininterval=0.25)

    def show(self, t: float) -> None:
        if self.bar is None:
            return
        wall = _time.perf_counter() - self.wall0
        self.bar.n = t - self.start
        self.bar.set_postfix_str(f"{(t - self.start) / max(wall, 1e-9):.1f}x real time",
                                 refresh=False)
        self.bar.refresh()

    def close(self, t: float) -> None:
        if self.bar is not None:
            self.show(t)
            self.bar.close()


class _NonFiniteError(SimulationError):
    """A NaN or Inf appeared on a signal."""


class _NonFinite(Exception):
    def __init__(self, error: SimulationError, row: int, step: int):
        self.error = error
        self.row = row        # first recorded row to drop
        self.step_row = step  # first base step to drop


def _check_finite(plan: Plan, recorder: Recorder, begin: int) -> None:
    """Raise _NonFinite naming the first output that went NaN/Inf.

    Inputs are copies of outputs (or checked constants), so the origin of a
    non-finite value is always an output; the recording keeps only rows that
    are finite throughout.
    """
    bad = recorder.first_non_finite(begin)
    if bad is None:
        return
    first_row = bad[0]
    outputs = recorder.index < plan.layout.n_outputs
    data = recorder.data[first_row:recorder.rows]
    rows, cols = np.nonzero(~np.isfinite(data) & outputs)
    if rows.size:
        row, col = first_row + int(rows[0]), int(cols[0])
    else:  # only a recorded input shows it: name the input
        row, col = bad
    step = int(recorder.steps[row])
    name = plan.record_columns[col]
    value = recorder.data[row, col]
    error = _NonFiniteError(f"signal {name} became {value} (not finite)",
                            name.split(".")[0], float(plan.times[step]), step)
    raise _NonFinite(error, first_row, int(recorder.steps[first_row]))
