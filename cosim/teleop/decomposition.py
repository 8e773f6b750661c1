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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
        n = T_L.shape[0]
        scaled = self.S.T @ np.concatenate([T_L, T_E])
        return scaled[:n] / self.rho, scaled[n:]

    def split_forces(self, F1: np.ndarray, F2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F_L, F_E) = S^-T (rho F1; F2) = (rho F1 + F2, phi^T (rho F1 + F2) - F2) (19)."""
        F_L = self.rho * F1 + F2
        return F_L, self.phi.T @ F_L - F2


def decompose(rho: float, M1: np.ndarray, M2: np.ndarray, C1: np.ndarray, C2: np.ndarray,
              qd1: np.ndarray, qd2: np.ndarray) -> Decomposition:
    """Decompose at one instant.

    Parameters
    ----------
    rho : float
        Power scaling (> 0).
    M1, M2 : (n, n) ndarray
        Inertias of master and slave [kg m^2] at their configurations.
    C1, C2 : (n, n) ndarray
        Their Coriolis matrices with Mdot_i - 2 C_i skew, so Mdot_i = C_i + C_i^T.
    qd1, qd2 : (n,) ndarray
        Joint velocities [rad/s].
    """
    n = M1.shape[0]
    eye = np.eye(n)
    M_L = rho * M1 + M2
    phi = np.linalg.solve(M_L, M2)
    S = np.block([[eye - phi, phi], [eye, -eye]])
    S_inv = np.block([[eye, phi], [eye, phi - eye]])
    # d/dt phi from M_L phi = M2:  M_L phi_dot = Mdot2 - Mdot_L phi, with Mdot = C + C^T.
    Md1, Md2 = C1 + C1.T, C2 + C2.T
    phi_dot = np.linalg.solve(M_L, Md2 - (rho * Md1 + Md2) @ phi)
    M_E = rho * phi.T @ M1 @ phi + (phi - eye).T @ M2 @ (phi - eye)
    C_L = rho * C1 + C2
    C_E = rho * phi.T @ C1 @ phi + (phi - eye).T @ C2 @ (phi - eye)
    C_LE = rho * C1 @ phi + C2 @ (phi - eye) + M_L @ phi_dot
    C_EL = rho * phi.T @ C1 + (phi - eye).T @ C2
    v = S @ np.concatenate([qd1, qd2])
    return Decomposition(rho, phi, S, S_inv, M_L, M_E, C_L, C_E, C_LE, C_EL, v[:n], v[n:])
