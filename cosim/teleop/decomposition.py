"""Passive decomposition of a master-slave pair (Lee & Li, Section III, eqs. (13)-(25)).

With power scaling rho, M = diag(rho M1, M2) and C = diag(rho C1, C2), the map

    S = [[I - phi, phi], [I, -I]],   phi = (rho M1 + M2)^-1 M2            (13), (14)

takes the joint velocities (qd1, qd2) to the locked velocity v_L (their
inertia-weighted mean) and the shape velocity qE_dot = qd1 - qd2 (16). It
block-diagonalises the inertia, S^-T M S^-1 = diag(M_L, M_E) (17), splits the
kinetic energy (26), and preserves supply rates: (rho T1; T2) = S^T (T_L; T_E)
(19), (27). The Coriolis blocks follow from (25):

    [[C_L, C_LE], [C_EL, C_E]] = S^-T M d/dt(S^-1) + S^-T C S^-1.

Everything is computed from the controller's own model of M1, M2, C1, C2, which
may differ from the plants' (the decomposition stays supply-preserving either
way, Theorem 1).

The arms are two-link (n = 2). :func:`decompose_entries`, :func:`shape_coriolis`,
:func:`joint_torques` and :func:`split_forces` are kernels on tuples
(:mod:`cosim.teleop.linalg2`); :func:`decompose` is their Python face, returning
a :class:`Decomposition` of arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.kernel import kernel
from cosim.teleop.linalg2 import (
    EYE,
    add,
    matmul,
    matvec,
    scale,
    solve,
    sub,
    tmatmul,
    tmatvec,
    transpose,
)


@kernel
def decompose_entries(rho, M1, M2, C1, C2, qd1, qd2):
    """The decomposition at one instant, on tuples (2x2 matrices row by row).

    Returns ``(phi, M_L, M_E, C_L, C_LE, C_EL, v_L, qE_dot)``; see :func:`decompose`.
    """
    M_L = add(scale(rho, M1), M2)
    phi = solve(M_L, M2)
    phi_I = sub(phi, EYE)
    # d/dt phi from M_L phi = M2:  M_L phi_dot = Mdot2 - Mdot_L phi, with Mdot = C + C^T.
    Md1 = add(C1, transpose(C1))
    Md2 = add(C2, transpose(C2))
    phi_dot = solve(M_L, sub(Md2, matmul(add(scale(rho, Md1), Md2), phi)))
    M_E = add(scale(rho, tmatmul(phi, matmul(M1, phi))), tmatmul(phi_I, matmul(M2, phi_I)))
    C_L = add(scale(rho, C1), C2)
    C_LE = add(add(scale(rho, matmul(C1, phi)), matmul(C2, phi_I)), matmul(M_L, phi_dot))
    C_EL = add(scale(rho, tmatmul(phi, C1)), tmatmul(phi_I, C2))
    # v = S (qd1; qd2): v_L = (I - phi) qd1 + phi qd2, qE_dot = qd1 - qd2.
    a = matvec(sub(EYE, phi), qd1)
    b = matvec(phi, qd2)
    v_L = (a[0] + b[0], a[1] + b[1])
    qE_dot = (qd1[0] - qd2[0], qd1[1] - qd2[1])
    return phi, M_L, M_E, C_L, C_LE, C_EL, v_L, qE_dot


@kernel
def shape_coriolis(rho, phi, C1, C2):
    """C_E = rho phi^T C1 phi + (phi - I)^T C2 (phi - I) (22)-(25)."""
    phi_I = sub(phi, EYE)
    return add(scale(rho, tmatmul(phi, matmul(C1, phi))), tmatmul(phi_I, matmul(C2, phi_I)))


@kernel
def joint_torques(rho, phi, T_L, T_E):
    """(T1, T2) from locked and shape torques: (rho T1; T2) = S^T (T_L; T_E) (19),
    i.e. rho T1 = (I - phi)^T T_L + T_E, T2 = phi^T T_L - T_E."""
    a = tmatvec(sub(EYE, phi), T_L)
    b = tmatvec(phi, T_L)
    return ((a[0] + T_E[0]) / rho, (a[1] + T_E[1]) / rho), (b[0] - T_E[0], b[1] - T_E[1])


@kernel
def split_forces(rho, phi, F1, F2):
    """(F_L, F_E) = S^-T (rho F1; F2) = (rho F1 + F2, phi^T (rho F1 + F2) - F2) (19)."""
    F_L = (rho * F1[0] + F2[0], rho * F1[1] + F2[1])
    a = tmatvec(phi, F_L)
    return F_L, (a[0] - F2[0], a[1] - F2[1])


def _entries(A) -> tuple:
    A = np.asarray(A, dtype=float)
    return (float(A[0, 0]), float(A[0, 1]), float(A[1, 0]), float(A[1, 1]))


def _pair(v) -> tuple:
    return (float(v[0]), float(v[1]))


def _array(entries) -> np.ndarray:
    return np.array(entries, dtype=float).reshape(2, 2)


@dataclass
class Decomposition:
    """The decomposed quantities at one configuration and velocity.

    Attributes
    ----------
    phi, S, S_inv : ndarray
        (14) and (13) [phi and S are dimensionless].
    M_L, M_E : ndarray
        Locked and shape inertias (17) [kg m^2].
    C_L, C_E, C_LE, C_EL : ndarray
        Coriolis blocks (22)-(25) [kg m^2 / s].
    v_L, qE_dot : ndarray
        Locked and shape velocities (15), (16) [rad/s].
    """

    rho: float
    phi: np.ndarray
    S: np.ndarray
    S_inv: np.ndarray
    M_L: np.ndarray
    M_E: np.ndarray
    C_L: np.ndarray
    C_E: np.ndarray
    C_LE: np.ndarray
    C_EL: np.ndarray
    v_L: np.ndarray
    qE_dot: np.ndarray

    def joint_torques(self, T_L: np.ndarray, T_E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T1, T2) from locked and shape torques: (rho T1; T2) = S^T (T_L; T_E) (19)."""
        T1, T2 = joint_torques(self.rho, _entries(self.phi), _pair(T_L), _pair(T_E))
        return np.array(T1), np.array(T2)

    def split_forces(self, F1: np.ndarray, F2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F_L, F_E) = S^-T (rho F1; F2) = (rho F1 + F2, phi^T (rho F1 + F2) - F2) (19)."""
        F_L, F_E = split_forces(self.rho, _entries(self.phi), _pair(F1), _pair(F2))
        return np.array(F_L), np.array(F_E)


def decompose(rho: float, M1: np.ndarray, M2: np.ndarray, C1: np.ndarray, C2: np.ndarray,
              qd1: np.ndarray, qd2: np.ndarray) -> Decomposition:
    """Decompose at one instant.

    Parameters
    ----------
    rho : float
        Power scaling (> 0).
    M1, M2 : (2, 2) ndarray
        Inertias of master and slave [kg m^2] at their configurations.
    C1, C2 : (2, 2) ndarray
        Their Coriolis matrices with Mdot_i - 2 C_i skew, so Mdot_i = C_i + C_i^T.
    qd1, qd2 : (2,) ndarray
        Joint velocities [rad/s].
    """
    rho = float(rho)
    C1t, C2t = _entries(C1), _entries(C2)
    phi, M_L, M_E, C_L, C_LE, C_EL, v_L, qE_dot = decompose_entries(
        rho, _entries(M1), _entries(M2), C1t, C2t, _pair(qd1), _pair(qd2))
    C_E = shape_coriolis(rho, phi, C1t, C2t)
    phi = _array(phi)
    eye = np.eye(2)
    S = np.block([[eye - phi, phi], [eye, -eye]])
    S_inv = np.block([[eye, phi], [eye, phi - eye]])
    return Decomposition(rho, phi, S, S_inv, _array(M_L), _array(M_E), _array(C_L),
                         _array(C_E), _array(C_LE), _array(C_EL), np.array(v_L),
                         np.array(qE_dot))
