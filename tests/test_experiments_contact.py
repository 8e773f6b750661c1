"""The paper's contact experiments (Section VI, Figs. 7-9), measured from their YAML files."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from .conftest import ROOT

_spec = importlib.util.spec_from_file_location("measure", ROOT / "experiments" / "measure.py")
measure = importlib.util.module_from_spec(_spec)
sys.modules["measure"] = measure  # dataclasses look their module up
_spec.loader.exec_module(measure)


def figures(name: str):
    return measure.contact_figures(measure.run(name), delay_at=measure.DELAY_AT.get(name),
                                   release=measure.RELEASE.get(name, 9.5))


@pytest.fixture(scope="module")
def static():
    return figures("contact_static")


def test_static_contact_with_accurate_sensing_coordinates_and_scales_force(static):
    assert static.qE_max_deg < 0.2
    assert static.force_ratio == pytest.approx(static.predicted_ratio, rel=0.03)
    assert static.passed


@pytest.mark.parametrize("name", ["contact_delay_35ms", "contact_delay_350ms"])
def test_a_sensing_delay_destabilises_the_contact_until_the_flywheels_stop_funding_it(name):
    fig = figures(name)
    assert fig.spread_after_N > 1.5 * fig.spread_before_N     # it oscillates
    assert fig.drained_s is not None and fig.drained_s > 3.5  # the locked flywheel drains
    assert fig.spread_end_N < 0.1 * fig.spread_after_N        # and the oscillation dies
    assert fig.passed                                         # never below -storage
    assert all(m > 0 for m in fig.margins_J.values())


@pytest.mark.parametrize("name", ["model_uncertainty", "model_uncertainty_delay_35ms"])
def test_model_uncertainty_keeps_the_teleoperator_passive(name, static):
    fig = figures(name)
    assert fig.passed and all(m > 0 for m in fig.margins_J.values())
    if name == "model_uncertainty":  # coordination still tight, force scaling near
        assert fig.qE_max_deg < 0.2
        assert fig.force_ratio == pytest.approx(fig.predicted_ratio, rel=0.03)


def test_without_the_passive_implementation_the_controller_generates_energy():
    fig = figures("no_passive_implementation")
    assert not fig.passed
    assert fig.generated_over_storage > 3.0   # many times its initial storage
