"""The passive decomposition and its companions, as pure mathematics (Lee & Li III-IV).

Every identity is checked numerically at random states of the paper's master and
slave (Section VI, PAPER_NOTES item 2) with rho = 15, drawn from a seeded
generator: the inertia block-diagonalisation (17), the Coriolis structure of
Proposition 2 and of (25), the kinetic energy split (26), supply preservation
(27) -- also with a wrong inertia model, since it is algebraic in S (71) --,
the zero supply of the decoupling (Corollary 1) and of PVFC (Proposition 4),
and the potential fields (36)-(38).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.teleop import kinematics
from cosim.teleop.decomposition import decompose
from cosim.teleop.potential import barrier, joint_potential
from cosim.teleop.pvfc import normalised_field, pvfc_torque

RHO = 15.0
MASTER = (0.0889, 0.0072, 0.0113)          # a, b, d [kg m^2]
SLAVE = (3.74, 0.2095, 0.286)
MASTER_LINKS = (0.14, 0.14)                # [m]
SLAVE_LINKS = (0.38, 0.36)
N_STATES = 200


def robot_terms(q, qd, model):
    a, b, d = model
    return kinematics.inertia(q, a, b, d), kinematics.coriolis(q, qd, b)


def decomposition_at(q1, qd1, q2, qd2, master=MASTER, slave=SLAVE, rho=RHO):
    M1, C1 = robot_terms(q1, qd1, master)
    M2, C2 = robot_terms(q2, qd2, slave)
    return decompose(rho, M1, M2, C1, C2, qd1, qd2)


def random_states(seed, count=N_STATES):
    """(q1, qd1, q2, qd2): any configuration, velocities up to a few rad/s."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-math.pi, math.pi, 2), rng.normal(0.0, 2.0, 2),
               rng.uniform(-math.pi, math.pi, 2), rng.normal(0.0, 2.0, 2))


def rel(a, b):
    """|a - b| / max(|a|, |b|) in the Frobenius norm."""
    scale = max(np.linalg.norm(a), np.linalg.norm(b))
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / scale if scale else 0.0


def derivative(f, x, dx, step=1e-3):
    """d/dt f(x + t dx) at t = 0, fourth-order central differences (error ~ step^4)."""
    return (-f(x + 2 * step * dx) + 8 * f(x + step * dx) - 8 * f(x - step * dx)
            + f(x - 2 * step * dx)) / (12 * step)


def locked_shape_inertias(q, master=MASTER, slave=SLAVE, rho=RHO):
    """(M_L, M_E, S_inv) at the stacked configuration q = (q1, q2)."""
    d = decomposition_at(q[:2], np.zeros(2), q[2:], np.zeros(2), master, slave, rho)
    return d.M_L, d.M_E, d.S_inv


# ----------------------------------------------------------------- (13)-(17), (26)


def test_S_inverts_and_block_diagonalises_the_inertia():
    for q1, qd1, q2, qd2 in random_states(1):
        d = decomposition_at(q1, qd1, q2, qd2)
        M1, _ = robot_terms(q1, qd1, MASTER)
        M2, _ = robot_terms(q2, qd2, SLAVE)
        np.testing.assert_allclose(d.S @ d.S_inv, np.eye(4), atol=1e-13)
        np.testing.assert_allclose(d.S_inv @ d.S, np.eye(4), atol=1e-13)
        M = np.block([[RHO * M1, np.zeros((2, 2))], [np.zeros((2, 2)), M2]])
        transformed = d.S_inv.T @ M @ d.S_inv
        expected = np.block([[d.M_L, np.zeros((2, 2))], [np.zeros((2, 2)), d.M_E]])
        assert rel(transformed, expected) < 1e-12
        # M_L is the natural inertia rho M1 + M2 (8), (17)
        assert rel(d.M_L, RHO * M1 + M2) < 1e-15
        # phi = (rho M1 + M2)^-1 M2 (14)
        assert rel((RHO * M1 + M2) @ d.phi, M2) < 1e-13
        for block in (d.M_L, d.M_E):
            assert np.abs(block - block.T).max() <= 1e-13 * np.abs(block).max()
            assert np.linalg.eigvalsh(0.5 * (block + block.T)).min() > 0.0


