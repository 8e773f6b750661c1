"""A sweep killed with SIGKILL keeps the rows of the points it finished: they stream
into its folder (rows.jsonl) under a provisional sweep.json, and the next run into the
same parent folder shows them as NAME.incomplete."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

pytest.importorskip("distributed")

from ..conftest import ROOT

OSCILLATOR = ROOT / "diagrams" / "examples" / "oscillator.yaml"


@pytest.mark.slow
def test_a_sigkilled_sweep_keeps_its_finished_rows(tmp_path):
    runs = tmp_path / "runs"
    # On the Python loop the 300 s point takes some 30 s: the kill comes while it runs.
    child = subprocess.Popen(
        [sys.executable, "-m", "cosim", "sweep", str(OSCILLATOR), "--grid",
         "time.stop=0.5,0.6,300", "--set", "engine=python", "--out", str(runs / "s"),
         "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)              # its workers die with it
    deadline = time.monotonic() + 300
    lines = []
    while len(lines) < 2 and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.2)
        for rows in runs.glob(".s.*.partial/rows.jsonl"):
            lines = rows.read_text().splitlines()
    os.killpg(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    assert len(lines) == 2, "the sweep did not finish two points in 300 s"
    done = subprocess.run([sys.executable, "-m", "cosim", "run",
                           str(ROOT / "diagrams" / "examples" / "msd.yaml"), "--out",
                           str(runs / "after"), "--no-report", "--stop-time", "0.1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    kept = runs / "s.incomplete"
    assert f"what it recorded is in {kept}/ (rows.jsonl" in done.stderr
    info = json.loads((kept / "sweep.json").read_text())
    assert info["status"] == "incomplete"
    assert [p["values"]["time.stop"] for p in info["points"]] == [0.5, 0.6, 300]
    rows = pd.read_json(kept / "rows.jsonl", lines=True).set_index("index")
    assert sorted(rows.index) == [0, 1] and (rows["status"] == "ok").all()
    assert rows["residual_J:plant_coupling"].notna().all()
