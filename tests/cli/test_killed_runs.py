"""A run killed by anything keeps what it recorded.

The recording streams into the run's staging folder while the loop runs
(cosim.journal), under a run.json that says ``incomplete``. The next run into the
same parent folder turns what a killed run left into a visible run folder, which
``cosim audit`` reads; a dead run's lock and a staging folder without a run.json
are removed; nothing of a live run is touched.
"""

from __future__ import annotations

import errno
import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.energy.files import audit_run, read_run
from cosim.journal import DATA, ROWS
from cosim.run_folder import RunFolder, remove_stale

from ..conftest import LONG_RUN as LONG
from ..conftest import ROOT
from ..support import CRASH_C, shared_library

MSD = ROOT / "diagrams" / "examples" / "msd.yaml"
OSC = ROOT / "diagrams" / "examples" / "oscillator.yaml"

CRASH = """
time: {{start: 0, stop: 10, step: 0.01}}
engine: python
blocks:
  call: {{type: "tests.support:ForeignCall",
         parameters: {{library: {library}, function: crash, stuck_at: 0.5}}}}
"""


def cosim_cli(*argv, timeout=600):
    return subprocess.run([sys.executable, "-m", "cosim", *argv], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout, check=False)


def test_a_dead_runs_lock_and_empty_staging_go_its_recording_stays_a_live_one_is_kept(
        tmp_path):
    live = RunFolder(tmp_path / "live")             # holds its lock and its staging
    empty = tmp_path / ".empty-run.abc123.partial"  # killed before it recorded anything
    empty.mkdir()
    recorded = tmp_path / ".old-run.def456.partial"
    recorded.mkdir()
    (recorded / "run.json").write_text('{"status": "incomplete"}')
    (tmp_path / ".old-run.lock").write_text("")
    try:
        settled = remove_stale(tmp_path)
        assert sorted(p.name for p in settled) == [
            ".empty-run.abc123.partial", ".old-run.lock", "old-run.incomplete"]
        assert (tmp_path / "old-run.incomplete" / "run.json").is_file()
        assert live.staging.is_dir() and (tmp_path / ".live.lock").is_file()
        # a second killed run of the same name gets the next free name
        recorded.mkdir()
        (recorded / "run.json").write_text("{}")
        remove_stale(tmp_path)
        assert (tmp_path / "old-run.incomplete-2" / "run.json").is_file()
    finally:
        live.abandon()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old-run.incomplete",
                                                          "old-run.incomplete-2"]


def test_the_streamed_recording_is_the_run_bit_for_bit_and_audits_the_same(tmp_path):
    """While the run is not saved, its folder is a readable run: the same series as the
    finished recording, and the same audit, the work of a timed event included."""
    staging = tmp_path / "staging"
    staging.mkdir()
    event = {"at": 1.01, "block": "coupling", "parameter": "k", "value": 20000.0}
    result = cosim.load(OSC, {"events": [event]}).run(stop_time=2.0, stream_to=staging)
    assert result.ok and result.events[0]["work_J"] != 0.0
    mapped = result.data                         # the samples live in the file
    while not isinstance(mapped, np.memmap):
        mapped = mapped.base
    assert os.path.samefile(mapped.filename, staging / DATA)
    info, frame = read_run(staging)
    assert info["status"] == "incomplete" and "journal" in info
    assert info["samples"] == len(result.times) == 4001
    assert info["events"] == result.events
    pd.testing.assert_frame_equal(frame, result.df, check_exact=True)
    audited, finished = audit_run(info, frame), result.audit()
    assert audited["ports"].keys() == finished["ports"].keys()
    for port, entry in finished["ports"].items():
        assert audited["ports"][port]["energy_J"] == entry["energy_J"]
    for bond, entry in finished["bonds"].items():
        assert audited["bonds"][bond]["residual_J"] == entry["residual_J"]
    assert audited["summary"] == finished["summary"]
    # the finished run replaces it: series, final run.json, no journal
    result.save(staging)
    cosim.journal.remove(staging)
    assert not (staging / DATA).exists() and not (staging / ROWS).exists()
    info, saved = read_run(staging)
    assert info["status"] == "ok"
    pd.testing.assert_frame_equal(saved, result.df, check_exact=True)


def test_no_room_for_the_recording_on_disk_keeps_it_in_memory(tmp_path, monkeypatch,
                                                               caplog):
    def full(fd, offset, length):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "posix_fallocate", full)
    caplog.set_level(logging.INFO, logger="cosim")
    staging = tmp_path / "staging"
    staging.mkdir()
    result = cosim.load(MSD).run(stop_time=1.0, stream_to=staging)
    assert result.ok and len(result.times) == 1001
    assert "cannot stream to" in caplog.text and "No space left on device" in caplog.text
    assert list(staging.iterdir()) == []       # nothing half-written


