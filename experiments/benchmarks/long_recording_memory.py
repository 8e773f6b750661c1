"""Benchmark 9: the memory a long, fully recorded run needs, from `cosim run` to its report.

The 35 ms contact experiment (experiments/contact_delay_35ms.yaml) for 600 s at
its 0.5 ms base step with `record: all`: 1.2 million samples of 100 signals,
960 MB of recording. `cosim run` streams the recording into the run folder
through a file mapping (cosim/journal.py), writes the Parquet series a row group
at a time, and audits it. The child process is sampled every 50 ms; printed:

- wall time, and the peak resident set size, split into the process's own
  (anonymous) memory and file pages (mostly the recording's mapping, which the
  kernel writes out and may drop);
- with ``--limit-mb M`` (root, cgroup v1 memory controller), whether the run
  completes when the kernel lets the process hold at most M MB, file pages
  included, as a container's memory limit would (the issue's target: the
  recording's size plus 300 MB, 1260 MB; the in-memory recording of before was
  killed there).

Run: python experiments/benchmarks/long_recording_memory.py [--stop 600] [--limit-mb 1260]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import describe

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT = ROOT / "experiments" / "contact_delay_35ms.yaml"
CGROUP = Path("/sys/fs/cgroup/memory")


def _status_mb(pid: int) -> dict[str, float]:
    """RssAnon, RssFile and VmHWM of a process [MB]."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("RssAnon", "RssFile", "VmHWM"):
                out[key] = int(value.split()[0]) * 1024 / 1e6
    return out


def _limited(limit_mb: int | None):
    """A cgroup of at most ``limit_mb`` MB for the child, or None (not root, no v1)."""
    if limit_mb is None:
        return None
    group = CGROUP / f"cosim-bench-{os.getpid()}"
    try:
        group.mkdir()
        (group / "memory.limit_in_bytes").write_text(str(limit_mb * 10**6))
    except OSError as exc:
        print(f"no memory limit: cannot make a cgroup ({exc.strerror}); measuring without")
        return None
    return group


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=600.0, help="simulated seconds")
    parser.add_argument("--limit-mb", type=int, default=None,
                        help="run under a cgroup memory limit of this many MB (root)")
    args = parser.parse_args()
    print(describe())
    group = _limited(args.limit_mb)
    with tempfile.TemporaryDirectory(prefix="cosim-bench-memory-") as scratch:
        out = Path(scratch) / "run"
        command = [sys.executable, "-m", "cosim", "run", str(EXPERIMENT), "--stop-time",
                   str(args.stop), "--set", "record=all", "--out", str(out), "--quiet"]
        prefix = (f"echo $$ > {group / 'cgroup.procs'} && exec " if group else "exec ")
        t0 = time.perf_counter()
        child = subprocess.Popen(["sh", "-c", prefix + " ".join(map(str, command))],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        peak = {"RssAnon": 0.0, "RssFile": 0.0, "VmHWM": 0.0}
        while child.poll() is None:
            try:
                now = _status_mb(child.pid)
            except (OSError, ValueError):
                break
            peak = {k: max(peak[k], now.get(k, 0.0)) for k in peak}
            time.sleep(0.05)
        stdout, stderr = child.communicate()
        wall = time.perf_counter() - t0
        size = (out / "timeseries.parquet").stat().st_size / 1e6 if out.exists() else None
    if group is not None:
        group.rmdir()
    recording = 100 * (int(round(args.stop / 0.0005)) + 1) * 8 / 1e6
    print(f"recording: {recording:,.0f} MB (100 signals, {args.stop:g} s at 0.5 ms)")
    print(f"exit {child.returncode} in {wall:.1f} s wall"
          + (f" under a {args.limit_mb} MB memory limit" if group else ""))
    print(f"peak resident: {peak['VmHWM']:,.0f} MB; own (anonymous) memory up to "
          f"{peak['RssAnon']:,.0f} MB, file pages up to {peak['RssFile']:,.0f} MB")
    if size is not None:
        print(f"timeseries.parquet: {size:,.0f} MB")
    if child.returncode != 0:
        print((stdout + stderr)[-1500:])


if __name__ == "__main__":
    main()
