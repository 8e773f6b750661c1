"""A run's folder holds one run, whole, or nothing: cosim run and its output folder.

Each test provokes a way a run could be lost or mixed with another (a rerun
with --force, a second run aimed at the same folder, two default folders in
one second, an unwritable target, a full disk at the write, SIGTERM mid-run)
and checks what is on disk afterwards.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

import cosim.result
from cosim.cli import main
from cosim.run_folder import RunFolder, default_target

from ..conftest import ROOT

OSC = ROOT / "diagrams" / "examples" / "oscillator.yaml"


def test_force_replaces_the_older_run_whole(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 0
    (out / "notes.txt").write_text("a file of the older run")
    assert main(["run", str(OSC), "--out", str(out), "--csv", "--force", "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [".cosim-run", "audit.json", "report.html", "report.md", "run.json",
                     "timeseries.csv"]
    info = json.loads((out / "run.json").read_text())
    assert list(info["files"]) == ["timeseries.csv"]
    assert main(["audit", str(out)]) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def test_an_out_that_is_a_file_is_refused_before_the_run(tmp_path, capsys):
    target = tmp_path / "afile"
    target.write_text("keep me")
    assert main(["run", str(OSC), "--out", str(target), "--quiet"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert target.read_text() == "keep me"


def test_a_second_run_on_a_folder_being_written_fails_at_once(tmp_path, capsys):
    out = tmp_path / "run"
    first = RunFolder(out)  # another run holds the folder
    try:
        assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 2
        assert "another cosim run is writing" in capsys.readouterr().err
        assert not out.exists()
    finally:
        first.discard()
        first.release()
    assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 0


def test_default_folders_started_in_the_same_second_are_distinct(tmp_path):
    made = [default_target(Path("oscillator.yaml"), tmp_path / "runs") for _ in range(3)]
    assert len({p.name for p in made}) == 3
    assert all(p.is_dir() and not any(p.iterdir()) for p in made)


def test_a_default_runs_folder_that_cannot_be_made_is_a_plain_error(tmp_path, capsys,
                                                                    monkeypatch):
    (tmp_path / "runs").write_text("")               # a file where the folder would go
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(OSC), "--quiet"]) == 2
    assert "it is a file, not a folder" in capsys.readouterr().err
    monkeypatch.chdir("/sys")                        # read-only, even to root
    assert main(["run", str(OSC), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cannot make the runs folder /sys/runs" in err and "internal error" not in err


def test_a_long_diagram_name_gives_a_default_folder_that_fits(tmp_path):
    made = default_target(Path("a" * 250 + ".yaml"), tmp_path / "runs")
    assert made.is_dir() and len(made.name.encode()) < 200
    staging = RunFolder(made, reserved=True)       # its staging folder fits too
    staging.abandon()


def test_audit_of_a_folder_it_cannot_write_prints_the_summary_then_says_so(tmp_path,
                                                                           capsys):
    out = tmp_path / "run"
    assert main(["run", str(OSC), "--out", str(out), "--quiet", "--no-report"]) == 0
    (out / "audit.json").unlink()
    (out / "audit.json").mkdir()                     # cannot be replaced by a file
    capsys.readouterr()
    assert main(["audit", str(out)]) == 2
    captured = capsys.readouterr()
    assert "checks: 3 passed" in captured.out
    assert "cannot write the audit into" in captured.err
    assert "the summary above is not saved" in captured.err


def test_an_unwritable_target_is_found_before_the_run(tmp_path, capsys):
    # sysfs refuses new folders even to root, as a read-only disk would
    assert main(["run", str(OSC), "--out", "/sys/cosim-test/run", "--quiet"]) == 2
    err = capsys.readouterr()
    assert "cannot create the folder /sys/cosim-test" in err.err
    assert "steps of" not in err.out  # the run never started


def test_a_full_disk_at_the_write_keeps_the_recording_elsewhere(tmp_path, capsys,
                                                                monkeypatch):
    out = tmp_path / "run"
    real = cosim.result.write_parquet
    calls = []

    def full_once(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(cosim.result, "write_parquet", full_once)
    assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err
    rescue = Path(err.split("is saved in ")[1].split()[0])
    info = json.loads((rescue / "run.json").read_text())
    frame = pd.read_parquet(rescue / "timeseries.parquet")
    shutil.rmtree(rescue)
    assert info["status"] == "ok" and len(frame) == info["samples"] > 1000
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_audit_refuses_a_folder_whose_series_belongs_to_another_run(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(OSC), "--out", str(a), "--quiet", "--no-report"]) == 0
    assert main(["run", str(OSC), "--out", str(b), "--quiet", "--no-report",
                 "--set", "blocks.coupling.parameters.k=300"]) == 0
    shutil.copy(b / "timeseries.parquet", a / "timeseries.parquet")
    capsys.readouterr()
    assert main(["audit", str(a)]) == 2
    assert "mixes files of two runs" in capsys.readouterr().err


MARKER = '''
from pathlib import Path
import os
from cosim.blocks.arithmetic import Integrator


class StartMarker(Integrator):
    """An integrator that leaves a file behind when the loop starts."""

    def initialize(self, t0, t_stop, u, x, p):
        Path(os.environ["COSIM_TEST_STARTED"]).write_text("started")
'''

LONG = """
time: {start: 0, stop: 20000.0, step: 0.001}
blocks:
  wave: {type: Sine, parameters: {frequency: 0.5}}
  area: {type: "startmarker:StartMarker"}
