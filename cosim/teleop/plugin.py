"""The teleop application's plugin: what it adds to the generic library.

Declared in ``pyproject.toml`` as the entry point ``teleop`` of the group
``cosim.plugins`` and called once by :mod:`cosim.plugins`, the first time a
registry is asked for something it does not hold. For the block type
``LeeLiController`` it registers the class; its report: the paper comparison
as a section (:mod:`cosim.teleop.paper_comparison`) and the paper's panels
(:mod:`cosim.teleop.report_panels`); and its sweep headline figures
(:mod:`cosim.teleop.headline`). It also adds the diagram's ``paper:`` section
(:mod:`cosim.teleop.paper_section`).
"""

from __future__ import annotations

from cosim.blocks.registry import register_block
from cosim.diagram.schema import register_section
from cosim.report import BlockReport, register_block_report
from cosim.sweep.headline import register_block_headlines
from cosim.teleop.controller import LeeLiController
from cosim.teleop.headline import CONTROLLER_HEADLINES
from cosim.teleop.paper_comparison import comparison_sections, paper_comparison
from cosim.teleop.paper_section import PAPER_SECTION
from cosim.teleop.report_panels import controller_panels

#: What a report of a run with a LeeLiController block shows of it.
CONTROLLER_REPORT = BlockReport(analyse=paper_comparison, sections=comparison_sections,
                                panels=controller_panels)


def register() -> None:
    """Register the application's extensions (idempotent)."""
    register_block(LeeLiController)
    register_block_report(LeeLiController.type_name, CONTROLLER_REPORT)
    register_block_headlines(LeeLiController.type_name, CONTROLLER_HEADLINES)
    register_section("paper", PAPER_SECTION)
