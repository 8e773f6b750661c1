"""Kinematics of the planar two-link arm, shared by every block that needs it.

Joint angles q = (q1, q2) [rad] (q2 relative to link 1), link lengths l1, l2 [m].
The robot FMU (fmus/planar2link) implements the same formulas in C.
"""

from __future__ import annotations

import math

import numpy as np


def forward(q: np.ndarray, l1: float, l2: float, out: np.ndarray | None = None) -> np.ndarray:
    """Tip position p = (l1 c1 + l2 c12, l1 s1 + l2 s12) [m]."""
    out = np.empty(2) if out is None else out
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    out[0] = l1 * c1 + l2 * c12
    out[1] = l1 * s1 + l2 * s12
    return out


def jacobian(q: np.ndarray, l1: float, l2: float, out: np.ndarray | None = None) -> np.ndarray:
    """J = dp/dq [m/rad], so that the tip velocity is J qdot and joint torque J^T F."""
    out = np.empty((2, 2)) if out is None else out
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    out[0, 0] = -l1 * s1 - l2 * s12
    out[0, 1] = -l2 * s12
    out[1, 0] = l1 * c1 + l2 * c12
    out[1, 1] = l2 * c12
    return out


def inertia(q: np.ndarray, a: float, b: float, d: float,
            out: np.ndarray | None = None) -> np.ndarray:
    """M(q) = [[a + 2 b c2, d + b c2], [d + b c2, d]] [kg m^2]."""
    out = np.empty((2, 2)) if out is None else out
    c2 = math.cos(q[1])
    out[0, 0] = a + 2.0 * b * c2
    out[0, 1] = out[1, 0] = d + b * c2
    out[1, 1] = d
    return out


def coriolis(q: np.ndarray, qd: np.ndarray, b: float,
             out: np.ndarray | None = None) -> np.ndarray:
    """C(q, qd) from the Christoffel symbols, h = -b sin q2, so that Mdot - 2C is skew."""
    out = np.empty((2, 2)) if out is None else out
    h = -b * math.sin(q[1])
    out[0, 0] = h * qd[1]
    out[0, 1] = h * (qd[0] + qd[1])
    out[1, 0] = -h * qd[0]
    out[1, 1] = 0.0
    return out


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
