"""Benchmark 5: a sweep of the 10 s contact experiment, points per second and cost per point.

The sweep draws ``--points`` values of the controller's eta (uniform in
[0.5, 1.5]) for experiments/contact_delay_35ms.yaml (10 s at 2 kHz) and runs
them on an embedded cluster of ``--workers`` processes. In the same invocation it
measures

- the point's own simulate-and-audit time: in this process, the compiled run
  of one point plus its headline figures (the audit), median of 10 points;
- ``run_sweep`` with plans renewed from point to point (the default) and, as the
  baseline, with every point planned anew (``reuse=False``): wall time, points
  per second, and the cost of a point to its workers (workers x the time the
  points ran / points), over the point's own time;
- the ``cosim sweep`` command as a user types it (import, sweep, sweep.html):
  points per second.

Targets (issue 19): a point costs its workers at most 1.25x its own time, and
200 points on 2 workers at >= 15 points/s for the whole command.

Run: python experiments/benchmarks/sweep_points.py [--points N] [--workers W]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import describe

from cosim.diagram.load import load_doc
from cosim.pipeline import Simulation
from cosim.sweep import read_experiment, run_sweep
from cosim.sweep.headline import headline
from cosim.sweep.points import make_points

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT = ROOT / "experiments" / "contact_delay_35ms.yaml"
AXIS = "blocks.controller.parameters.eta"
RANGE = (0.5, 1.5)


def own_time(points: int = 10) -> float:
    """Median [s] of one point's run plus headline figures, in this process."""
    exp = read_experiment(EXPERIMENT)
    values = [p.values for p in make_points({}, {AXIS: RANGE}, points, 0)]
    sims = [Simulation.of(load_doc(copy.deepcopy(exp.doc), exp.path, v)) for v in values]
    ready = sims[0].prepare()
    times = []
    try:
        for k, sim in enumerate(sims):
            if k:
                ready.renew(sim)
            t0 = time.perf_counter()
            headline(ready.run())
            times.append(time.perf_counter() - t0)
    finally:
        ready.close()
    return statistics.median(times)


def sweep_once(points: int, workers: int, reuse: bool) -> dict:
    frame = run_sweep(EXPERIMENT, ranges={AXIS: RANGE}, random=points, workers=workers,
                      progress=False, reuse=reuse)
    bad = int((frame["status"] != "ok").sum())
    if bad:
        raise SystemExit(f"{bad} points failed: {frame['status'].unique()}")
    phases = frame.attrs["phases"]
    return {"wall": frame.attrs["wall_time_s"], "phases": phases,
            "cost": frame.attrs["workers"] * phases["run_s"] / points,
            "row_median": float(frame["wall_time_s"].median()),
            "renewed": int((frame["plan"] == "renewed").sum())}


def command_once(points: int, workers: int) -> float:
    with tempfile.TemporaryDirectory(prefix="cosim-bench-sweep-") as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "cosim", "sweep", str(EXPERIMENT), "--random",
                        str(points), "--range", f"{AXIS}={RANGE[0]}:{RANGE[1]}", "--workers",
                        str(workers), "--out", out, "--force", "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    print(describe())
    print(f"{EXPERIMENT.name}, {args.points} points of {AXIS} on {args.workers} workers")
    for reuse in (True, False):
        # The machine's speed drifts: the point's own time is measured just before
        # and just after each sweep, and the sweep compared with their mean.
        before = own_time()
        r = sweep_once(args.points, args.workers, reuse)
        after = own_time()
        own = 0.5 * (before + after)
        print(f"  a point's own run + audit (in this process, median of 10): "
              f"{before * 1e3:.1f} ms before, {after * 1e3:.1f} ms after")
        p = r["phases"]
        label = "plans renewed " if reuse else "planned anew  "
        print(f"  run_sweep, {label}: {r['wall']:.2f} s, {args.points / r['wall']:.1f} points/s"
              f" (check {p['check_s']:.2f} s, cluster {p['cluster_s']:.2f} s, run "
              f"{p['run_s']:.2f} s, close {p['close_s']:.2f} s); cost per point "
              f"{r['cost'] * 1e3:.1f} ms = {r['cost'] / own:.2f}x its own time (target <= "
              f"1.25); row median {r['row_median'] * 1e3:.1f} ms; {r['renewed']} renewed")
    wall = command_once(args.points, args.workers)
    print(f"  cosim sweep command: {wall:.2f} s, {args.points / wall:.1f} points/s "
          "(target >= 15)")


if __name__ == "__main__":
    main()