def test_velocities_are_the_weighted_mean_and_the_coordination_error_rate():
    for q1, qd1, q2, qd2 in random_states(2, 50):
        d = decomposition_at(q1, qd1, q2, qd2)
        M1, _ = robot_terms(q1, qd1, MASTER)
        M2, _ = robot_terms(q2, qd2, SLAVE)
        assert rel(d.v_L, np.linalg.solve(RHO * M1 + M2, RHO * M1 @ qd1 + M2 @ qd2)) < 1e-12
        np.testing.assert_allclose(d.qE_dot, qd1 - qd2, rtol=0, atol=1e-14)
        back = d.S_inv @ np.concatenate([d.v_L, d.qE_dot])
        assert rel(back, np.concatenate([qd1, qd2])) < 1e-13
    # coordinated: v_L = qd1 = qd2
    q1, qd = np.array([0.3, 1.2]), np.array([0.7, -0.4])
    d = decomposition_at(q1, qd, q1 + 0.1, qd)
    np.testing.assert_allclose(d.v_L, qd, rtol=1e-13)
    np.testing.assert_array_equal(d.qE_dot, np.zeros(2))


def test_kinetic_energy_splits_into_locked_and_shape_energy():
    for q1, qd1, q2, qd2 in random_states(3):
        d = decomposition_at(q1, qd1, q2, qd2)
        M1, _ = robot_terms(q1, qd1, MASTER)
        M2, _ = robot_terms(q2, qd2, SLAVE)
        scaled = 0.5 * RHO * qd1 @ M1 @ qd1 + 0.5 * qd2 @ M2 @ qd2           # (5)
        split = 0.5 * d.v_L @ d.M_L @ d.v_L + 0.5 * d.qE_dot @ d.M_E @ d.qE_dot  # (26)
        assert abs(scaled - split) <= 1e-12 * scaled


# -------------------------------------------------------------- (22)-(25), Prop. 2


def test_locked_and_shape_coriolis_make_mdot_minus_2c_skew():
    worst = 0.0
    for q1, qd1, q2, qd2 in random_states(4):
        d = decomposition_at(q1, qd1, q2, qd2)
        q, qd = np.concatenate([q1, q2]), np.concatenate([qd1, qd2])
        Md_L = derivative(lambda x: locked_shape_inertias(x)[0], q, qd)
        Md_E = derivative(lambda x: locked_shape_inertias(x)[1], q, qd)
        for Md, C in ((Md_L, d.C_L), (Md_E, d.C_E)):
            N = Md - 2.0 * C
            scale = np.abs(Md).max() + 2.0 * np.abs(C).max()
            worst = max(worst, np.abs(N + N.T).max() / scale)
        # C_L = rho C1 + C2 (10)
        _, C1 = robot_terms(q1, qd1, MASTER)
        _, C2 = robot_terms(q2, qd2, SLAVE)
        assert rel(d.C_L, RHO * C1 + C2) < 1e-15
    assert worst < 1e-8


def test_coupling_coriolis_blocks_are_antisymmetric_partners():
    for q1, qd1, q2, qd2 in random_states(5):
        d = decomposition_at(q1, qd1, q2, qd2)
        scale = max(np.abs(d.C_LE).max(), np.abs(d.C_EL).max())
        assert np.abs(d.C_LE + d.C_EL.T).max() <= 1e-12 * scale


def test_coriolis_blocks_follow_definition_25():
    """[[C_L, C_LE], [C_EL, C_E]] = S^-T M d/dt(S^-1) + S^-T C S^-1, d/dt numerically."""
    worst = 0.0
    for q1, qd1, q2, qd2 in random_states(6):
        d = decomposition_at(q1, qd1, q2, qd2)
        M1, C1 = robot_terms(q1, qd1, MASTER)
        M2, C2 = robot_terms(q2, qd2, SLAVE)
        z = np.zeros((2, 2))
        M = np.block([[RHO * M1, z], [z, M2]])
        C = np.block([[RHO * C1, z], [z, C2]])
        q, qd = np.concatenate([q1, q2]), np.concatenate([qd1, qd2])
        dS_inv = derivative(lambda x: locked_shape_inertias(x)[2], q, qd)
        expected = d.S_inv.T @ M @ dS_inv + d.S_inv.T @ C @ d.S_inv
        got = np.block([[d.C_L, d.C_LE], [d.C_EL, d.C_E]])
        worst = max(worst, np.abs(got - expected).max() / np.abs(expected).max())
    assert worst < 1e-8


# --------------------------------------------------------------- (27), (71), Cor. 1

