"""A run folder re-runs by itself; the command's output never costs a run."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd

from cosim.cli import main

from ..conftest import ROOT

OSCILLATOR = ROOT / "diagrams" / "examples" / "oscillator.yaml"


def series(folder):
    return pd.read_parquet(folder / "timeseries.parquet")


def test_rerun_gives_the_same_bits_with_the_overrides_it_ran_with(tmp_path, capsys):
    first, again, direct = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main(["run", str(OSCILLATOR), "--set", "blocks.coupling.parameters.k=250",
                 "--stop-time", "0.5", "--out", str(first), "--no-report", "--quiet"]) == 0
    resolved = json.loads((first / "run.json").read_text())["resolved"]
    assert resolved["blocks"]["coupling"]["parameters"]["k"] == 250
    assert os.path.isabs(resolved["blocks"]["plant"]["fmu"])     # no longer relative
    assert main(["rerun", str(first), "--out", str(again), "--no-report", "--quiet"]) == 0
    assert main(["run", str(first / "run.json"), "--out", str(direct), "--no-report",
                 "--quiet"]) == 0
    a = series(first)
    for other in (again, direct):
        b = series(other)
        assert list(a.columns) == list(b.columns)
        assert all(np.array_equal(a[c], b[c]) for c in a.columns)
    # the stop time given with the first run is part of what it ran
    assert a["time"].iloc[-1] == 0.5


def test_quiet_is_one_line(tmp_path, capsys):
    assert main(["run", str(OSCILLATOR), "--out", str(tmp_path / "q"), "--no-report",
                 "--quiet"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("ok: ") and "passivity passed" in out[0]
    assert out[0].endswith(f"wrote {tmp_path / 'q'}/")


def test_a_reader_that_goes_away_does_not_lose_the_run(tmp_path):
    """cosim run ... | head -1: stdout's pipe closes after one line; the run is written."""
    out = tmp_path / "piped"
    command = (f"{sys.executable} -m cosim run {OSCILLATOR} --out {out} --no-report "
               "| head -1")
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True,
                          timeout=600)
    assert done.stdout.count("\n") == 1
    assert (out / "run.json").is_file() and (out / "timeseries.parquet").is_file()
    assert "BrokenPipe" not in done.stderr


def test_a_run_in_matlab_format_audits_from_its_file(tmp_path):
    from scipy.io import loadmat
    out = tmp_path / "mat"
    assert main(["run", str(OSCILLATOR), "--format", "mat", "--out", str(out),
                 "--no-report", "--quiet"]) == 0
    content = loadmat(out / "timeseries.mat")
    names = [str(n[0]) for n in content["names"].ravel()]
    units = [str(u[0]) if u.size else "" for u in content["units"].ravel()]
    assert content["data"].shape == (content["time"].size, len(names))
    assert units[names.index("plant.v")] == "m/s"
    first = json.loads((out / "audit.json").read_text())
    assert main(["audit", str(out)]) == 0          # reads timeseries.mat back
    assert json.loads((out / "audit.json").read_text()) == first
