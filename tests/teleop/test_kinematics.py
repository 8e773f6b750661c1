"""Planar two-link kinematics and dynamics terms, against finite differences and geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.teleop import kinematics as kin

MASTER = {"a": 0.0889, "b": 0.0072, "d": 0.0113, "l1": 0.14, "l2": 0.14}
SLAVE = {"a": 3.74, "b": 0.2095, "d": 0.286, "l1": 0.38, "l2": 0.36}
ROBOTS = pytest.mark.parametrize("robot", [MASTER, SLAVE], ids=["master", "slave"])

angle = st.floats(-math.pi, math.pi, allow_nan=False)
rate = st.floats(-5.0, 5.0, allow_nan=False)


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_forward_at_known_poses():
    np.testing.assert_allclose(kin.forward(np.array([0.0, 0.0]), 0.38, 0.36), [0.74, 0.0])
    np.testing.assert_allclose(kin.forward(np.array([math.pi / 2, 0.0]), 0.38, 0.36),
                               [0.0, 0.74], atol=1e-15)
    np.testing.assert_allclose(kin.forward(np.array([0.0, math.pi / 2]), 0.38, 0.36),
                               [0.38, 0.36], atol=1e-15)
    out = np.empty(2)
    assert kin.forward(np.array([0.3, 0.4]), 1.0, 1.0, out) is out


@ROBOTS
@settings(max_examples=100, deadline=None, database=None)
@given(q1=angle, q2=angle)
def test_jacobian_equals_finite_differences_of_forward(robot, q1, q2):
    q = np.array([q1, q2])
    l1, l2 = robot["l1"], robot["l2"]
    eps = 1e-6
    fd = np.empty((2, 2))
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = eps
        fd[:, j] = (kin.forward(q + dq, l1, l2) - kin.forward(q - dq, l1, l2)) / (2 * eps)
    np.testing.assert_allclose(kin.jacobian(q, l1, l2), fd, rtol=0, atol=1e-7)


@ROBOTS
@settings(max_examples=100, deadline=None, database=None)
@given(q1=angle, q2=st.floats(0.05, math.pi - 0.05), elbow=st.sampled_from([1.0, -1.0]))
def test_inverse_undoes_forward_on_both_elbow_branches(robot, q1, q2, elbow):
    l1, l2 = robot["l1"], robot["l2"]
    q = np.array([q1, elbow * q2])       # elbow +1: q2 > 0, elbow -1: q2 < 0
    back = kin.inverse(kin.forward(q, l1, l2), l1, l2, elbow)
    np.testing.assert_allclose(wrap(back - q), 0.0, atol=1e-9)
    # The other branch reaches the same point with the mirrored elbow.
    other = kin.inverse(kin.forward(q, l1, l2), l1, l2, -elbow)
    np.testing.assert_allclose(kin.forward(other, l1, l2), kin.forward(q, l1, l2),
                               rtol=0, atol=1e-12)
    assert other[1] == pytest.approx(-q[1], abs=1e-9)


def test_inverse_out_of_reach_raises():
    with pytest.raises(ValueError, match="out of reach"):
        kin.inverse(np.array([0.8, 0.0]), 0.38, 0.36)
    with pytest.raises(ValueError, match="out of reach"):
        kin.inverse(np.array([0.01, 0.0]), 0.38, 0.36)  # inside the inner hole |l1 - l2|


@ROBOTS
@settings(max_examples=100, deadline=None, database=None)
@given(q1=angle, q2=angle)
def test_inertia_is_symmetric_positive_definite(robot, q1, q2):
    M = kin.inertia(np.array([q1, q2]), robot["a"], robot["b"], robot["d"])
    np.testing.assert_array_equal(M, M.T)
    assert np.min(np.linalg.eigvalsh(M)) > 0.0
    # ... and depends on q2 only, as the kinetic energy of a planar arm must.
    np.testing.assert_array_equal(M, kin.inertia(np.array([0.0, q2]), robot["a"],
                                                 robot["b"], robot["d"]))


@ROBOTS
def test_inertia_is_positive_definite_over_the_whole_elbow_circle(robot):
    for q2 in np.linspace(-math.pi, math.pi, 721):
        M = kin.inertia(np.array([0.0, q2]), robot["a"], robot["b"], robot["d"])
        assert np.linalg.det(M) > 0 and M[0, 0] > 0


@ROBOTS
@settings(max_examples=100, deadline=None, database=None)
@given(q1=angle, q2=angle, qd1=rate, qd2=rate)
def test_mdot_minus_2c_is_skew_symmetric(robot, q1, q2, qd1, qd2):
    a, b, d = robot["a"], robot["b"], robot["d"]
    q, qd = np.array([q1, q2]), np.array([qd1, qd2])
    eps = 1e-6
    mdot = (kin.inertia(q + eps * qd, a, b, d) - kin.inertia(q - eps * qd, a, b, d)) / (2 * eps)
    N = mdot - 2 * kin.coriolis(q, qd, b)
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6)


@ROBOTS
@settings(max_examples=100, deadline=None, database=None)
@given(q1=angle, q2=angle, qd1=rate, qd2=rate)
def test_coriolis_vector_is_the_lagrangian_one(robot, q1, q2, qd1, qd2):
    """C(q, qd) qd = Mdot qd - 1/2 d/dq (qd^T M(q) qd), by finite differences."""
    a, b, d = robot["a"], robot["b"], robot["d"]
    q, qd = np.array([q1, q2]), np.array([qd1, qd2])
    eps = 1e-6
    mdot = (kin.inertia(q + eps * qd, a, b, d) - kin.inertia(q - eps * qd, a, b, d)) / (2 * eps)
    grad = np.empty(2)
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = eps
        grad[j] = (qd @ kin.inertia(q + dq, a, b, d) @ qd
                   - qd @ kin.inertia(q - dq, a, b, d) @ qd) / (2 * eps)
    np.testing.assert_allclose(kin.coriolis(q, qd, b) @ qd, mdot @ qd - 0.5 * grad,
                               rtol=0, atol=1e-6)
