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

import time as _time

from cosim.engine.observers import make_observers
from cosim.engine.passes import plan_passes
from cosim.engine.plan import Plan
from cosim.engine.runtime import (
    CHECK_EVERY, ProgressBar, apply_events, check_finite, drop_non_finite, stopped_by,
)
from cosim.errors import NonFiniteFound
from cosim.result import Recording


class PythonLoop:
    """The Python implementation of the loop interface (:class:`cosim.engine.runtime.Loop`).

    Parameters
    ----------
    note : str
        Why this loop runs rather than the compiled one.
    """

    name = "python"
    compile_time = 0.0

    def __init__(self, note: str = ""):
        self.note = note

    def run(self, plan: Plan, progress: bool = False) -> Recording:
        return run_plan(plan, progress)

def run_plan(plan: Plan, progress: bool = False) -> Recording:
    """Run a plan from start to stop.

    Parameters
    ----------
    plan : Plan
    progress : bool
        Show a progress bar on a terminal (simulated time and real-time factor).

    Returns
    -------
    Recording
        With ``status`` ``"ok"``, ``"failed"`` (``error`` says where and when)
        or ``"interrupted"`` (Ctrl-C); the recording up to the last complete
        sample is kept in every case.
    """
    s = plan.s
    start, step = plan.start, plan.base_step   # t_n = start + n step (Plan.time_at)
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
    event_work = []
    next_event = events[0].step if events else -1
    status, error = "ok", None
    current = None
    n = at = 0  # at: the step whose time the running call computes
    checked = 0
    wall0 = _time.perf_counter()
    bar = ProgressBar(plan, wall0) if progress else None
    recorder.expect(CHECK_EVERY + 1)
    try:
        for current in plan.slots:  # FMUs leave initialization mode here
            current.block.initialize(plan.start, plan.stop, current.u, current.x, current.p)
        entries = first_pass
        while True:
            t = start + n * step
            at = n
            if n == next_event:
                due = []
                while events and events[0].step == n:
                    due.append(events.pop(0))
                current = plan.slots[due[0].slot]
                # The change shows from t_n on, also where the output pass would skip it.
                event_work += apply_events(plan, due, n, t, passes)
                if plan.journal is not None:
                    plan.journal.note_events(event_work)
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
                    h = (start + (n + 1) * step) - t
                elif n % ratio:
                    continue
                else:
                    h = (start + min(n + ratio, n_steps) * step) - t
                current = sl
                if gathers:
                    sl.gather(s)
                sl.update(t, h, sl.u, sl.x, sl.p)
                if refresh:
                    at = n + 1
                    sl.output(start + at * step, sl.u, sl.x, sl.p, sl.y)
                    at = n
            current = None
            for observe in see_inputs:
                observe(n, s)
            if recorder.rows - checked >= CHECK_EVERY:
                check_finite(plan, recorder, checked)
                checked = recorder.rows
                recorder.expect(checked + CHECK_EVERY + 1)
                meter.consume(store.rows)
                if bar is not None:
                    bar.show(t)
            n += 1
        check_finite(plan, recorder, checked)
    except NonFiniteFound as bad:
        status, error = "failed", bad.error
        drop_non_finite(bad, recorder, store)
    except (KeyboardInterrupt, Exception) as exc:  # stop cleanly, say where and when
        status, error = stopped_by(exc, current.block.name if current else None,
                                   plan.time_at(at), at)
    meter.consume(store.rows)
    if bar is not None:
        bar.close(plan.time_at(n))
    wall = _time.perf_counter() - wall0
    return Recording(plan, recorder, meter, status, error, wall, n, event_work)