WRONG_MODELS = [
    pytest.param(MASTER, SLAVE, id="accurate"),
    pytest.param(tuple(1.2 * v for v in MASTER), tuple(0.8 * v for v in SLAVE),
                 id="master+20%-slave-20%"),
    pytest.param(tuple(0.8 * v for v in MASTER), tuple(1.2 * v for v in SLAVE),
                 id="master-20%-slave+20%"),
]


@pytest.mark.parametrize("master, slave", WRONG_MODELS)
def test_supply_rates_are_preserved_even_with_a_wrong_model(master, slave):
    rng = np.random.default_rng(7)
    for q1, qd1, q2, qd2 in random_states(8):
        # the controller's (possibly wrong) decomposition, the robots' true velocities
        d = decomposition_at(q1, qd1, q2, qd2, master, slave)
        T_L, T_E = rng.normal(0.0, 5.0, 2), rng.normal(0.0, 5.0, 2)
        T1, T2 = d.joint_torques(T_L, T_E)
        joint = RHO * T1 @ qd1 + T2 @ qd2
        split = T_L @ d.v_L + T_E @ d.qE_dot
        scale = RHO * np.abs(T1) @ np.abs(qd1) + np.abs(T2) @ np.abs(qd2)
        assert abs(joint - split) <= 1e-12 * scale
        # and back: the split of those joint torques is (T_L, T_E) again (19)
        back = d.S_inv.T @ np.concatenate([RHO * T1, T2])
        assert rel(back, np.concatenate([T_L, T_E])) < 1e-12
        F1, F2 = rng.normal(0.0, 3.0, 2), rng.normal(0.0, 30.0, 2)
        F_L, F_E = d.split_forces(F1, F2)
        joint = RHO * F1 @ qd1 + F2 @ qd2
        split = F_L @ d.v_L + F_E @ d.qE_dot
        scale = RHO * np.abs(F1) @ np.abs(qd1) + np.abs(F2) @ np.abs(qd2)
        assert abs(joint - split) <= 1e-12 * scale
        assert rel(F_L, RHO * F1 + F2) < 1e-15


def test_decoupling_control_supplies_nothing():
    """Corollary 1: T_dL = C_LE qE_dot, T_dE = C_EL v_L have zero supply."""
    for q1, qd1, q2, qd2 in random_states(9):
        d = decomposition_at(q1, qd1, q2, qd2)
        T_dL, T_dE = d.C_LE @ d.qE_dot, d.C_EL @ d.v_L
        supply = T_dL @ d.v_L + T_dE @ d.qE_dot
        scale = np.abs(T_dL) @ np.abs(d.v_L) + np.abs(T_dE) @ np.abs(d.qE_dot)
        assert scale > 0
        assert abs(supply) <= 1e-12 * scale
        # also in joint space, through the torques the controller would apply
        T1, T2 = d.joint_torques(T_dL, T_dE)
        assert abs(RHO * T1 @ qd1 + T2 @ qd2) <= 1e-12 * scale


# ------------------------------------------------------------------ PVFC (41)-(47)


def locked_inertia(q1, q2):
    return RHO * kinematics.inertia(q1, *MASTER) + kinematics.inertia(q2, *SLAVE)


def test_pvfc_supplies_nothing():
    """Proposition 4 item 1: (G + sigma R) v_L . v_L = 0 for any state and sigma."""
    rng = np.random.default_rng(10)
    for q1, qd1, q2, qd2 in random_states(11):
        d = decomposition_at(q1, qd1, q2, qd2)
        sigma = rng.uniform(-10.0, 10.0)
        E_V = rng.uniform(0.1, 2.0)
        T = pvfc_torque(q1, q2, qd1, qd2, d.v_L, d.M_L, d.C_L, 0.5, locked_inertia,
                        1.0, -math.pi / 2, 2.0, E_V, sigma)
        assert np.linalg.norm(T) > 0
        assert abs(T @ d.v_L) <= 1e-12 * np.linalg.norm(T) * np.linalg.norm(d.v_L)


def test_the_normalised_field_has_the_energy_level_E_V():
    for q1, _, q2, _ in random_states(12, 50):
        V = normalised_field(q1, q2, 0.5, locked_inertia, 1.0, -math.pi / 2, 2.0, 0.7)
        assert 0.5 * V @ locked_inertia(q1, q2) @ V == pytest.approx(0.7, rel=1e-12)


