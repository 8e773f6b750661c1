"""Obstacle avoidance by artificial potential fields (Lee & Li, Section IV-B, (36)-(38)).

A region of a robot's Cartesian plane is allowed: an ellipse with centre c and
radii (a, b). Outside it the potential is a smooth (C1) barrier

    phi(p) = k s^2 / 2,  s = max(0, r - 1) (a + b) / 2,  r = |((p - c) / (a, b))|,

which for a circle is k/2 times the squared distance outside it: a spring of
stiffness k [N/m] at the edge. In joint space, d phi / dq = J(q)^T grad_p phi.
A stiffness of 0 switches the field off.
"""

from __future__ import annotations

import math

import numpy as np

from cosim import kinematics


def barrier(p: np.ndarray, center, radii, stiffness: float) -> tuple[float, np.ndarray]:
    """(phi [J], grad_p phi [N]) of the elliptic barrier at tip position p [m]."""
    if stiffness == 0.0:
        return 0.0, np.zeros(2)
    dx, dy = (p[0] - center[0]) / radii[0], (p[1] - center[1]) / radii[1]
    r = math.hypot(dx, dy)
    if r <= 1.0:
        return 0.0, np.zeros(2)
    scale = 0.5 * (radii[0] + radii[1])
    s = (r - 1.0) * scale
    grad_r = np.array([dx / radii[0], dy / radii[1]]) / r
    return 0.5 * stiffness * s * s, stiffness * s * scale * grad_r


def joint_potential(q: np.ndarray, lengths, center, radii, stiffness) -> tuple[float, np.ndarray]:
    """(phi [J], d phi / dq [N m]) for a robot with links ``lengths`` at joints q."""
    if stiffness == 0.0:
        return 0.0, np.zeros(2)
    p = kinematics.forward(q, *lengths)
    value, grad_p = barrier(p, center, radii, stiffness)
    return value, kinematics.jacobian(q, *lengths).T @ grad_p