connections:
  - {from: wave.y, to: area.u}
record: {signals: all, every: 1000}
"""


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["python", "compiled"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_stop_the_run_and_keep_what_was_recorded(tmp_path, engine, signum):
    (tmp_path / "startmarker.py").write_text(textwrap.dedent(MARKER))
    diagram = tmp_path / "long.yaml"
    diagram.write_text(LONG)
    started = tmp_path / "started"
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(tmp_path), COSIM_TEST_STARTED=str(started),
               COSIM_CACHE_DIR=os.environ.get("COSIM_CACHE_DIR", str(tmp_path / "cache")))
    child = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(diagram),
                              "--out", str(out), "--engine", engine, "--quiet", "--no-report"],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300  # generous: a first compile on a loaded machine
    while not started.exists():
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.3)
    child.send_signal(signum)
    stdout, stderr = child.communicate(timeout=300)
    assert child.returncode == 1, (stdout, stderr)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and info["engine"] == engine
    assert f"stopped by {signal.Signals(signum).name}" in info["error"]
    frame = pd.read_parquet(out / "timeseries.parquet")
    assert 0 < len(frame) == info["samples"]
    assert 0 < info["steps"] < 20_000_000


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_auditing_or_reporting_keeps_the_finished_run(tmp_path, capsys,
                                                                      monkeypatch, sig):
    """The loop finished: a signal during the report must not lose the run. The
    folder is committed with its time series and run.json, and says how to finish."""
    import cosim.cli

    def interrupted_report(*args, **kwargs):
        os.kill(os.getpid(), sig)
        time.sleep(5.0)               # the handler raises here, long before this ends
        raise AssertionError("the signal did not arrive")
    monkeypatch.setattr(cosim.cli, "write_reports", interrupted_report)
    out = tmp_path / "run"
    assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "while auditing or writing the reports" in err and f"cosim report {out}" in err
    assert (out / "run.json").is_file() and (out / "timeseries.parquet").is_file()
    assert json.loads((out / "run.json").read_text())["status"] == "ok"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers
    monkeypatch.undo()
    assert main(["report", str(out)]) == 0 and (out / "report.html").is_file()


def test_a_signal_while_saving_waits_until_the_recording_is_written(tmp_path, capsys,
                                                                    monkeypatch):
    import cosim.cli
    from cosim.result import Recording
    save = Recording.save

    def save_interrupted(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)   # held: delivered once the save is done
        return save(self, *args, **kwargs)
    monkeypatch.setattr(Recording, "save", save_interrupted)
    out = tmp_path / "run"
    assert main(["run", str(OSC), "--out", str(out), "--quiet"]) == 1
    assert "stopped by SIGTERM while auditing" in capsys.readouterr().err
    info = json.loads((out / "run.json").read_text())
    assert info["files"]["timeseries.parquet"]["sha256"]
    assert cosim.cli.main(["audit", str(out)]) == 0


def test_an_fmu_that_fails_at_step_0_keeps_its_folder_and_shows_its_own_message(tmp_path,
                                                                                   capsys):
    """m = 0 makes the msd FMU refuse to initialise: no samples. The run used to end in
    'internal error IndexError' in the audit with no folder; now the folder holds
    run.json with the FMU's own log, and the audit says why there is nothing to audit."""
    out = tmp_path / "run"
    msd = ROOT / "diagrams" / "examples" / "msd.yaml"
    assert main(["run", str(msd), "--set", "blocks.plant.parameters.m=0", "--out", str(out),
                 "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "internal error" not in err and "mass m (vr 1) must be > 0" in err
    assert "no audit: the run recorded 0 sample(s)" in err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "must be > 0" in info["error"]
    assert main(["audit", str(out)]) == 2
    assert "an audit needs at least two" in capsys.readouterr().err
