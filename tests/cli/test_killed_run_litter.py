"""What a killed run leaves (its staging folder and lock) is removed by the next run
into the same folder, and nothing of a live run is touched."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from cosim.run_folder import RunFolder, remove_stale

from ..conftest import LONG_RUN as LONG
from ..conftest import ROOT


def test_a_dead_runs_partial_and_lock_go_and_a_live_ones_stay(tmp_path):
    live = RunFolder(tmp_path / "live")             # holds its lock and its staging
    dead = tmp_path / ".old-run.abc123.partial"
    dead.mkdir()
    (dead / "run.json").write_text("{}")
    (tmp_path / ".old-run.lock").write_text("")
    try:
        removed = remove_stale(tmp_path)
        assert sorted(p.name for p in removed) == [".old-run.abc123.partial", ".old-run.lock"]
        assert live.staging.is_dir() and (tmp_path / ".live.lock").is_file()
    finally:
        live.abandon()
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_after_sigkill_the_next_run_into_the_folder_cleans_up(tmp_path):
    diagram = tmp_path / "long.yaml"
    diagram.write_text(LONG)
    runs = tmp_path / "runs"
    child = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(diagram), "--out",
                              str(runs / "a"), "--no-report", "--quiet"], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(runs.glob(".a.*.partial")) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    assert list(runs.glob(".a.*.partial")) and (runs / ".a.lock").exists()   # the litter
    done = subprocess.run([sys.executable, "-m", "cosim", "run",
                           str(ROOT / "diagrams" / "examples" / "msd.yaml"), "--out",
                           str(runs / "b"), "--no-report", "--stop-time", "0.1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "removed what a killed run left unfinished" in done.stderr
    assert sorted(p.name for p in runs.iterdir()) == ["b"]
