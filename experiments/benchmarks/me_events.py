"""Benchmark: model exchange with state events, cosim's integrator against closed forms and fmpy.

The bouncing ball of fmus/bouncing_ball (FMI 2.0 model exchange, one event
indicator z = h, a bounce v := -e v at every zero of h, resting once the
rebound is slower than v_min) is run for 3 s with a 0.01 s communication step
by cosim's model-exchange integrator (cosim/fmu/me_integrator.py: RK4 over
``substeps`` substeps, or the adaptive ``solver: rk45``; crossings located
inside the step) and by fmpy.simulate_fmu with CVode, in this process. It
prints

1. the machine;
2. without drag, the error against the closed form (first impact at
   t1 = sqrt(2 h0 / g), then flights of 2 e^k w1 / g, w1 = sqrt(2 g h0), a
   parabola between bounces, rest once e^k w1 < v_min): max |h - exact| over
   the communication points, max |bounce time - exact|, steps and events;
   RK4 integrates a parabola exactly, so what errs is locating the events;
3. with drag 0.5 (the bounce times have no closed form), the error against
   cosim RK4 with 256 substeps (itself compared with fmpy CVode at rtol
   1e-12), for RK4 with 1..16 substeps, and the observed order
   log2(e(m/2) / e(m)) (about 4 when the event is located inside the step;
   ending the step at the event gave 1). With drag 0.5 the errors reach the
   floor of locating the events (about 1e-11, what table 1 shows where RK4 is
   exact) from 4 substeps on, so the same table follows for drag 10, where
   they stay above it;
4. rk45 at relative tolerances 1e-4 .. 1e-10 (absolute = relative / 100)
   against the same reference: error, steps, rejected steps, events;
5. the wall time of cosim (RK4, 1 substep, drag 0.5; the Python and the
   compiled loop; ``Result.wall_time``, the loop alone, median of several runs
   after one warm-up) against fmpy.simulate_fmu with CVode at rtol 1e-10
   (time.perf_counter around the whole call, which also unpacks and loads the
   FMU), and, for a like-for-like figure, cosim's whole call
   (cosim.loads(text).run()) timed the same way.

Nothing is asserted: it is a benchmark, not a test.

Run: python experiments/benchmarks/me_events.py [--repeat R]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import fmpy
import numpy as np

import cosim
from cosim.fmu.build import resolve_fmu

from machine import describe

ROOT = Path(__file__).resolve().parents[2]
BALL = ROOT / "fmus" / "bouncing_ball"
STOP, STEP = 3.0, 0.01
N_POINTS = int(round(STOP / STEP)) + 1
# The FMU's defaults (modelDescription.xml), for the closed form.
H0, G, E, V_MIN = 1.0, 9.81, 0.7, 0.1
DRAG = 0.5
DRAG_STRONG = 10.0  # errors large enough to show the order up to 16 substeps
REF_SUBSTEPS = 256
RK45_STEP = 0.1  # rk45 never steps past a communication point: give it room
OUTPUTS = ["h", "t_bounce", "n_bounces"]


# --------------------------------------------------------------------- runs

def diagram_text(drag: float, engine: str = "python", substeps: int | None = 1,
                 rtol: float | None = None, step: float = STEP) -> str:
    """The YAML of the ball alone: RK4 with ``substeps`` or, with ``rtol``, rk45."""
    if rtol is None:
        solver = f"substeps: {substeps}"
    else:
        solver = (f"solver: rk45\n    tolerance: {{relative: {rtol:.1e}, "
                  f"absolute: {rtol / 100:.1e}}}")
    return f"""
time: {{start: 0, stop: {STOP}, step: {step}}}
engine: {engine}
blocks:
  ball:
    fmu: {BALL}
    fmi_type: ModelExchange
    {solver}
    parameters: {{drag: {drag}}}
"""


def run_cosim(drag: float, engine: str = "python", substeps: int | None = 1,
              rtol: float | None = None, step: float = STEP) -> dict:
    """One cosim run: h and t_bounce at the communication points, the solver's counts."""
    r = cosim.loads(diagram_text(drag, engine, substeps, rtol, step)).run()
    if not r.ok:
        raise RuntimeError(f"cosim run failed: {r.error}")
    stats = r.solver_stats["ball"]
    return {"t": np.asarray(r.times, dtype=float), "h": np.asarray(r["ball.h"], dtype=float),
            "t_bounce": np.asarray(r["ball.t_bounce"], dtype=float),
            "n_bounces": int(np.asarray(r["ball.n_bounces"])[-1]),
            "steps": stats["steps"], "events": stats["events"],
            "rejected": stats["rejected"], "wall": r.wall_time}


