"""In a notebook: diagrams and runs show themselves; the progress bar is a widget."""

from __future__ import annotations

import sys
import time
import types

import cosim
from cosim.engine.runtime import ProgressBar

from ..conftest import ROOT


def test_a_diagram_shows_its_blocks_ports_and_bonds():
    page = cosim.load(ROOT / "diagrams" / "teleop" / "lee_li_contact.yaml")._repr_html_()
    assert "<td>FMU planar2link</td>" in page and "tip (LinearMechanicalPort)" in page
    assert "<td>IntentHuman</td>" in page and "hand (LinearMechanicalPort)" in page
    assert "<td>contact</td>" in page and "<td>zoh</td>" in page


def test_a_run_shows_its_status_verdicts_and_a_plot():
    result = cosim.load(ROOT / "diagrams" / "examples" / "oscillator.yaml").run(stop_time=0.5)
    page = result._repr_html_()
    assert page.startswith("<div><b>ok</b>: 1000 steps")
    assert "<td>plant_coupling</td>" in page and "<td>PASS</td>" in page
    assert page.count("data:image/png;base64,") == 1


def test_the_progress_bar_shows_in_jupyter(monkeypatch):
    plan = cosim.load(ROOT / "diagrams" / "examples" / "oscillator.yaml").plan()
    try:
        monkeypatch.setitem(sys.modules, "ipykernel", types.ModuleType("ipykernel"))
        bar = ProgressBar(plan, time.perf_counter())
        assert bar.bar is not None
        bar.show(plan.start + 0.1)
        bar.close(plan.stop)
    finally:
        plan.close()
