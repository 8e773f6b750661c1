"""The figures of the paper's guidance experiments (``experiments/tool_rendering.yaml``,
``experiments/pvfc_energy.yaml``, Section VI-A), measured on a run.

:class:`GuidanceRun` holds the arrays a guidance run is judged by (joint angles and
rates, the locked velocity v_L, the slave tip, the hand force) and measures the
locked kinetic energy, the angle between v_L and PVFC's field, and the coordination
error; :func:`outside` how far the slave tip is pressed past the potential field's
edge; :func:`path_speed` and :func:`time_to_catch_pose` the pace of a release along
the path. The experiments' tests assert on them and ``experiments/figures.py`` states
them in ``experiments/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.teleop import kinematics
from cosim.teleop.pvfc import normalised_field

#: The experiments' power scaling and the plants' inertia parameters a, b, d [kg m^2]
#: (PAPER_NOTES item 2).
RHO = 15.0
MASTER = (0.0889, 0.0072, 0.0113)
SLAVE = (3.74, 0.2095, 0.286)
#: The paper's path: the distal joint at -90 deg relative to the proximal one [rad].
Q2_PATH = -math.pi / 2
#: The proximal joint at the pvfc_energy experiment's catch pose [rad].
CATCH_Q1 = math.radians(40.0)


def locked_inertia(q1, q2) -> np.ndarray:
    """M_L = rho M1 + M2 [kg m^2] (17), from the plants' inertia parameters."""
    return RHO * kinematics.inertia(q1, *MASTER) + kinematics.inertia(q2, *SLAVE)


class GuidanceRun:
    """One guidance run (a ``Result``) with the arrays its figures need.

    Parameters
    ----------
    result : Result
        The run (blocks ``master``, ``slave``, ``human``, ``controller``).
    controller : dict
        The controller's parameters as the diagram gives them (the field's constants
        fall back to the block's defaults).
    """

    def __init__(self, result, controller: dict) -> None:
        r = self.result = result
        self.controller = controller
        self.t = r.times
        self.q1 = np.c_[r["master.q[0]"], r["master.q[1]"]]
        self.q2 = np.c_[r["slave.q[0]"], r["slave.q[1]"]]
        self.qd1 = np.c_[r["master.qd[0]"], r["master.qd[1]"]]
        self.qd2 = np.c_[r["slave.qd[0]"], r["slave.qd[1]"]]
        self.v_L = np.c_[r["controller.v_L[0]"], r["controller.v_L[1]"]]
        self.p2 = np.c_[r["slave.p[0]"], r["slave.p[1]"]]
        self.F_hand = np.c_[r["human.F[0]"], r["human.F[1]"]]

    def at(self, t: float) -> int:
        """The row of time ``t`` [s] (the first sample at or after it)."""
        return int(np.searchsorted(self.t, t - 1e-9))

    def window(self, t0: float, t1: float) -> np.ndarray:
        """The rows of [t0, t1] [s]."""
        return (self.t >= t0 - 1e-9) & (self.t <= t1 + 1e-9)

    def kinetic_locked(self, i: int) -> float:
        """1/2 v_L^T M_L v_L [J] at row i."""
        v = self.v_L[i]
        return float(0.5 * v @ locked_inertia(self.q1[i], self.q2[i]) @ v)

    def field_cosine(self, i: int) -> float:
        """Cosine between v_L and the normalised field V_L (42) at row i."""
        c = self.controller
        V = normalised_field(self.q1[i], self.q2[i], c.get("field_blend", 0.5), locked_inertia,
                             c.get("field_rate", 1.0), c.get("field_q2", Q2_PATH),
                             c.get("field_gain", 2.0), c.get("E_V", 0.5))
        return float(V @ self.v_L[i] / (np.linalg.norm(V) * np.linalg.norm(self.v_L[i])))

    def coordination_error_deg(self) -> float:
        """The largest |q1 - q2| of the run over both joints [deg]."""
        return float(np.degrees(np.abs(self.q1 - self.q2)).max())


def outside(run: GuidanceRun) -> np.ndarray:
    """How far the slave tip is outside the allowed ellipse at each row [m] (the
    barrier's s: the normalised radius beyond 1, times the mean radius)."""
    cx, cy, a, b = run.controller["slave_region"]
    r = np.hypot((run.p2[:, 0] - cx) / a, (run.p2[:, 1] - cy) / b)
    return np.maximum(r - 1.0, 0.0) * 0.5 * (a + b)


@dataclass(frozen=True)
class Release:
    """One release of pvfc_energy.yaml: a push over [push, push + 0.05] s, free on the
    path until the hand catches it at ``catch`` [s]; ``path`` the window [s] the path
    speed is taken over (on the path, before the catch)."""

    push: float
    catch: float
    path: tuple

    @property
    def push_end(self) -> float:
        return self.push + 0.05


#: The two releases of pvfc_energy.yaml: 30 N, then 7 N.
RELEASE_30 = Release(push=0.5, catch=1.84, path=(0.8, 1.8))
RELEASE_7 = Release(push=9.0, catch=14.68, path=(9.5, 14.6))


def path_speed(run: GuidanceRun, window: tuple) -> float:
    """Mean proximal joint rate of the slave over ``window`` [rad/s]."""
    return float(run.qd2[run.window(*window), 0].mean())


def off_path_deg(run: GuidanceRun, window: tuple) -> float:
    """The largest distance of the slave's distal joint from the path over ``window``
    [deg]."""
    return float(np.abs(np.degrees(run.q2[run.window(*window), 1] - Q2_PATH)).max())


def time_to_catch_pose(run: GuidanceRun, release: Release) -> float:
    """Time from the end of the push until the slave's proximal joint reaches the catch
    pose (40 deg) [s], interpolated between samples."""
    w = np.flatnonzero(run.window(release.push_end, release.catch + 0.5))
    k = w[np.argmax(run.q2[w, 0] >= CATCH_Q1)]
    if not run.q2[k, 0] >= CATCH_Q1 > run.q2[k - 1, 0]:
        raise ValueError(f"the slave does not reach the catch pose after {release.push_end} s")
    t0, t1, q0, q1 = run.t[k - 1], run.t[k], run.q2[k - 1, 0], run.q2[k, 0]
    return float(t0 + (CATCH_Q1 - q0) / (q1 - q0) * (t1 - t0) - release.push_end)
