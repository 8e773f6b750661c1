"""The figures experiments/README.md and the experiments' YAML state about the runs are
the runs' (experiments/figures.py generates each; experiments/prose.py checks it)."""

from __future__ import annotations

import importlib

import pytest

from ..conftest import ROOT


@pytest.fixture
def experiments(monkeypatch):
    """experiments/prose.py and experiments/figures.py, imported as the script does."""
    monkeypatch.syspath_prepend(str(ROOT / "experiments"))
    return importlib.import_module("prose"), importlib.import_module("figures")


DOC = """The locked flywheel drains: 1.97 J drained in 2.8 s (0.71 J/s),
empty at 8.27 s, unstable 6.76-9.98 s; the bond created -2.78e-09 J.
"""


def test_a_stated_figure_holds_within_one_unit_of_its_last_digit(experiments):
    prose, _ = experiments
    assert prose.check(DOC, "empty at 8.28 s") is None          # one unit of 0.01
    problem = prose.check(DOC, "empty at 8.29 s")                # two units: stale
    assert problem is not None and "line 2 states 8.27 (measured 8.29)" in str(problem)
    assert prose.check(DOC, "created -2.79e-09 J") is None       # within 0.01e-09
    assert prose.check(DOC, "created -2.80e-09 J") is not None


def test_the_fragment_may_wrap_and_its_words_must_match(experiments):
    prose, _ = experiments
    assert prose.check(DOC, "(0.71 J/s), empty at 8.27 s") is None      # across the break
    assert prose.check(DOC, "(0.71 J/s), full at 8.27 s") is not None  # other words
    # a range is two numbers, not a negative one
    assert prose.check(DOC, "unstable 6.76-9.98 s") is None
    assert prose.check(DOC, "unstable 6.76-9.90 s") is not None


def test_a_fragment_stated_twice_or_never_is_an_error(experiments):
    prose, _ = experiments
    twice = DOC + "empty at 8.27 s\n"
    assert "2 times" in str(prose.check(twice, "empty at 8.27 s"))
    assert "not stated" in str(prose.check(DOC, "empty at 9 s, full"))


def test_rewrite_puts_the_measured_numbers_in_and_keeps_the_wrapping(experiments):
    prose, _ = experiments
    out = prose.rewrite(DOC, "(0.75 J/s), empty at 8.31 s")
    assert "(0.75 J/s),\nempty at 8.31 s" in out
    assert out.replace("0.75", "0.71").replace("8.31", "8.27") == DOC
    yaml = "    # region C's threshold, 2 D_max / (gamma delta_v)\n    #   sqrt(V) = 1.3 sqrt(V) J\n"
    assert prose.check(yaml, "2 D_max / (gamma delta_v) sqrt(V) = 1.3 sqrt(V) J") is None


@pytest.mark.slow
def test_every_stated_figure_is_what_the_runs_measure(experiments):
    _, figures = experiments
    wrong = figures.mismatches(ROOT)
    assert not wrong, "\n".join(f"{e.document}: {p}" for e, p in wrong) + \
        "\n(python experiments/measure.py --figures --write rewrites them)"