def run_fmpy(fmu: Path, drag: float, rtol: float | None = None) -> dict:
    """One fmpy CVode run, reduced to the communication points.

    fmpy records each event instant as extra rows (before and after the
    event, at the event's time); at every communication point k * STEP the
    last row at that time is taken."""
    kwargs = {} if rtol is None else {"relative_tolerance": rtol}
    res = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                            output_interval=STEP, stop_time=STOP,
                            start_values={"drag": drag}, output=OUTPUTS, **kwargs)
    k = np.rint(res["time"] / STEP).astype(int)
    on_grid = np.abs(res["time"] - k * STEP) <= 1e-9 * max(1.0, STOP)
    last = {}
    for i in np.flatnonzero(on_grid):
        last[int(k[i])] = i  # rows are in time order: the last one wins
    if sorted(last) != list(range(N_POINTS)):
        raise RuntimeError(f"fmpy result misses communication points "
                           f"({len(last)} of {N_POINTS})")
    rows = np.array([last[j] for j in range(N_POINTS)])
    return {"t": np.arange(N_POINTS) * STEP, "h": res["h"][rows].astype(float),
            "t_bounce": res["t_bounce"][rows].astype(float),
            "n_bounces": int(res["n_bounces"][-1]), "steps": None,
            "events": int(res["n_bounces"][-1]), "rejected": None}


# ------------------------------------------------------------ closed form

