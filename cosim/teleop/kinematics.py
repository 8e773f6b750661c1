"""Kinematics of the planar two-link arm: the teleoperator's master and slave models.

Joint angles q = (q1, q2) [rad] (q2 relative to link 1), link lengths l1, l2 [m].
The robot FMU (fmus/planar2link) implements the same formulas in C.

The ``*_entries`` functions are kernels (:mod:`cosim.kernel`): they take and return
scalars (a 2x2 matrix as its four entries, row by row) and run the same, bit for
bit, interpreted and compiled. :func:`forward`, :func:`jacobian`, :func:`inertia`
and :func:`coriolis` are their array-returning Python faces.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.kernel import kernel


@kernel
def forward_entries(q1: float, q2: float, l1: float, l2: float) -> tuple[float, float]:
    """Tip position (x, y) = (l1 c1 + l2 c12, l1 s1 + l2 s12) [m]."""
    c1, s1 = math.cos(q1), math.sin(q1)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    return l1 * c1 + l2 * c12, l1 * s1 + l2 * s12


@kernel
def jacobian_entries(q1: float, q2: float, l1: float, l2: float):
    """(J11, J12, J21, J22) of J = dp/dq [m/rad]."""
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    return -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12


@kernel
def inertia_entries(q2: float, a: float, b: float, d: float):
    """(M11, M12, M21, M22) of M(q) [kg m^2]; it depends on the elbow angle q2 only."""
    c2 = math.cos(q2)
    m12 = d + b * c2
    return a + 2.0 * b * c2, m12, m12, d


@kernel
def coriolis_entries(q2: float, qd1: float, qd2: float, b: float):
    """(C11, C12, C21, C22) of C(q, qd), h = -b sin q2."""
    h = -b * math.sin(q2)
    return h * qd2, h * (qd1 + qd2), -h * qd1, 0.0


def _matrix(entries, out: np.ndarray | None) -> np.ndarray:
    out = np.empty((2, 2)) if out is None else out
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = entries
    return out


def forward(q: np.ndarray, l1: float, l2: float, out: np.ndarray | None = None) -> np.ndarray:
    """Tip position p = (l1 c1 + l2 c12, l1 s1 + l2 s12) [m]."""
    out = np.empty(2) if out is None else out
    out[0], out[1] = forward_entries(q[0], q[1], l1, l2)
    return out


def jacobian(q: np.ndarray, l1: float, l2: float, out: np.ndarray | None = None) -> np.ndarray:
    """J = dp/dq [m/rad], so that the tip velocity is J qdot and joint torque J^T F."""
    return _matrix(jacobian_entries(q[0], q[1], l1, l2), out)


def inertia(q: np.ndarray, a: float, b: float, d: float,
            out: np.ndarray | None = None) -> np.ndarray:
    """M(q) = [[a + 2 b c2, d + b c2], [d + b c2, d]] [kg m^2]."""
    return _matrix(inertia_entries(q[1], a, b, d), out)


def coriolis(q: np.ndarray, qd: np.ndarray, b: float,
             out: np.ndarray | None = None) -> np.ndarray:
    """C(q, qd) from the Christoffel symbols, h = -b sin q2, so that Mdot - 2C is skew."""
    return _matrix(coriolis_entries(q[1], qd[0], qd[1], b), out)


def inverse(p: np.ndarray, l1: float, l2: float, elbow: float = 1.0) -> np.ndarray:
    """Joint angles reaching tip position p; ``elbow`` +1 or -1 picks the branch.

    Raises
    ------
    ValueError
        If p is out of reach.
    """
    r2 = float(p[0] ** 2 + p[1] ** 2)
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"tip position {tuple(p)} is out of reach of links {l1}, {l2} m")
    q2 = elbow * math.acos(c2)
    q1 = math.atan2(p[1], p[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return np.array([q1, q2])
