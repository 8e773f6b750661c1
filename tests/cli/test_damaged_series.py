"""A damaged time series is a plain error naming the file, in every format, also in a
run.json without the series' sha256 (written by hand, or by an older cosim)."""

from __future__ import annotations

import json

import pytest

from cosim.cli import main

from ..conftest import ROOT

MSD = ROOT / "diagrams" / "examples" / "msd.yaml"


@pytest.mark.parametrize("fmt", ["parquet", "csv", "mat"])
@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_a_damaged_series_without_its_hash_is_a_plain_error(tmp_path, capsys, fmt, damage):
    out = tmp_path / "run"
    assert main(["run", str(MSD), "--out", str(out), "--format", fmt, "--quiet",
                 "--no-report", "--stop-time", "0.5"]) == 0
    run_json = out / "run.json"
    info = json.loads(run_json.read_text())
    del info["files"]                                  # nothing to compare a hash with
    run_json.write_text(json.dumps(info))
    series = out / f"timeseries.{fmt}"
    if damage == "truncated":
        series.write_bytes(series.read_bytes()[: series.stat().st_size // 3])
    else:
        series.write_bytes(b"\xbfgarbage\x00\x01" * 7)
    capsys.readouterr()
    code = main(["audit", str(out)])
    printed = capsys.readouterr()
    err = printed.err
    assert "internal error" not in err
    if fmt == "csv" and damage == "truncated":   # still a CSV: its last row cut short
        assert "balance UNVERIFIED" in printed.out and "not a number" in printed.out
        return
    assert code == 2
    assert str(series) in err and ("damaged" in err or "sample(s)" in err), err
