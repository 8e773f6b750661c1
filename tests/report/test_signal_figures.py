"""Every run's report plots its signals; units travel with the time series; cosim plot."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.cli import main
from cosim.report import write_reports

from ..conftest import ROOT
from .pages import images

WAVE = """
time: {start: 0.0, stop: 2.0, step: 0.001}
blocks:
  osc: {type: Sine, parameters: {frequency: 2.0}}
  g: {type: Gain, parameters: {k: 3.0}}
connections:
  - {from: osc.y, to: g.u}
"""


def report_of(tmp_path, text: str):
    path = tmp_path / "wave.yaml"
    path.write_text(text)
    result = cosim.load(path).run()
    out = tmp_path / "report"
    out.mkdir()
    write_reports(out, result.audit(), result.df, result.run_info())
    return (out / "report.html").read_text(), result


def captions(page: str) -> list[str]:
    return re.findall(r"<figcaption>([^<]*)", page)


def test_a_diagram_without_power_ports_still_gets_its_signals_plotted(tmp_path):
    page, result = report_of(tmp_path, WAVE)
    assert captions(page) == ["Recorded signals"] and images(page) == 1
    assert "No figures" not in page


@pytest.mark.parametrize("choice, count", [("none", 0), ("[g]", 1), ("[osc.y, g.u]", 1)])
def test_the_report_section_chooses_the_signals(tmp_path, choice, count):
    page, _ = report_of(tmp_path, WAVE + f"report: {{signals: {choice}}}\n")
    assert images(page) == count


def test_units_are_in_run_json_and_in_the_parquet_metadata(tmp_path):
    msd = cosim.load(ROOT / "diagrams" / "examples" / "msd.yaml").run()
    msd.save(tmp_path / "msd")
    info = json.loads((tmp_path / "msd" / "run.json").read_text())
    assert info["units"]["plant.x"] == "m" and info["units"]["plant.F"] == "N"
    assert "plant.x" in info["outputs"] and "plant.F" not in info["outputs"]
    frame = pd.read_parquet(tmp_path / "msd" / "timeseries.parquet")
    assert frame.attrs["units"]["plant.v"] == "m/s" and frame.attrs["units"]["time"] == "s"
    assert np.array_equal(frame["plant.x"], msd["plant.x"])


def test_cosim_plot_writes_a_png_and_names_a_wrong_signal(tmp_path, capsys):
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE)
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-report",
                 "--quiet"]) == 0
    png = tmp_path / "g.png"
    assert main(["plot", str(tmp_path / "run"), "g", "osc.y", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "2 signal(s)" in capsys.readouterr().out
    assert main(["plot", str(tmp_path / "run"), "gg.y", "--out", str(png)]) != 0
    assert "did you mean 'g.y'" in capsys.readouterr().err
