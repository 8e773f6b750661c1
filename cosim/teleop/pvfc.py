"""Guidance by passive velocity field control (Lee & Li, Section IV-C, eqs. (41)-(47)).

A desired velocity field Vbar_L(q_L) for the coordinated teleoperator is lifted
through q_L = A q1 + (I - A) q2, normalised to the kinetic energy level E_V,

    V_L = xi Vbar_L,  xi = sqrt(E_V / (Vbar_L^T M_L Vbar_L / 2)),

and followed by the skew-symmetric control T = (G + sigma R) v_L with

    p = M_L v_L,  P = M_L V_L,  w = M_L dV_L/dt + C_L V_L,
    G = (w P^T - P w^T) / (2 E_V),  R = P p^T - p P^T.

Because G and R are skew, the control supplies no energy (Proposition 4):
exactly zero in the sampled controller too, since it is evaluated with the
same sampled v_L.
"""

from __future__ import annotations

import math

import numpy as np


def paper_field(q_L: np.ndarray, rate: float, q2_target: float, gain: float) -> np.ndarray:
    """The field of Section VI: the proximal joint turns at ``rate`` [rad/s] while the
    distal joint is drawn to ``q2_target`` [rad] (relative angle) with ``gain`` [1/s]."""
    return np.array([rate, -gain * (q_L[1] - q2_target)])


def normalised_field(q1, q2, blend, locked_inertia, rate, q2_target, gain, E_V):
    """V_L(q) [rad/s] of eq. (41)-(42): the lifted field scaled to kinetic energy E_V [J]."""
    q_L = blend * q1 + (1.0 - blend) * q2
    field = paper_field(q_L, rate, q2_target, gain)
    M_L = locked_inertia(q1, q2)
    energy = 0.5 * field @ M_L @ field
    if energy <= 0.0:
        return np.zeros_like(field)
    return math.sqrt(E_V / energy) * field


def pvfc_torque(q1, q2, qd1, qd2, v_L, M_L, C_L, blend, locked_inertia, rate, q2_target,
                gain, E_V, sigma, dt_probe=1e-6) -> np.ndarray:
    """The PVFC torque (G + sigma R) v_L on the locked system [N m].

    dV_L/dt is taken along the current motion by a central difference over
    ``dt_probe`` seconds; its accuracy affects guidance only, never passivity
    (G is skew for any w).
    """
    V = normalised_field(q1, q2, blend, locked_inertia, rate, q2_target, gain, E_V)
    ahead = normalised_field(q1 + dt_probe * qd1, q2 + dt_probe * qd2, blend, locked_inertia,
                             rate, q2_target, gain, E_V)
    behind = normalised_field(q1 - dt_probe * qd1, q2 - dt_probe * qd2, blend,
                              locked_inertia, rate, q2_target, gain, E_V)
    V_dot = (ahead - behind) / (2.0 * dt_probe)
    P = M_L @ V
    p = M_L @ v_L
    w = M_L @ V_dot + C_L @ V
    G = (np.outer(w, P) - np.outer(P, w)) / (2.0 * E_V)
    R = np.outer(P, p) - np.outer(p, P)
    return (G + sigma * R) @ v_L
