"""tuning.shape_force against the decomposition written out with matrices.

shape_force computes |F_E| with the controller's scalar kernels, once per distinct
input row. The reference here builds S^-T from the full 2x2 matrices of
``decompose`` and the Jacobians of ``kinematics.jacobian``, row by row.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cosim.teleop import kinematics, tuning
from cosim.teleop.decomposition import decompose

MASTER = (0.1125, 0.0375, 0.0375, 0.3, 0.3)   # a, b, d [kg m^2], l1, l2 [m]
SLAVE = (0.45, 0.15, 0.15, 0.3, 0.3)
RHO = 2.0


def _recording(rng, samples: int, hold: int) -> pd.DataFrame:
    """Inputs sampled every ``hold`` rows, as a 500 Hz controller's at 2 kHz."""
    values = {}
    for name, scale in (("q_master", 1.2), ("q_slave", 1.2), ("f_master", 20.0),
                        ("f_slave", 40.0)):
        for i in range(2):
            held = rng.uniform(-scale, scale, samples)
            values[f"controller.{name}[{i}]"] = np.repeat(held, hold)
    return pd.DataFrame(values)


def _reference(row: pd.Series) -> float:
    q1 = np.array([row["controller.q_master[0]"], row["controller.q_master[1]"]])
    q2 = np.array([row["controller.q_slave[0]"], row["controller.q_slave[1]"]])
    f1 = np.array([row["controller.f_master[0]"], row["controller.f_master[1]"]])
    f2 = np.array([row["controller.f_slave[0]"], row["controller.f_slave[1]"]])
    zero = np.zeros((2, 2))
    d = decompose(RHO, kinematics.inertia(q1, *MASTER[:3]), kinematics.inertia(q2, *SLAVE[:3]),
                  zero, zero, np.zeros(2), np.zeros(2))
    F1 = kinematics.jacobian(q1, *MASTER[3:]).T @ f1
    F2 = kinematics.jacobian(q2, *SLAVE[3:]).T @ f2
    # (F_L; F_E) = S^-T (rho F1; F2) (19)
    F = d.S_inv.T @ np.concatenate([RHO * F1, F2])
    return float(np.hypot(*F[2:]))


def test_shape_force_matches_the_matrix_form_at_every_row():
    rng = np.random.default_rng(7)
    df = _recording(rng, 60, 4)
    df.iloc[101, 0] = np.nan                      # a sample with a NaN stays NaN
    got = tuning.shape_force(df, RHO, MASTER, SLAVE)
    assert got.shape == (240,)
    assert np.isnan(got[101]) and not np.isnan(got[100]) and not np.isnan(got[102])
    for k in range(240):
        if k == 101:
            continue
        assert abs(got[k] - _reference(df.iloc[k])) <= 1e-12 * max(1.0, got[k]), k
    # Held inputs give held forces; the forces really change between samples.
    assert np.all(got[0:4] == got[0]) and got[4] != got[0]
