"""The teleoperation experiments give the same bits under both loops.

Each experiment runs long enough to pass its events (the delay switched on at
3.5 s, PVFC pushes, releases), once on the Python loop and once compiled; every
recorded sample and every port energy must be bit-identical. Compiled runs of
the same diagram structure elsewhere in the suite reuse the compiled loop.
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim

from ..conftest import ROOT

#: Experiment -> stop time [s] that covers its events.
EXPERIMENTS = {
    "contact_static": 2.0,
    "contact_delay_35ms": 6.0,
    "contact_delay_35ms_mild": 6.0,
    "contact_delay_35ms_aggressive": 6.0,
    "contact_delay_350ms": 6.0,
    "model_uncertainty": 2.0,
    "model_uncertainty_delay_35ms": 6.0,
    "no_passive_implementation": 6.0,
    "pvfc_energy": 15.0,
    "tool_rendering": 4.0,
}


def test_every_experiment_is_covered():
    names = {p.stem for p in (ROOT / "experiments").glob("*.yaml") if p.stem != "sweep_delay_eta"}
    assert names == set(EXPERIMENTS)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_the_experiment_gives_the_same_bits_under_both_loops(name):
    diagram = cosim.load(ROOT / "experiments" / f"{name}.yaml")
    slow = diagram.run(stop_time=EXPERIMENTS[name], engine="python")
    fast = diagram.run(stop_time=EXPERIMENTS[name], engine="compiled")
    assert slow.ok and fast.ok and fast.engine == "compiled"
    assert slow.columns == fast.columns and slow.data.shape == fast.data.shape
    assert np.array_equal(slow.data.view(np.uint64), fast.data.view(np.uint64))
    assert slow.port_energy == fast.port_energy
    assert slow.audit()["summary"] == fast.audit()["summary"]
