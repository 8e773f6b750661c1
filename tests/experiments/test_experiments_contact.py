"""The paper's contact experiments (Section VI, Figs. 7-9), measured from their YAML files."""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.teleop import measure, tuning
from cosim.teleop.paper_figures import paper_figures

from ..conftest import ROOT


def run(name: str):
    """A run of experiments/NAME.yaml."""
    return cosim.load(ROOT / "experiments" / f"{name}.yaml").run()


def figures(name: str):
    return measure.contact_figures(run(name), delay_at=measure.DELAY_AT.get(name),
                                   release=measure.RELEASE[name])


@pytest.fixture(scope="module")
def static():
    return figures("contact_static")


def test_static_contact_with_accurate_sensing_coordinates_and_scales_force(static):
    assert static.qE_max_deg < 0.2
    assert static.force_ratio == pytest.approx(static.predicted_ratio, rel=0.03)
    assert static.passed


def test_a_sensing_delay_destabilises_the_contact_until_the_flywheels_stop_funding_it():
    fig = figures("contact_delay_35ms")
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


# ------------------------------------------------ the paper's claims, Figs. 7-9

SWITCH = 5.5     # the sensing delay switches on (both sensors) [s]
RELEASE = 11.5   # the hand lets go in the 35 ms runs [s]


@pytest.fixture(scope="module")
def delay35():
    return run("contact_delay_35ms")


def mean_force(r, begin: float, end: float) -> float:
    m = (r.times >= begin) & (r.times < end)
    return float(np.mean(-r["wall.F[1]"][m]))


def test_the_contact_has_settled_when_the_delay_switches_on(delay35):
    """The settling criterion of the YAML: the force's peak-to-peak over the 0.5 s before
    the switch is under 5 % of the force it holds."""
    held = mean_force(delay35, SWITCH - 0.5, SWITCH)
    assert held > 40.0
    assert measure.spread_N(delay35, SWITCH - 0.5, SWITCH) < 0.05 * held


def test_fig7_the_35ms_contact_goes_unstable_until_the_locked_flywheel_is_empty(delay35):
    r = delay35
    held = mean_force(r, SWITCH - 0.5, SWITCH)
    before = measure.spread_N(r, SWITCH - 0.5, SWITCH)
    unstable = measure.unstable_windows(r, SWITCH, RELEASE, 0.2 * held)
    assert unstable and unstable[0] < SWITCH + 2.0                 # unstable after the switch
    assert max(measure.spread_N(r, a, a + 0.5) for a in unstable) > 20 * max(before, 1.0)
    empty = measure.first_time(r, "controller.E_locked", 1e-3, SWITCH)
    assert empty is not None and SWITCH < empty < unstable[-1] + 0.5  # drains while unstable
    assert measure.spread_N(r, RELEASE - 1.0, RELEASE) < 0.05 * held  # stable again
    assert unstable[-1] + 0.5 < RELEASE - 1.0


def test_fig7_coordination_and_force_scaling_hold_with_the_feedforward_on(delay35):
    """p(t) = 1 throughout (the shape flywheel keeps funding the feedforward), |qE| under
    0.5 deg for both links after the impact transient, the final force ratio within 5 %
    of the static prediction from rho and the Jacobians."""
    r = delay35
    t = r.times
    assert np.all(r["controller.p"][t > 0.1] == 1.0)
    contact = (t > 2.5) & (t < RELEASE)
    qE = np.degrees(np.abs(measure.vec(r, "controller.qE")[contact]))
    assert np.all(qE.max(axis=0) < 0.5), qE.max(axis=0)
    k = np.flatnonzero(t < RELEASE - 0.1)[-1]
    f1, f2 = measure.vec(r, "human.F")[k], measure.vec(r, "wall.F")[k]
    predicted = measure.static_prediction(measure.vec(r, "slave.q")[k], f1)
    assert np.linalg.norm(f2) / np.linalg.norm(f1) == pytest.approx(predicted, rel=0.05)
    assert r.audit()["summary"]["passed"]


def test_fig8_milder_forcing_drains_the_flywheel_more_slowly_and_stays_unstable_longer():
    release = {"mild": 17.5, "aggressive": RELEASE}
    runs = {name: run(f"contact_delay_35ms_{name}") for name in release}
    duration, drained = {}, {}
    for name, r in runs.items():
        held = mean_force(r, SWITCH - 0.5, SWITCH)
        unstable = measure.unstable_windows(r, SWITCH, release[name], 0.2 * held)
        assert unstable, name
        duration[name] = unstable[-1] + 0.5 - unstable[0]
        drained[name] = measure.first_time(r, "controller.E_locked", 1e-3, SWITCH) - SWITCH
        assert measure.spread_N(r, release[name] - 1.0, release[name]) < 0.05 * held, name
    assert mean_force(runs["aggressive"], 5.0, 5.5) > 4 * mean_force(runs["mild"], 5.0, 5.5)
    assert duration["mild"] > 1.5 * duration["aggressive"]
    assert drained["mild"] > drained["aggressive"]


