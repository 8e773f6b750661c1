"""The region C constants of cosim.teleop.tuning hold on sampled states.

The inequalities (34) dV/dt <= -gamma V and (77) V >= delta_v^2 |qE_dot|^2 are checked
on 200 000 random shape states with V written out as the controller evaluates it and
dV/dt taken along the shape dynamics M_E qE'' = -Kv qE' - Kp qE by a central
difference (exact for a quadratic V), not from the matrices the derivation uses.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.teleop import tuning

RHO = 15.0
MASTER = (0.0889, 0.0072, 0.0113, 0.14, 0.14)
SLAVE = (3.74, 0.2095, 0.286, 0.38, 0.36)
CONTACT_POSE = (0.343, 1.145)            # [rad], both robots (contact_static.yaml)


@pytest.fixture(scope="module")
def shape():
    """M_E at the contact pose and the experiments' gains (5 / 10 Hz, zeta 1 per joint)."""
    M_E = tuning.shape_inertia(CONTACT_POSE, CONTACT_POSE, RHO, MASTER, SLAVE)
    Kp, Kv = tuning.coordination_gains(M_E, [5.0, 10.0], 1.0)
    return M_E, Kp, Kv


def lyapunov(M_E, Kp, Kv, eps, qE, qEd):
    """V of (31), as the controller's region C evaluates it [J], per state."""
    return (0.5 * np.einsum("ni,ij,nj->n", qEd, M_E, qEd)
            + 0.5 * ((Kp + eps * Kv) * qE * qE).sum(axis=1)
            + eps * np.einsum("ni,ij,nj->n", qE, M_E, qEd))


def sampled_rates(M_E, Kp, Kv, eps, n=200_000, seed=34):
    """(V, dV/dt, |qE_dot|^2) on n random states."""
    rng = np.random.default_rng(seed)
    qE = rng.normal(size=(n, 2)) * rng.lognormal(0.0, 2.0, (n, 1))
    qEd = rng.normal(size=(n, 2)) * rng.lognormal(0.0, 2.0, (n, 1)) * 20.0
    qEdd = np.linalg.solve(M_E, (-(Kv * qEd) - (Kp * qE)).T).T
    d = 1e-7
    ahead = lyapunov(M_E, Kp, Kv, eps, qE + d * qEd, qEd + d * qEdd)
    behind = lyapunov(M_E, Kp, Kv, eps, qE - d * qEd, qEd - d * qEdd)
    return lyapunov(M_E, Kp, Kv, eps, qE, qEd), (ahead - behind) / (2 * d), \
        (qEd * qEd).sum(axis=1)


def test_gamma_and_delta_v_hold_and_are_tight_on_sampled_states(shape):
    M_E, Kp, Kv = shape
    c = tuning.region_c_constants(M_E, Kp, Kv)
    V, V_dot, speed2 = sampled_rates(M_E, Kp, Kv, c["epsilon"])
    assert np.all(V > 0.0)
    rate = -V_dot / V
    assert rate.min() >= c["gamma"] * (1.0 - 1e-6)          # (34) at every state
    assert rate.min() <= c["gamma"] * 1.02                   # and gamma is the inf
    ratio = V / speed2
    assert ratio.min() >= c["delta_v"] ** 2 * (1.0 - 1e-9)   # (77)
    assert ratio.min() <= c["delta_v"] ** 2 * 1.02


def test_epsilon_is_the_one_that_makes_gamma_largest(shape):
    M_E, Kp, Kv = shape
    best = tuning.region_c_constants(M_E, Kp, Kv)
    for eps in np.linspace(0.05, 0.999, 40) * best["epsilon"] * 1.9:
        other = tuning.region_c_constants(M_E, Kp, Kv, eps)
        assert other["gamma"] <= best["gamma"] * (1.0 + 1e-9)


def test_the_old_half_decay_rate_is_not_a_rate_of_the_lyapunov_function(shape):
    """gamma = half the slowest decoupled decay rate (15.708 1/s) with epsilon = gamma / 2
    (the constants the experiments had): dV/dt <= -gamma V fails on sampled states."""
    M_E, Kp, Kv = shape
    old_gamma = 0.5 * min(Kv / (2.0 * np.diag(M_E)))
    V, V_dot, _ = sampled_rates(M_E, Kp, Kv, old_gamma / 2)
    assert old_gamma == pytest.approx(15.708, rel=2e-3)
    assert (-V_dot / V).min() < 0.7 * old_gamma
    exact = tuning.region_c_constants(M_E, Kp, Kv, old_gamma / 2)["gamma"]
    assert exact == pytest.approx(10.42, rel=5e-3)


def test_the_decoupled_tuning_is_not_critically_damped_when_coupled(shape):
    """5 Hz and 10 Hz with zeta 1 per joint alone give, coupled through M_E, a real
    pole near 4 Hz, a pair near 6 Hz with zeta 0.89 and a real pole near 21 Hz."""
    M_E, Kp, Kv = shape
    poles = tuning.shape_poles(M_E, Kp, Kv)
    frequencies = [f for f, _ in poles]
    np.testing.assert_allclose(frequencies, [3.95, 5.96, 21.4], rtol=0.01)
    assert poles[1][1] == pytest.approx(0.89, abs=0.01)
    # an independent check: each pole solves det(M_E s^2 + Kv s + Kp) = 0
    for f, zeta in poles:
        w = 2 * np.pi * f
        s = complex(-zeta * w, w * np.sqrt(max(1 - zeta ** 2, 0.0)))
        det = np.linalg.det(M_E * s * s + np.diag(Kv) * s + np.diag(Kp))
        assert abs(det) < 1e-6 * abs(np.linalg.det(M_E)) * abs(s) ** 4
