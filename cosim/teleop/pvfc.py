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

The kernels (:mod:`cosim.kernel`) work on tuples (:mod:`cosim.teleop.linalg2`):
:func:`field_entries`, :func:`normalise`, :func:`pvfc_entries`. The locked
inertia M_L(q1, q2) the field is normalised with is then a number the caller
computes; :func:`normalised_field` and :func:`pvfc_torque` are the Python faces
that take it as a function ``locked_inertia(q1, q2) -> (2, 2) array``.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.kernel import kernel
from cosim.teleop.linalg2 import matvec, quad


@kernel
def paper_field_entries(qL1, qL2, rate, q2_target, gain):
    """The field of Section VI at q_L: the proximal joint turns at ``rate`` [rad/s] while
    the distal joint is drawn to ``q2_target`` [rad] (relative angle) with ``gain`` [1/s]."""
    return rate, -gain * (qL2 - q2_target)


@kernel
def field_entries(q1, q2, blend, rate, q2_target, gain):
    """Vbar_L at q_L = blend q1 + (1 - blend) q2 (q1, q2 pairs) [rad/s]."""
    return paper_field_entries(blend * q1[0] + (1.0 - blend) * q2[0],
                               blend * q1[1] + (1.0 - blend) * q2[1], rate, q2_target, gain)


@kernel
def normalise(field, M_L, E_V):
    """V_L = field scaled to kinetic energy E_V [J] with the locked inertia M_L (42)."""
    energy = 0.5 * quad(field, M_L, field)
    if energy <= 0.0:
        return 0.0, 0.0
    xi = math.sqrt(E_V / energy)
    return xi * field[0], xi * field[1]


@kernel
def pvfc_entries(V, V_dot, v_L, M_L, C_L, E_V, sigma):
    """(G + sigma R) v_L [N m] from the field V_L, its rate dV_L/dt and the locked terms."""
    P = matvec(M_L, V)
    p = matvec(M_L, v_L)
    a = matvec(M_L, V_dot)
    b = matvec(C_L, V)
    w = (a[0] + b[0], a[1] + b[1])
    den = 2.0 * E_V
    G = ((w[0] * P[0] - P[0] * w[0]) / den, (w[0] * P[1] - P[0] * w[1]) / den,
         (w[1] * P[0] - P[1] * w[0]) / den, (w[1] * P[1] - P[1] * w[1]) / den)
    R = (P[0] * p[0] - p[0] * P[0], P[0] * p[1] - p[0] * P[1],
         P[1] * p[0] - p[1] * P[0], P[1] * p[1] - p[1] * P[1])
    K = (G[0] + sigma * R[0], G[1] + sigma * R[1], G[2] + sigma * R[2], G[3] + sigma * R[3])
    return matvec(K, v_L)


def _pair(v) -> tuple:
    return (float(v[0]), float(v[1]))


def _entries(A) -> tuple:
    A = np.asarray(A, dtype=float)
    return (float(A[0, 0]), float(A[0, 1]), float(A[1, 0]), float(A[1, 1]))


def paper_field(q_L: np.ndarray, rate: float, q2_target: float, gain: float) -> np.ndarray:
    """The field of Section VI: the proximal joint turns at ``rate`` [rad/s] while the
    distal joint is drawn to ``q2_target`` [rad] (relative angle) with ``gain`` [1/s]."""
    return np.array(paper_field_entries(q_L[0], q_L[1], rate, q2_target, gain), dtype=float)


def normalised_field(q1, q2, blend, locked_inertia, rate, q2_target, gain, E_V):
    """V_L(q) [rad/s] of eq. (41)-(42): the lifted field scaled to kinetic energy E_V [J]."""
    field = field_entries(_pair(q1), _pair(q2), float(blend), float(rate), float(q2_target),
                          float(gain))
    M_L = _entries(locked_inertia(q1, q2))
    return np.array(normalise(field, M_L, float(E_V)))


def pvfc_torque(q1, q2, qd1, qd2, v_L, M_L, C_L, blend, locked_inertia, rate, q2_target,
                gain, E_V, sigma, dt_probe=1e-6) -> np.ndarray:
    """The PVFC torque (G + sigma R) v_L on the locked system [N m].

    dV_L/dt is taken along the current motion by a central difference over
    ``dt_probe`` seconds; its accuracy affects guidance only, never passivity
    (G is skew for any w).
    """
    q1, q2, qd1, qd2 = (np.asarray(v, dtype=float) for v in (q1, q2, qd1, qd2))
    field = (blend, locked_inertia, rate, q2_target, gain, E_V)
    V = normalised_field(q1, q2, *field)
    ahead = normalised_field(q1 + dt_probe * qd1, q2 + dt_probe * qd2, *field)
    behind = normalised_field(q1 - dt_probe * qd1, q2 - dt_probe * qd2, *field)
    V_dot = (ahead - behind) / (2.0 * dt_probe)
    return np.array(pvfc_entries(_pair(V), _pair(V_dot), _pair(v_L), _entries(M_L),
                                 _entries(C_L), float(E_V), float(sigma)))