@pytest.mark.slow
def test_fig9_the_350ms_contact_goes_through_both_phases_and_stays_passive():
    """Fig. 9: the inertia scaling destabilises the contact until the locked flywheel is
    empty; the delayed feedforward keeps it unstable while it drains the shape flywheel;
    once that falls below region C's threshold p(t) stays 0 and the contact is stable
    again, with >= 2 deg of coordination error on both links. Passive throughout, from
    the plants' own integrals (the delivered flywheels)."""
    r = run("contact_delay_350ms")
    end = measure.RELEASE["contact_delay_350ms"]
    held = mean_force(r, SWITCH - 0.5, SWITCH)
    unstable = measure.unstable_windows(r, SWITCH, end, 0.2 * held)
    locked = measure.first_time(r, "controller.E_locked", 1e-3, SWITCH)
    assert unstable and locked is not None and unstable[0] < locked    # first phase
    assert unstable[-1] > locked + 5.0                                  # second phase
    t, shape, p = r.times, r["controller.E_shape"], r["controller.p"]
    during = (t > locked) & (t < unstable[-1] + 0.5)
    assert shape[during].min() < 0.1 * shape[0]                         # drained by it
    figures_ = paper_figures(r.df, run=r.run_info(), contact_end=end, after=3.0)
    off = figures_["p_final_off_s"]
    assert off is not None and locked < off < end - 5.0                 # p = 0 for good
    assert np.all(p[(t >= off) & (t < end)] == 0.0)
    assert measure.spread_N(r, end - 2.0, end) < 0.05 * held            # stable again
    assert min(figures_["qE_final_deg"]) >= 2.0                         # coordination lost
    for group in ("teleoperator", "controller"):
        assert r.audit()["groups"][group]["checks"]["passivity"]["status"] == "passed"


@pytest.mark.slow
def test_the_experiment_constants_are_their_stated_derivation(delay35):
    """contact_static.yaml's gains and region C constants follow from cosim.teleop.tuning
    at the contact pose; D_max bounds |F_E| of the 35 ms run (40); E_shape0 covers (78)
    at the largest Lyapunov value of that run."""
    r = delay35
    p = cosim_parameters()
    k = np.searchsorted(r.times, SWITCH - 0.1)
    q1, q2 = measure.vec(r, "controller.q_master")[k], measure.vec(r, "controller.q_slave")[k]
    M_E = tuning.shape_inertia(q1, q2, p["rho"], p["master_model"], p["slave_model"])
    Kp, Kv = tuning.coordination_gains(M_E, [5.0, 10.0], 1.0)
    np.testing.assert_allclose(p["Kp"], Kp, rtol=2e-3)
    np.testing.assert_allclose(p["Kv"], Kv, rtol=2e-3)
    region = tuning.region_c_constants(M_E, Kp, Kv)
    for key in ("gamma", "delta_v", "epsilon"):
        assert p[key] == pytest.approx(region[key], rel=2e-3), key
    F_E = tuning.shape_force(r.df, p["rho"], p["master_model"], p["slave_model"])
    assert F_E.max() <= p["D_max"]
    # the report says the same (its paper comparison)
    ours = paper_figures(r.df, run=r.run_info(), parameters=p)
    assert ours["F_E_max_Nm"] == pytest.approx(F_E.max()) and ours["basis"]["D_max_bounds_F_E"]
    qE, qEd = measure.vec(r, "controller.qE"), \
        measure.vec(r, "controller.qd_master") - measure.vec(r, "controller.qd_slave")
    Kp_, Kv_, eps = np.asarray(p["Kp"]), np.asarray(p["Kv"]), p["epsilon"]
    V = (0.5 * np.einsum("ni,ij,nj->n", qEd, M_E, qEd)
         + 0.5 * ((Kp_ + eps * Kv_) * qE * qE).sum(axis=1)
         + eps * np.einsum("ni,ij,nj->n", qE, M_E, qEd))
    needed = tuning.shape_flywheel_energy(p["D_max"], p["gamma"], p["delta_v"], V.max(),
                                          p["f_o"], p["flywheel_inertia"][1])
    assert p["E_shape0"] >= needed


def cosim_parameters() -> dict:
    """The controller's parameters as the contact experiments set them."""
    plan = cosim.load(ROOT / "experiments" / "contact_static.yaml").plan()
    try:
        return dict(next(b for b in plan.blocks if b.name == "controller").params)
    finally:
        plan.close()
