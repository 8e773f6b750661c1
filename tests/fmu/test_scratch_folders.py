"""Unpacked FMUs and sweep files leave no folder behind, on any way out of a process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

import cosim
from cosim import scratch

from ..conftest import ROOT

MSD = ROOT / "diagrams" / "examples" / "msd.yaml"


def folders_of(pid: int) -> list[Path]:
    return sorted(Path(tempfile.gettempdir()).glob(f"cosim-fmu-{pid}-*"))


def python(code: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT, **kwargs)


def test_runs_that_succeed_or_fail_remove_their_fmu_folders():
    assert cosim.load(MSD).run().ok
    failed = cosim.load(MSD, {"blocks.plant.parameters.c": -1e9}).run(stop_time=1.0)
    assert not failed.ok                      # the negative damping overflows to inf
    assert folders_of(os.getpid()) == []


def test_a_plan_nobody_closes_is_cleaned_at_exit():
    child = python(f"""
        import cosim
        from cosim.engine.plan import Plan
        plan = Plan(cosim.load({str(MSD)!r}))   # bound, never closed
        print(plan.blocks[0]._unzip_dir)
    """)
    out, err = child.communicate(timeout=300)
    assert child.returncode == 0, err
    unpacked = Path(out.strip())
    assert unpacked.name.startswith(f"cosim-fmu-{child.pid}-")
    assert not unpacked.exists()


@pytest.mark.slow
def test_the_folders_of_a_killed_process_go_with_the_next_one():
    child = python(f"""
        import sys, time
        import cosim
        from cosim.engine.plan import Plan
        plan = Plan(cosim.load({str(MSD)!r}))
        print(plan.blocks[0]._unzip_dir, flush=True)
        time.sleep(600)
    """)
    unpacked = Path(child.stdout.readline().strip())
    assert unpacked.is_dir()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=60)
    assert unpacked.is_dir()                  # SIGKILL runs no handler
    sweeper = python("""
        from cosim import scratch
        scratch.remove(scratch.folder("fmu"))
    """)
    sweeper.communicate(timeout=120)
    assert not unpacked.exists()


def test_a_live_processs_folders_are_left_alone(tmp_path):
    mine = scratch.folder("test")
    sweeper = python("""
        from cosim import scratch
        scratch.remove(scratch.folder("fmu"))
    """)
    sweeper.communicate(timeout=120)
    assert mine.is_dir()
    scratch.remove(mine)
    assert not mine.exists()
