"""Benchmark 1: one FMU, cosim's two loops against fmpy.simulate_fmu on the same work.

All three run the mass-spring-damper FMU of fmus/msd (FMI 2.0 co-simulation)
with the same parameters, step and number of steps, recording the same five
outputs at every step, in this process. Each figure is the whole run as a user
calls it (loading, instantiation, the loop, the result), median of several
runs after one warm-up; the compiled loop's compile time is excluded (it is
cached after the first run) and printed apart.

With ``--substeps 1`` (the default) the FMU does one RK4 step per
communication step, so the figures measure what the orchestrators cost;
``--substeps 10`` adds the FMU's own work to all three.

Run: python experiments/benchmarks/single_fmu.py [--steps N] [--repeat R] [--substeps K]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import fmpy

import cosim
from cosim.fmu.build import resolve_fmu

from machine import describe

ROOT = Path(__file__).resolve().parents[2]
DIAGRAM = ROOT / "diagrams" / "examples" / "msd.yaml"
OUTPUTS = ["x", "v", "E_stored", "E_dissipated", "E_port"]
START_VALUES = {"m": 1.0, "k": 100.0, "c": 0.5, "x0": 0.1}


def time_fmpy(path: Path, steps: int, h: float, substeps: int) -> float:
    t0 = time.perf_counter()
    fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=steps * h, step_size=h,
                      output_interval=h, output=OUTPUTS,
                      start_values={**START_VALUES, "n_substeps": substeps})
    return time.perf_counter() - t0


def time_cosim(diagram: cosim.Diagram, steps: int, h: float, engine: str) -> float:
    t0 = time.perf_counter()
    result = diagram.run(stop_time=steps * h, engine=engine)
    elapsed = time.perf_counter() - t0
    assert result.ok and result.steps == steps and result.engine == engine
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--substeps", type=int, default=1)
    args = parser.parse_args()
    h = 1e-3
    path = resolve_fmu(ROOT / "fmus" / "msd")
    diagram = cosim.load(DIAGRAM, {"blocks.plant.parameters.n_substeps": args.substeps})
    time_fmpy(path, 100, h, args.substeps)  # warm-up: imports, file cache
    time_cosim(diagram, 100, h, "python")
    t0 = time.perf_counter()
    warm = diagram.run(stop_time=100 * h, engine="compiled")
    first = time.perf_counter() - t0
    figures = {}
    for label, run in (("cosim compiled loop", lambda: time_cosim(diagram, args.steps, h,
                                                                   "compiled")),
                       ("cosim python loop", lambda: time_cosim(diagram, args.steps, h,
                                                                 "python")),
                       ("fmpy.simulate_fmu", lambda: time_fmpy(path, args.steps, h,
                                                               args.substeps))):
        figures[label] = statistics.median(run() for _ in range(args.repeat))
    print(describe())
    print(f"single FMU (msd, FMI 2.0 CS, {args.substeps} RK4 substep(s)), {args.steps} steps "
          f"of {h:g} s, 5 outputs recorded, median of {args.repeat} runs, whole run:")
    for label, seconds in figures.items():
        print(f"  {label:<20}: {seconds / args.steps * 1e6:8.3f} us/step")
    fmpy_s = figures["fmpy.simulate_fmu"]
    print(f"  compiled / fmpy     : {figures['cosim compiled loop'] / fmpy_s:8.4f}  "
          "(target <= 0.05)")
    print(f"  python / fmpy       : {figures['cosim python loop'] / fmpy_s:8.4f}  "
          "(target <= 1.0)")
    print(f"  compile (first run, {warm.engine_note}): {first:.2f} s, not included")


if __name__ == "__main__":
    main()
