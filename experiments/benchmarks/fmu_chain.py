"""Benchmark 2: a chain of two of our FMUs, cosim against libcosim and ecos.

Every runner does the same work in this process: two instances of fmus/msd
(FMI 2.0 co-simulation), one connection A.x -> B.F, ``--steps`` steps of 1 ms,
Jacobi coupling (what both peers do), A.x, A.v, B.x and B.v recorded at every
step by cosim. First the trajectories are checked against each other; then
each runner is timed, stepping only (setup apart; cosim's compile time
excluded), median of ``--repeat`` runs after a warm-up. The ratio is cosim's
compiled loop against the faster peer, both without recording (the same
work); cosim recording against the peer not recording is printed too.

``--substeps 1`` (the default) makes the FMUs do one RK4 step per
communication step so that the figures measure the engines rather than the
model; ``--cpu 0`` pins every thread to one core (libcosim and ecos hand each
step to a worker thread otherwise, which costs more than these FMU steps and
varies from run to run).

Needs: pip install libcosimpy ecospy; apt-get install libtbb12 (for ecospy).

Run: python experiments/benchmarks/fmu_chain.py [--steps N] [--repeat R] [--substeps K]
     [--cpu C]
"""

from __future__ import annotations

import argparse
import os
import statistics

from machine import describe
from peers import (MSD, PARAMS_A, PARAMS_B, max_difference, run_cosim, run_ecospy,
                   run_libcosimpy)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--substeps", type=int, default=1)
    parser.add_argument("--cpu", type=int, default=None,
                        help="pin this process and every thread it starts to one core")
    args = parser.parse_args()
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})  # threads inherit it; TBB sizes its pool by it
    from cosim.fmu.build import resolve_fmu
    fmu = str(resolve_fmu(MSD))
    n, h = args.steps, 1e-3
    chain = (fmu, fmu, h)
    kw = {"params_a": {**PARAMS_A, "n_substeps": args.substeps},
          "params_b": {**PARAMS_B, "n_substeps": args.substeps}}

    check = min(n, 10_000)
    ours = run_cosim(*chain, check, **kw).outputs
    theirs = {"libcosimpy": run_libcosimpy(*chain, check, **kw).outputs,
              "ecospy": run_ecospy(*chain, check, record="python", **kw).outputs}
    print(describe())
    print(f"max |difference| from cosim (jacobi, compiled) over {check} steps "
          "(A.x, A.v, B.x, B.v):")
    for name, out in theirs.items():
        print(f"  {name:10s}: " + "  ".join(f"{v:.1e}" for v in
                                          max_difference(out, ours).values()))

    cases = [("cosim compiled loop, recording", run_cosim, {"engine": "compiled"}),
             ("cosim compiled loop, no recording", run_cosim,
              {"engine": "compiled", "record": False}),
             ("cosim python loop, recording", run_cosim, {"engine": "python"}),
             ("libcosimpy, no recording", run_libcosimpy, {"record": False}),
             ("libcosimpy, time-series observer", run_libcosimpy, {"record": True}),
             ("ecospy, no recording", run_ecospy, {"record": "none"}),
             ("ecospy, native CSV writer", run_ecospy, {"record": "csv"})]
    print(f"chain msd A.x -> msd B.F ({args.substeps} RK4 substep(s)), {n} steps of {h:g} s, "
          f"stepping only, median of {args.repeat} runs, affinity "
          f"{sorted(os.sched_getaffinity(0))}:")
    us = {}
    for label, run, extra in cases:
        run(*chain, 100, **kw, **extra)  # warm-up (and cosim's compile)
        runs = [run(*chain, n, **kw, **extra) for _ in range(args.repeat)]
        us[label] = statistics.median(r.step_seconds for r in runs) / n * 1e6
        print(f"  {label:34s}: {us[label]:7.3f} us/step  (threads {runs[-1].info['threads']})")
    fastest = min(("libcosimpy, no recording", "ecospy, no recording"), key=us.get)
    print(f"  ratio compiled / {fastest}, both without recording: "
          f"{us['cosim compiled loop, no recording'] / us[fastest]:.3f}  (target <= 0.25)")
    print(f"  ratio compiled recording / {fastest}: "
          f"{us['cosim compiled loop, recording'] / us[fastest]:.3f}")


if __name__ == "__main__":
    main()
