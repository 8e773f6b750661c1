"""What a block type adds to the report of every run that has one: sections and figures.

The generic report knows the audit; an application knows what its blocks mean.
It registers a :class:`BlockReport` for its block type (from its plugin, see
:mod:`cosim.plugins`)::

    register_block_report("MyController", BlockReport(analyse=..., sections=..., panels=...))

and every report of a run with a block of that type carries, for that block,
the sections (``report.md`` and ``report.html``, after the audit's tables) and
the panels (``report.html``, after the audit's figures). Adding a block's report
panel is this one registration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cosim.plugins import Registry
from cosim.report.inputs import ReportInputs


@dataclass(frozen=True)
class Section:
    """A titled table with notes above it.

    Attributes
    ----------
    title : str
        The heading (and the HTML table's caption).
    notes : list of str
        One bullet each, above the table.
    header : list of str
    rows : list of list of str
        Cells, already formatted (:func:`cosim.report.content.fmt`).
    """

    title: str
    notes: list
    header: list
    rows: list


def _no_analysis(block: str, inputs: ReportInputs) -> None:
    return None


def _nothing_to_add(block: str, inputs: ReportInputs, analysis) -> list:
    return []


@dataclass(frozen=True)
class BlockReport:
    """The report of one block type, as three functions of a block of that type.

    Attributes
    ----------
    analyse : callable
        ``analyse(block, inputs)`` -> what the other two need, computed once per
        block and report (default None).
    sections : callable
        ``sections(block, inputs, analysis)`` -> list of :class:`Section`.
    panels : callable
        ``panels(block, inputs, analysis)`` -> list of (title, base64 PNG); the
        report adds `` (block)`` to each title.
    """

    analyse: Callable = _no_analysis
    sections: Callable = _nothing_to_add
    panels: Callable = _nothing_to_add


#: Block type name -> its :class:`BlockReport`.
BLOCK_REPORTS: Registry[BlockReport] = Registry("block report")


def register_block_report(block_type: str, report: BlockReport) -> BlockReport:
    """Add ``report`` to the reports of every run with a block of type ``block_type``."""
    return BLOCK_REPORTS.register(block_type, report)


@dataclass(frozen=True)
class Finding:
    """One block's report: the block, its type's :class:`BlockReport`, the analysis."""

    block: str
    report: BlockReport
    analysis: object = None

    def sections(self, inputs: ReportInputs) -> list[Section]:
        """The block's sections, for both files."""
        return self.report.sections(self.block, inputs, self.analysis)

    def panels(self, inputs: ReportInputs) -> list[tuple[str, str]]:
        """(title with `` (block)``, base64 PNG) of the block's panels, for the HTML file."""
        return [(f"{title} ({self.block})", png) for title, png in
                self.report.panels(self.block, inputs, self.analysis)]


def findings(inputs: ReportInputs) -> list[Finding]:
    """The analysed block reports of a run, in the order of its blocks.

    Empty with fewer than two samples recorded (or no recording): a block
    report reads time series.
    """
    if not inputs.recorded:
        return []
    out = []
    for block, kind in (inputs.run.get("block_types") or {}).items():
        report = BLOCK_REPORTS.get(kind)
        if report is not None:
            out.append(Finding(block, report, report.analyse(block, inputs)))
    return out