def test_a_recording_that_would_crowd_the_disk_is_not_streamed(tmp_path, monkeypatch,
                                                                caplog):
    """Twice the recording (journal, then the series) must leave DISK_RESERVE free."""
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda path: real(path)._replace(
        free=cosim.journal.DISK_RESERVE + 1000))
    caplog.set_level(logging.INFO, logger="cosim")
    staging = tmp_path / "staging"
    staging.mkdir()
    result = cosim.load(MSD).run(stop_time=1.0, stream_to=staging)
    assert result.ok and len(result.times) == 1001
    assert "does not stream to" in caplog.text and "held in memory" in caplog.text
    assert list(staging.iterdir()) == []


@pytest.mark.slow
def test_after_sigkill_the_next_run_shows_the_killed_runs_samples(tmp_path):
    diagram = tmp_path / "long.yaml"
    diagram.write_text(LONG)
    runs = tmp_path / "runs"
    child = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(diagram), "--out",
                              str(runs / "a"), "--no-report", "--quiet"], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    rows = 0
    while rows < 5 and time.monotonic() < deadline:   # until it has recorded 5 s
        time.sleep(0.2)
        for counter in runs.glob(f".a.*.partial/{ROWS}"):
            rows = int(np.fromfile(counter, dtype=np.int64, count=1)[0])
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    assert rows >= 5 and (runs / ".a.lock").exists()
    done = cosim_cli("run", str(MSD), "--out", str(runs / "b"), "--no-report",
                     "--stop-time", "0.1")
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"what it recorded is in {runs / 'a.incomplete'}/" in done.stderr
    assert sorted(p.name for p in runs.iterdir()) == ["a.incomplete", "b"]
    info, frame = read_run(runs / "a.incomplete")
    assert info["status"] == "incomplete" and len(frame) >= rows
    # every 1000th step of 1 ms: t = k s, and the sine of 1 Hz there (closed form)
    k = np.arange(len(frame))
    assert np.array_equal(frame["time"].to_numpy(), k * 1.0)
    assert np.allclose(frame["src.y"], np.sin(2 * math.pi * k * 1.0), atol=1e-12, rtol=0)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_a_segfaulting_block_keeps_every_sample_before_the_crash(tmp_path):
    library = shared_library(tmp_path, "crash", CRASH_C)
    diagram = tmp_path / "crash.yaml"
    diagram.write_text(CRASH.format(library=library))
    runs = tmp_path / "runs"
    crashed = cosim_cli("run", str(diagram), "--out", str(runs / "c"), "--no-report")
    assert crashed.returncode == -signal.SIGSEGV
    assert "Segmentation fault" in crashed.stderr          # faulthandler's stack
    assert cosim_cli("run", str(MSD), "--out", str(runs / "d"), "--no-report",
                     "--stop-time", "0.1").returncode == 0
    info, frame = read_run(runs / "c.incomplete")
    assert info["status"] == "incomplete"
    assert json.loads((runs / "c.incomplete" / "run.json").read_text())["resolved"]
    # the block outputs its time; it crashed computing its output of 0.5 s during the
    # update of 0.49 s (Gauss-Seidel), so the complete samples are those of 0 .. 0.48 s
    assert len(frame) == 49 and frame["time"].iloc[-1] == 48 * 0.01
    assert np.array_equal(frame["call.y"].to_numpy(), frame["time"].to_numpy())


def test_a_run_into_the_same_out_again_shows_the_killed_one(tmp_path):
    """The new run holds the name's lock before it looks: the killed run's staging
    folder of that name is stale all the same, and kept beside it."""
    killed = tmp_path / ".a.abc12345.partial"
    killed.mkdir()
    (killed / "run.json").write_text('{"status": "incomplete"}')
    again = RunFolder(tmp_path / "a")
    try:
        assert (tmp_path / "a.incomplete" / "run.json").is_file() and not killed.exists()
    finally:
        again.abandon()


def test_a_staging_folder_another_run_settled_first_is_no_error(tmp_path, monkeypatch):
    from cosim import run_folder
    killed = tmp_path / ".b.def67890.partial"
    killed.mkdir()
    (killed / "run.json").write_text("{}")
    real = os.rename

    def raced(source, target):           # another process moved it a moment before
        shutil.rmtree(source)
        return real(source, target)

    monkeypatch.setattr(run_folder.os, "rename", raced)
    assert remove_stale(tmp_path) == []
