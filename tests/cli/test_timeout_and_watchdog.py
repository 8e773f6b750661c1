"""cosim run --timeout stops the loop and keeps the recording; a loop stuck in a
foreign call is ended by the watchdog instead of hanging forever."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cosim.energy.files import read_run

from ..conftest import LONG_RUN as LONG
from ..conftest import ROOT
from ..support import SPIN_C, shared_library

STUCK = """
time: {{start: 0, stop: 10, step: 0.01}}
engine: python
blocks:
  call: {{type: "tests.support:ForeignCall", parameters: {{library: {library}, stuck_at: 0.5}}}}
"""


def cosim(*argv, timeout=300, **kwargs):
    return subprocess.run([sys.executable, "-m", "cosim", *argv], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout, **kwargs)


@pytest.mark.slow
def test_timeout_stops_the_loop_and_keeps_what_was_recorded(tmp_path):
    diagram = tmp_path / "long.yaml"
    diagram.write_text(LONG)
    out = tmp_path / "run"
    done = cosim("run", str(diagram), "--timeout", "3", "--out", str(out), "--no-report")
    assert done.returncode == 1, done.stderr[-2000:]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert "stopped by --timeout after 3 s of wall time" in info["error"]
    series = pd.read_parquet(out / "timeseries.parquet")
    assert 0.0 < series["time"].iloc[-1] < 100000.0 and len(series) > 10


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_a_loop_stuck_in_a_foreign_call_is_ended_keeping_what_it_recorded(tmp_path):
    library = shared_library(tmp_path, "spin", SPIN_C)
    diagram = tmp_path / "stuck.yaml"
    diagram.write_text(STUCK.format(library=library))
    out = tmp_path / "run"
    # SIGTERM while stuck: the watchdog gives the loop its grace, then ends the process
    child = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(diagram), "--out",
                              str(out), "--no-report", "--quiet"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(8)                     # past 0.5 s of simulated time: spinning
        assert child.poll() is None
        child.send_signal(signal.SIGTERM)
        _, stderr = child.communicate(timeout=120)    # it ends: the watchdog's 10 s grace
    finally:
        child.kill()                      # never left spinning if the test fails
    assert child.returncode == 128 + signal.SIGTERM
    stuck = ("did not stop within 10 s of SIGTERM: block 'call' is stuck at t = 0.5 s "
             "(step 50) in a call that never returns")
    assert stuck in stderr
    kept = tmp_path / "run.incomplete"
    assert f"what was recorded until then is in {kept}/" in stderr
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run")]  # no lock, staging
    info, frame = read_run(kept)      # the block outputs its time: 0 .. 0.48 s, exact
    assert info["status"] == "incomplete" and len(frame) == 49
    assert stuck in info["error"]
    assert info["error_at"] == {"block": "call", "time_s": 0.5, "step": 50}
    assert np.array_equal(frame["call.y"].to_numpy(), np.arange(49) * 0.01)
    # --timeout alone ends it the same way, with the timeout's exit status
    done = cosim("run", str(diagram), "--out", str(tmp_path / "run2"), "--no-report",
                 "--timeout", "5")
    assert done.returncode == 124
    assert "did not stop within 10 s of --timeout 5 s: block 'call' is stuck" in done.stderr


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_compiled_loop_stuck_in_an_fmu_names_the_fmu_and_keeps_the_samples(tmp_path):
    """The msd FMU, changed to spin forever from t = 0.5 s, on the compiled loop: the
    watchdog reads the loop's cursor to name the block and the step."""
    fmu = tmp_path / "msd"
    shutil.copytree(ROOT / "fmus" / "msd", fmu)
    model = fmu / "sources" / "msd_model.c"
    head = "static int derivatives(cosim_vars *v)\n{\n    double *r = v->r;\n"
    text = model.read_text()
    assert text.count(head) == 1
    model.write_text(text.replace(head, head + "    while (r[R_TIME] >= 0.5) { "
                                               "__asm__ volatile(\"\"); }\n"))
    diagram = tmp_path / "stuck_fmu.yaml"
    diagram.write_text(f"time: {{start: 0, stop: 10, step: 0.001}}\nengine: compiled\n"
                       f"blocks:\n  plant: {{fmu: {fmu}}}\n")
    out = tmp_path / "run"
    child = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(diagram), "--out",
                              str(out), "--no-report", "--quiet"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300      # until it spins: the samples stop growing
        counts = []
        while time.monotonic() < deadline and child.poll() is None:
            time.sleep(0.5)
            counters = list(tmp_path.glob(".run.*.partial/recording.rows"))
            counts.append(int(np.fromfile(counters[0], np.int64, 1)[0]) if counters else 0)
            if len(counts) > 4 and counts[-1] == counts[-4] > 0:
                break
        child.send_signal(signal.SIGTERM)
        _, stderr = child.communicate(timeout=120)
    finally:
        child.kill()                           # never left spinning if the test fails
    assert child.returncode == 128 + signal.SIGTERM, stderr[-2000:]
    assert "block 'plant' is stuck at t = 0.49" in stderr or \
        "block 'plant' is stuck at t = 0.5 s" in stderr, stderr[-2000:]
    info, frame = read_run(tmp_path / "run.incomplete")
    assert info["error_at"]["block"] == "plant" and 499 <= info["error_at"]["step"] <= 500
    assert len(frame) == info["error_at"]["step"]          # every sample before it
    assert np.array_equal(frame["time"].to_numpy(), np.arange(len(frame)) * 0.001)


DECIMATED = """
time: {start: 0, stop: 1000000.0, step: 0.001}
engine: compiled
blocks:
  wave: {type: Sine, parameters: {frequency: 0.5}}
  area: {type: Integrator}
connections:
  - {from: wave.y, to: area.u}
record: {signals: all, every: 100000}
"""


@pytest.mark.slow
def test_a_long_compiled_chunk_is_not_taken_for_a_stuck_call(tmp_path):
    """8192 recorded rows of every 100 000th step are 8e8 steps (the run 1e9): the loop
    returns to Python every CHUNK_STEPS steps anyway, so --timeout stops it as Ctrl-C
    does, and the watchdog, which sees it move on, never ends it."""
    diagram = tmp_path / "decimated.yaml"
    diagram.write_text(DECIMATED)
    warm = cosim("run", str(diagram), "--out", str(tmp_path / "warm"), "--stop-time", "1",
                 "--no-report")                            # compiled, then from the cache
    assert warm.returncode == 0, warm.stderr[-2000:]
    out = tmp_path / "run"
    done = cosim("run", str(diagram), "--timeout", "5", "--out", str(out), "--no-report")
    assert done.returncode == 1, done.stderr[-2000:]
    assert "stuck" not in done.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert "stopped by --timeout after 5 s of wall time" in info["error"]


def test_timeout_must_be_a_positive_number(capsys):
    from cosim.cli import main
    for bad in ("0", "-1", "abc", "inf"):
        with pytest.raises(SystemExit):
            main(["run", str(ROOT / "diagrams" / "examples" / "msd.yaml"), "--timeout", bad])
    assert "positive number" in capsys.readouterr().err