def test_pvfc_keeps_the_field_flow_and_turns_v_L_toward_it():
    """On v_L = V_L the PVFC torque is the one that keeps it there (G V_L = w, R V_L = 0);
    for sigma > 0 the R term turns v_L toward +V_L: V_L^T (sigma R v_L) =
    sigma ((V^T M V)(v^T M v) - (V^T M v)^2) >= 0."""
    rng = np.random.default_rng(13)
    field = (0.5, locked_inertia, 1.0, -math.pi / 2, 2.0, 0.5)
    for q1, qd1, q2, qd2 in random_states(14, 50):
        V = normalised_field(q1, q2, *field)
        M_L = locked_inertia(q1, q2)
        C_L = RHO * kinematics.coriolis(q1, V, MASTER[1]) + kinematics.coriolis(q2, V, SLAVE[1])
        T = pvfc_torque(q1, q2, V, V, V, M_L, C_L, *field, 3.0)
        V_dot = derivative(lambda x: normalised_field(x[:2], x[2:], *field),
                           np.concatenate([q1, q2]), np.concatenate([V, V]), step=1e-4)
        w = M_L @ V_dot + C_L @ V
        assert rel(T, w) < 1e-6     # the central difference over dt_probe limits the match
        d = decomposition_at(q1, qd1, q2, qd2)
        sigma = rng.uniform(0.5, 5.0)
        args = (q1, q2, qd1, qd2, d.v_L, d.M_L, d.C_L, *field)
        R_v = pvfc_torque(*args, sigma) - pvfc_torque(*args, 0.0)
        V = normalised_field(q1, q2, *field)
        scale = sigma * (V @ d.M_L @ V) * (d.v_L @ d.M_L @ d.v_L)
        expected = scale - sigma * (V @ d.M_L @ d.v_L) ** 2
        assert expected >= -1e-12 * scale
        assert abs(V @ R_v - expected) <= 1e-10 * scale


# ---------------------------------------------------------- potentials (36)-(38)


def test_potential_gradient_matches_finite_differences():
    rng = np.random.default_rng(15)
    checked = 0
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 2)
        center = rng.uniform(-0.3, 0.3, 2)
        radii = rng.uniform(0.05, 0.3, 2)
        k = rng.uniform(10.0, 5000.0)
        value, grad = joint_potential(q, SLAVE_LINKS, center, radii, k)
        if value == 0.0:
            np.testing.assert_array_equal(grad, np.zeros(2))
            continue
        step = 1e-6
        fd = np.array([(joint_potential(q + step * e, SLAVE_LINKS, center, radii, k)[0]
                        - joint_potential(q - step * e, SLAVE_LINKS, center, radii, k)[0])
                       / (2 * step) for e in np.eye(2)])
        assert np.abs(fd - grad).max() <= 1e-6 * max(np.abs(grad).max(), 1e-3)
        checked += 1
    assert checked > 50


def test_potential_is_zero_inside_the_region_and_when_switched_off():
    rng = np.random.default_rng(16)
    center, radii = np.array([0.1, 0.5]), np.array([0.2, 0.1])
    for _ in range(200):
        r, angle = math.sqrt(rng.uniform(0.0, 1.0)), rng.uniform(0.0, 2 * math.pi)
        p = center + 0.999 * r * radii * np.array([math.cos(angle), math.sin(angle)])
        value, grad = barrier(p, center, radii, 1000.0)
        assert value == 0.0 and np.all(grad == 0.0)
        q = kinematics.inverse(p, *SLAVE_LINKS)                  # all within reach
        value, grad = joint_potential(q, SLAVE_LINKS, center, radii, 1000.0)
        assert value == 0.0 and np.all(grad == 0.0)
        outside = center + 3.0 * radii * np.array([math.cos(angle), math.sin(angle)])
        value, grad = barrier(outside, center, radii, 0.0)          # stiffness 0: off
        assert value == 0.0 and np.all(grad == 0.0)
        assert barrier(outside, center, radii, 1000.0)[0] > 0.0


def test_circle_barrier_is_a_spring_at_the_edge():
    rng = np.random.default_rng(17)
    center, R, k = np.array([0.2, 0.4]), 0.08, 2500.0
    for _ in range(100):
        distance = rng.uniform(0.0, 0.2)
        angle = rng.uniform(0.0, 2 * math.pi)
        direction = np.array([math.cos(angle), math.sin(angle)])
        value, grad = barrier(center + (R + distance) * direction, center, (R, R), k)
        assert value == pytest.approx(0.5 * k * distance ** 2, rel=1e-10, abs=1e-15)
        np.testing.assert_allclose(grad, k * distance * direction, rtol=1e-9, atol=1e-12)
