"""The flagship controller is passive against the energy the plants actually receive.

Its flywheels are charged (``flywheel: delivered``, the default) with the energy the
held torques delivered, rho tau_k . dq1 + tau_k . dq2 over each period, which is what
the robot FMUs integrate inside their steps (E_actuator, RK4 on the same held
torque). Checked here against those FMU integrals, never against the controller's
own ledger, on the runs where the old sampled ledger fell short.
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from tests.conftest import ROOT

EXPERIMENTS = ROOT / "experiments"
RATIO = 4            # the controller's period over the plants' step (2 ms / 0.5 ms)


def run(name: str, flywheel: str | None = None):
    overrides = {"blocks.controller.parameters.flywheel": flywheel} if flywheel else {}
    result = cosim.load(EXPERIMENTS / name, overrides).run()
    assert result.status == "ok", result.error
    return result


def plants_minus_ledger(result) -> np.ndarray:
    """At every controller sample: what the plants received from the controller, rho
    E_actuator(master) + E_actuator(slave), minus what its storage paid (the fall of
    kappa_c less its dissipation) [J]."""
    rho = result.parameters["controller"].get("rho", 15.0)
    received = rho * (result["master.E_actuator"] - result["master.E_actuator"][0]) \
        + (result["slave.E_actuator"] - result["slave.E_actuator"][0])
    kappa, dissipated = result["controller.kappa_c"], result["controller.D_controller"]
    paid = kappa[0] - kappa - dissipated
    return (received - paid)[::RATIO]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["contact_delay_35ms.yaml", "contact_delay_350ms.yaml",
                                  "contact_delay_35ms_aggressive.yaml"])
def test_the_ledger_is_the_plants_exact_energy_and_both_passivity_checks_hold(name):
    result = run(name)
    assert result.parameters["controller"].get("flywheel", "delivered") == "delivered"
    assert np.max(np.abs(plants_minus_ledger(result))) < 1e-9
    assert np.max(result["controller.overdraft"]) < 1e-9    # no flywheel overdrawn
    audit = result.audit()
    for group in ("teleoperator", "controller"):     # (3) and (64), from E_actuator
        check = audit["groups"][group]["checks"]["passivity"]
        assert check["status"] == "passed", (group, check["margin_J"])
    # The controller accounts for what its holds deliver: nothing created at its bonds.
    for bond in ("master_control", "slave_control"):
        coupling = audit["bonds"][bond]["checks"]["coupling"]
        assert coupling["evidence"]["impedance"]["view"] == "exact"
        assert abs(coupling["created_J"]) < 1e-9
        assert coupling["status"] == "passed"


@pytest.mark.slow
def test_the_sampled_ledger_falls_short_of_what_the_plants_received():
    """flywheel: ledger (the option kept for the comparison) charges T tau_k . qd_k: on
    the 35 ms run the plants receive about 0.11 J (rho-weighted) it never paid, the
    energy the zero-order hold creates at the control bonds."""
    result = run("contact_delay_35ms.yaml", "ledger")
    gap = plants_minus_ledger(result)
    assert 0.05 < gap[-1] < 0.2
    created = sum(result.audit()["bonds"][b]["residual_J"] * w
                  for b, w in (("master_control", 15.0), ("slave_control", 1.0)))
    assert gap[-1] == pytest.approx(created, rel=1e-6)
