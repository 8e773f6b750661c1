"""Benchmark: one FMU, our Python loop against fmpy.simulate_fmu on the same work.

Both run the mass-spring-damper FMU (FMI 2.0 co-simulation, 10 RK4 substeps
per step) for the same steps, recording the same five outputs at every step.
Prints microseconds per step for each (median of several runs, after one
warm-up) and the ratio ours / fmpy (target <= 1.0).

Run: python experiments/benchmarks/single_fmu.py [--steps N] [--repeat R]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

import fmpy

import cosim
from cosim.fmu.build import resolve_fmu

ROOT = Path(__file__).resolve().parents[2]
DIAGRAM = ROOT / "diagrams" / "examples" / "msd.yaml"
OUTPUTS = ["x", "v", "E_stored", "E_dissipated", "E_port"]
START_VALUES = {"m": 1.0, "k": 100.0, "c": 0.5, "x0": 0.1}


def time_fmpy(path: Path, steps: int, h: float) -> float:
    t0 = time.perf_counter()
    fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=steps * h, step_size=h,
                      output_interval=h, output=OUTPUTS, start_values=START_VALUES)
    return time.perf_counter() - t0


def time_cosim(diagram: cosim.Diagram, steps: int, h: float) -> float:
    t0 = time.perf_counter()
    result = diagram.run(stop_time=steps * h)
    elapsed = time.perf_counter() - t0
    assert result.ok and result.steps == steps
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    h = 1e-3
    path = resolve_fmu(ROOT / "fmus" / "msd")
    diagram = cosim.load(DIAGRAM)
    time_fmpy(path, 100, h)  # warm-up: imports, file cache
    time_cosim(diagram, 100, h)
    ours = [time_cosim(diagram, args.steps, h) for _ in range(args.repeat)]
    theirs = [time_fmpy(path, args.steps, h) for _ in range(args.repeat)]
    us_ours = statistics.median(ours) / args.steps * 1e6
    us_fmpy = statistics.median(theirs) / args.steps * 1e6
    print(f"machine: {platform.processor() or platform.machine()}, {platform.python_version()}, "
          f"fmpy {fmpy.__version__}")
    print(f"single FMU (msd, FMI 2.0 CS), {args.steps} steps of {h:g} s, 5 outputs recorded, "
          f"median of {args.repeat} runs, whole run including instantiation:")
    print(f"  cosim python loop : {us_ours:8.2f} us/step")
    print(f"  fmpy.simulate_fmu : {us_fmpy:8.2f} us/step")
    print(f"  ratio cosim/fmpy  : {us_ours / us_fmpy:8.3f}  (target <= 1.0)")


if __name__ == "__main__":
    main()
