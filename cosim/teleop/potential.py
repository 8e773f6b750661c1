"""Obstacle avoidance by artificial potential fields (Lee & Li, Section IV-B, (36)-(38)).

A region of a robot's Cartesian plane is allowed: an ellipse with centre c and
radii (a, b). Outside it the potential is a smooth (C1) barrier

    phi(p) = k s^2 / 2,  s = max(0, r - 1) (a + b) / 2,  r = |((p - c) / (a, b))|,

which for a circle is k/2 times the squared distance outside it: a spring of
stiffness k [N/m] at the edge. In joint space, d phi / dq = J(q)^T grad_p phi.
A stiffness of 0 switches the field off.

:func:`barrier_entries` and :func:`joint_potential_entries` are kernels on
scalars; :func:`barrier` and :func:`joint_potential` their Python faces.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.kernel import kernel
from cosim.teleop import kinematics


@kernel
def barrier_entries(px, py, cx, cy, ra, rb, stiffness):
    """(phi [J], d phi/dx, d phi/dy [N]) of the elliptic barrier at tip position (px, py)."""
    if stiffness == 0.0:
        return 0.0, 0.0, 0.0
    dx, dy = (px - cx) / ra, (py - cy) / rb
    r = math.sqrt(dx * dx + dy * dy)  # not math.hypot: CPython's and libm's differ
    if r <= 1.0:
        return 0.0, 0.0, 0.0
    scale = 0.5 * (ra + rb)
    s = (r - 1.0) * scale
    ks = stiffness * s * scale
    return 0.5 * stiffness * s * s, ks * (dx / ra / r), ks * (dy / rb / r)


@kernel
def joint_potential_entries(q1, q2, l1, l2, cx, cy, ra, rb, stiffness):
    """(phi [J], d phi/dq1, d phi/dq2 [N m]) for a robot with links l1, l2 at joints q."""
    if stiffness == 0.0:
        return 0.0, 0.0, 0.0
    px, py = kinematics.forward_entries(q1, q2, l1, l2)
    value, gx, gy = barrier_entries(px, py, cx, cy, ra, rb, stiffness)
    J = kinematics.jacobian_entries(q1, q2, l1, l2)
    return value, J[0] * gx + J[2] * gy, J[1] * gx + J[3] * gy


def barrier(p: np.ndarray, center, radii, stiffness: float) -> tuple[float, np.ndarray]:
    """(phi [J], grad_p phi [N]) of the elliptic barrier at tip position p [m]."""
    value, gx, gy = barrier_entries(float(p[0]), float(p[1]), float(center[0]),
                                    float(center[1]), float(radii[0]), float(radii[1]),
                                    float(stiffness))
    return value, np.array([gx, gy])


def joint_potential(q: np.ndarray, lengths, center, radii, stiffness) -> tuple[float, np.ndarray]:
    """(phi [J], d phi / dq [N m]) for a robot with links ``lengths`` at joints q."""
    value, g1, g2 = joint_potential_entries(
        float(q[0]), float(q[1]), float(lengths[0]), float(lengths[1]), float(center[0]),
        float(center[1]), float(radii[0]), float(radii[1]), float(stiffness))
    return value, np.array([g1, g2])
