"""Reports of the energy audit: report.md, a self-contained report.html, the text summary."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cosim.report import BlockReport, Section, fmt, summary_text, write_reports
from cosim.report.blocks import BLOCK_REPORTS
from cosim.report.figures import png_base64, report_figure

from .pages import assert_self_contained, images
from .pages import run_text as _run

ROOT = Path(__file__).resolve().parents[2]
OSCILLATOR = ROOT / "diagrams" / "examples" / "oscillator.yaml"

#: The oscillator with one passivity group (the FMU mass alone: passive, PASS).
OSC_GROUPS = f"""
include: {OSCILLATOR}
audit:
  groups:
    mass: {{blocks: [plant]}}
"""
#: The oscillator with the mass made massless at 0.3 s: the FMU fails there.
OSC_FAULT = f"""
include: {OSCILLATOR}
events:
  - {{at: 0.3, block: plant, parameter: m, value: 0.0}}
"""


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    return _run(tmp_path_factory, "oscillator", OSC_GROUPS)


def test_fmt_is_four_significant_digits():
    assert fmt(0.000457321) == "0.0004573" and fmt(-1234567.0) == "-1.235e+06"
    assert fmt(None) == "n/a" and fmt(-0.0) == "0"


def test_oscillator_reports(oscillator, tmp_path):
    result, audit, run = oscillator
    paths = write_reports(tmp_path / "out", audit, result.df, run)
    assert paths == [tmp_path / "out" / "report.md", tmp_path / "out" / "report.html"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.html",
                                                                     "report.md"]
    page = paths[1].read_text()
    assert_self_contained(page)
    assert images(page) == 4     # ports, bond residuals, group "mass", recorded signals
    assert '<td class="pass">PASS</td>' in page and "run incomplete" not in page
    md = paths[0].read_text()
    assert md.startswith("# Energy report: oscillator")
    assert "| mass | passivity | PASS |" in md
    for name, bond in audit["bonds"].items():
        assert name in md
        coupling = bond["checks"]["coupling"]
        assert f"| {fmt(bond['residual_J'])} | {fmt(coupling['fraction_of_net'])} |" in md
    for name, port in audit["ports"].items():
        assert f"| {name} |" in md and fmt(port["energy_J"]) in md


def test_an_incomplete_run_says_so_in_both_reports(tmp_path_factory, tmp_path):
    result, audit, run = _run(tmp_path_factory, "fault", OSC_FAULT)
    assert run["status"] == "failed" and 0 < len(result.df) < 2001
    md_path, html_path = write_reports(tmp_path, audit, result.df, run)
    page = html_path.read_text()
    assert_self_contained(page)
    banner = re.search(r'<div class="banner">run incomplete: ([^<]*)</div>', page)
    assert banner and "fMI2DoStep".lower() in banner.group(1).lower()
    assert images(page) == 3     # the recorded part: ports, bond residuals, signals
    md = md_path.read_text()
    first = run["error"].splitlines()[0]
    assert f"> **RUN INCOMPLETE: {first}**" in md and run["error"].rstrip() in md
    text = summary_text(audit, run).splitlines()
    assert text[1] == f"RUN INCOMPLETE: failed: {first}"
    assert text[-1] == f"status: failed ({len(result.df):,} samples recorded)"


def test_a_block_types_report_adds_its_sections_and_panels(oscillator, tmp_path, monkeypatch):
    """What a registered BlockReport returns appears for every block of its type, once
    analysed, after the audit's tables (both files) and figures (HTML)."""
    result, audit, run = oscillator
    analysed = []

    def analyse(block, inputs):
        analysed.append(block)
        return float(inputs.df[f"{block}.F"].abs().max())

    def sections(block, inputs, peak):
        return [Section(f"Spring {block}", [f"peak force {fmt(peak)} N"], ["quantity", "N"],
                        [["peak |F|", fmt(peak)]])]

    def panels(block, inputs, peak):
        with report_figure(figsize=(4, 3)) as fig:
            fig.add_subplot().plot(inputs.df["time"], inputs.df[f"{block}.F"])
            return [("Spring force", png_base64(fig))]

    monkeypatch.setitem(BLOCK_REPORTS, run["block_types"]["coupling"],
                        BlockReport(analyse, sections, panels))
    md_path, html_path = write_reports(tmp_path, audit, result.df, run)
    assert analysed == ["coupling"]            # once for both files
    peak = fmt(float(result.df["coupling.F"].abs().max()))
    md = md_path.read_text()
    assert f"## Spring coupling\n\n- peak force {peak} N\n\n| quantity | N |" in md
    assert md.index("## Spring coupling") < md.index("## Summary")
    page = html_path.read_text()
    assert_self_contained(page)
    assert images(page) == 3 + 1 and "<figcaption>Spring force (coupling)</figcaption>" in page
    assert "<caption>Spring coupling</caption>" in page