def closed_form(t: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Height at the times t and the bounce times of the ball without drag (v0 = 0)."""
    w1 = math.sqrt(2.0 * G * H0)
    bounces = [math.sqrt(2.0 * H0 / G)]
    speeds = []  # rebound speed after each bounce (0: resting)
    while True:
        w = E ** len(bounces) * w1
        if w < V_MIN:
            speeds.append(0.0)
            break
        speeds.append(w)
        bounces.append(bounces[-1] + 2.0 * w / G)
    h = np.empty_like(t)
    for i, ti in enumerate(t):
        if ti < bounces[0]:
            h[i] = H0 - 0.5 * G * ti ** 2
            continue
        j = int(np.searchsorted(bounces, ti, side="right")) - 1
        s = ti - bounces[j]
        h[i] = speeds[j] * s - 0.5 * G * s ** 2 if speeds[j] > 0.0 else 0.0
    return h, bounces


def bounce_times(t_bounce: np.ndarray) -> list[float]:
    """The distinct bounce times recorded in the t_bounce series (-1 before the first).

    Every bounce shows here: the shortest flight (about 0.025 s without drag)
    is longer than a communication step."""
    out = []
    for v in t_bounce:
        if v >= 0.0 and (not out or v != out[-1]):
            out.append(float(v))
    return out


def errors(run: dict, h_ref: np.ndarray, tb_ref: list[float]) -> tuple[float, float, str]:
    """max |h - h_ref|, max |bounce time - reference| over the common bounces, and a note
    when the number of bounces differs."""
    eh = float(np.max(np.abs(run["h"] - h_ref)))
    tb = bounce_times(run["t_bounce"])
    n = min(len(tb), len(tb_ref))
    et = max((abs(a - b) for a, b in zip(tb[:n], tb_ref[:n])), default=math.nan)
    note = "" if len(tb) == len(tb_ref) else f"  {len(tb)} bounces, reference {len(tb_ref)}"
    if run["n_bounces"] != len(tb):
        note += f"  (n_bounces {run['n_bounces']}, {len(tb)} distinct t_bounce)"
    return eh, et, note


def _count(v) -> str:
    return "-" if v is None else str(v)


def rk4_table(drag: float, ref: dict) -> None:
    """RK4 with 1..16 substeps against ``ref``: errors and observed orders."""
    tb_ref = bounce_times(ref["t_bounce"])
    print(f"  {'substeps':>8} {'max|h err| [m]':>15} {'order':>6} {'max|t_b err| [s]':>17} "
          f"{'order':>6} {'steps':>7} {'events':>7}")
    prev = None
    for m in (1, 2, 4, 8, 16):
        out = run_cosim(drag, substeps=m)
        eh, et, note = errors(out, ref["h"], tb_ref)
        oh = _order(prev[0], eh) if prev else ""
        ot = _order(prev[1], et) if prev else ""
        print(f"  {m:>8} {eh:15.3e} {oh:>6} {et:17.3e} {ot:>6} {out['steps']:>7} "
              f"{out['events']:>7}{note}")
        prev = (eh, et)


def _order(prev: float, cur: float) -> str:
    if not (prev > 0.0 and cur > 0.0):
        return ""
    return f"{math.log2(prev / cur):6.2f}"


# ------------------------------------------------------------------ main

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    fmu = resolve_fmu(BALL)
    print(describe())
    print(f"bouncing ball (FMI 2.0 ME, 1 event indicator), {STOP:g} s, communication step "
          f"{STEP:g} s, h0 {H0:g} m, g {G:g}, e {E:g}, v_min {V_MIN:g}")

    # 1. without drag, against the closed form
    t = np.arange(N_POINTS) * STEP
    h_exact, tb_exact = closed_form(t)
    print(f"\n1. no drag, against the closed form ({len(tb_exact)} bounces, the last at "
          f"{tb_exact[-1]:.6f} s, then resting)")
    print(f"  {'run':<30} {'max|h err| [m]':>15} {'max|t_b err| [s]':>17} "
          f"{'steps':>7} {'events':>7}")
    cases = [(f"cosim rk4 substeps {m}", lambda m=m: run_cosim(0.0, substeps=m))
             for m in (1, 10, 100)]
    cases.append(("cosim rk45 rtol 1e-8", lambda: run_cosim(0.0, substeps=None, rtol=1e-8)))
    cases.append(("fmpy CVode defaults (1e-5)", lambda: run_fmpy(fmu, 0.0)))
    cases.append(("fmpy CVode rtol 1e-10", lambda: run_fmpy(fmu, 0.0, 1e-10)))
    for label, run in cases:
        out = run()
        eh, et, note = errors(out, h_exact, tb_exact)
        print(f"  {label:<30} {eh:15.3e} {et:17.3e} {_count(out['steps']):>7} "
              f"{_count(out['events']):>7}{note}")

    # 2. drag 0.5, RK4 convergence against RK4 with 256 substeps
    ref = run_cosim(DRAG, substeps=REF_SUBSTEPS)
    tb_ref = bounce_times(ref["t_bounce"])
    cv = run_fmpy(fmu, DRAG, 1e-12)
    eh, et, note = errors(cv, ref["h"], tb_ref)
    print(f"\n2. drag {DRAG:g}: reference cosim rk4 substeps {REF_SUBSTEPS} "
          f"({len(tb_ref)} bounces, {ref['steps']} steps, {ref['events']} events)")
    print(f"  reference vs fmpy CVode rtol 1e-12: max|h diff| {eh:.3e} m, "
          f"max|t_b diff| {et:.3e} s{note}")
    rk4_table(DRAG, ref)
    print("  (from 4 substeps on the errors are at the floor of table 1, where RK4 is exact and "
          "only\n   locating the events errs: about 1e-11; past it the ratios are noise, so a "
          "strong drag follows)")
    strong = run_cosim(DRAG_STRONG, substeps=REF_SUBSTEPS)
    print(f"\n   drag {DRAG_STRONG:g}, the same against its own rk4 substeps {REF_SUBSTEPS} "
          f"({len(bounce_times(strong['t_bounce']))} bounces): errors well above the floor")
    rk4_table(DRAG_STRONG, strong)

    # 3. drag 0.5, rk45 against the same reference, communicating every RK45_STEP
    every = int(round(RK45_STEP / STEP))
    print(f"\n3. drag {DRAG:g}: rk45 (absolute tolerance = relative / 100) at a "
          f"{RK45_STEP:g} s communication step, against the reference")
    print(f"  {'rtol':>8} {'max|h err| [m]':>15} {'max|t_b err| [s]':>17} {'steps':>7} "
          f"{'rejected':>9} {'events':>7}")
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        out = run_cosim(DRAG, substeps=None, rtol=rtol, step=RK45_STEP)
        eh = float(np.max(np.abs(out["h"] - ref["h"][::every])))
        # t_bounce is sampled every 0.1 s: it shows the last bounce of each step only
        et = max(min(abs(t - r) for r in tb_ref) for t in bounce_times(out["t_bounce"]))
        print(f"  {rtol:8.0e} {eh:15.3e} {et:17.3e} {out['steps']:>7} {out['rejected']:>9} "
              f"{out['events']:>7}")
    print("  (t_b: the bounces visible at the communication points, against the nearest "
          "reference bounce)")

    # 4. timing
    def cosim_call(engine: str) -> tuple[float, float]:
        text = diagram_text(DRAG, engine, 1)
        t0 = time.perf_counter()
        r = cosim.loads(text).run()
        whole = time.perf_counter() - t0
        if not r.ok or r.engine != engine:
            raise RuntimeError(f"cosim {engine} run: {r.status}, engine {r.engine}")
        return r.wall_time, whole

    def fmpy_call() -> float:
        t0 = time.perf_counter()
        fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=1e-10, output_interval=STEP, stop_time=STOP,
                          start_values={"drag": DRAG}, output=OUTPUTS)
        return time.perf_counter() - t0

    figures = {}
    for engine in ("python", "compiled"):
        cosim_call(engine)  # warm-up (the compiled loop compiles or loads here)
        runs = [cosim_call(engine) for _ in range(args.repeat)]
        figures[engine] = (statistics.median(r[0] for r in runs),
                           statistics.median(r[1] for r in runs))
    fmpy_call()
    fmpy_s = statistics.median(fmpy_call() for _ in range(args.repeat))
    print(f"\n4. wall time, drag {DRAG:g}, {STOP:g} s ({N_POINTS - 1} communication steps), "
          f"median of {args.repeat} runs after one warm-up")
    print(f"  {'fmpy.simulate_fmu CVode rtol 1e-10 (whole call)':<50}: {fmpy_s * 1e3:9.2f} ms")
    for engine, (loop, whole) in figures.items():
        print(f"  {f'cosim rk4 substeps 1, {engine} loop (wall_time)':<50}: {loop * 1e3:9.2f} ms"
              f"   fmpy / cosim {fmpy_s / loop:8.2f}")
        print(f"  {f'cosim rk4 substeps 1, {engine} loop (whole call)':<50}: "
              f"{whole * 1e3:9.2f} ms   fmpy / cosim {fmpy_s / whole:8.2f}")


if __name__ == "__main__":
    main()
