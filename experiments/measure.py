"""Measure the figures of the paper's contact experiments from runs of experiments/*.yaml.

Run: python experiments/measure.py [NAME ...]   (default: every contact experiment)

For each experiment it prints the coordination error in static contact, the
Cartesian force ratio against the static prediction from rho and the two
Jacobians, the contact force spread before and after the delay switches on and
at the end, when the locked flywheel emptied, and the audit's passivity margins.
The functions are also used by tests/test_experiments_contact.py.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import cosim
from cosim.teleop import kinematics

HERE = Path(__file__).resolve().parent
CONTACT = ["contact_static", "contact_delay_35ms", "contact_delay_350ms", "model_uncertainty",
           "model_uncertainty_delay_35ms", "no_passive_implementation"]
MASTER_LINKS, SLAVE_LINKS, RHO = (0.14, 0.14), (0.38, 0.36), 15.0
#: When the force-sensing delay switches on [s] (None: never).
DELAY_AT = {"contact_delay_35ms": 5.5, "contact_delay_350ms": 5.5,
            "model_uncertainty_delay_35ms": 5.5, "no_passive_implementation": 5.5}
#: When the human lets go in each experiment [s] (the end of its contact).
RELEASE = {"contact_static": 4.0, "model_uncertainty": 4.0, "contact_delay_35ms": 11.5,
           "contact_delay_350ms": 23.5, "model_uncertainty_delay_35ms": 11.5,
           "no_passive_implementation": 11.5}


def vec(r, name: str) -> np.ndarray:
    return np.column_stack([r[f"{name}[0]"], r[f"{name}[1]"]])


@dataclass
class ContactFigures:
    qE_max_deg: float          # max |qE| over the static window [deg]
    force_ratio: float         # mean |f_slave| / |f_master| over the static window
    predicted_ratio: float     # from rho J1^T f1 = -J2^T f2 at the contact pose
    spread_before_N: float     # contact force max - min before the delay
    spread_after_N: float      # ... in the two seconds after it switches on
    spread_end_N: float        # ... in the last second before the release
    drained_s: float | None    # first time the locked flywheel holds < 1 mJ
    margins_J: dict            # passivity margin of every group
    passed: bool
    initial_storage_J: dict
    generated_over_storage: float  # controller energy generated / its initial storage


def static_prediction(q: np.ndarray, f_master: np.ndarray) -> float:
    """|f2| / |f1| that makes the locked forcing rho J1^T f1 + J2^T f2 vanish at q1 = q2 = q."""
    J1, J2 = kinematics.jacobian(q, *MASTER_LINKS), kinematics.jacobian(q, *SLAVE_LINKS)
    f2 = -np.linalg.solve(J2.T, RHO * J1.T @ f_master)
    return float(np.linalg.norm(f2) / np.linalg.norm(f_master))


def contact_figures(r, static=(3.0, 3.9), delay_at: float | None = 5.5,
                    release: float = 11.5) -> ContactFigures:
    t = r.times
    window = (t >= static[0]) & (t < static[1])
    qE = vec(r, "controller.qE")
    f1, f2 = vec(r, "human.F"), vec(r, "wall.F")
    ratio = float(np.mean(np.linalg.norm(f2[window], axis=1) / np.linalg.norm(f1[window],
                                                                             axis=1)))
    k = np.flatnonzero(window)[-1]
    predicted = static_prediction(vec(r, "slave.q")[k], f1[k])
    force = -r["wall.F[1]"]

    def spread(a, b):
        m = (t >= a) & (t < b)
        return float(force[m].max() - force[m].min()) if m.any() else float("nan")

    before = spread(delay_at - 0.5, delay_at) if delay_at else spread(*static)
    after = spread(delay_at, delay_at + 2.0) if delay_at else float("nan")
    end = spread(release - 1.0, release)
    E_L = r["controller.E_locked"]
    empty = np.flatnonzero(E_L < 1e-3)
    a = r.audit()
    controller = a["groups"]["controller"]
    storage = controller["initial_storage_J"]
    generated = max(0.0, -controller["checks"]["passivity"]["margin_J"] + storage)
    return ContactFigures(
        float(np.degrees(np.abs(qE[window]).max())), ratio, predicted, before, after, end,
        float(t[empty[0]]) if empty.size else None,
        {g: v["checks"]["passivity"]["margin_J"] for g, v in a["groups"].items()},
        a["summary"]["passed"],
        {g: v["initial_storage_J"] for g, v in a["groups"].items()},
        generated / storage if storage else float("nan"))


def spread_N(r, begin: float, end: float) -> float:
    """Peak-to-peak of the wall's normal force over [begin, end) [N]."""
    t, force = r.times, -r["wall.F[1]"]
    m = (t >= begin) & (t < end)
    return float(force[m].max() - force[m].min())


def unstable_windows(r, begin: float, end: float, level_N: float,
                     window: float = 0.5) -> list[float]:
    """Starts [s] of the ``window``-long windows in [begin, end) whose contact force
    peak-to-peak exceeds ``level_N``."""
    return [float(a) for a in np.arange(begin, end - window + 1e-9, window)
            if spread_N(r, a, a + window) > level_N]


def first_time(r, column: str, below: float, after: float = 0.0) -> float | None:
    """First sample time [s] after ``after`` where ``column`` < ``below``, or None."""
    hit = np.flatnonzero((r[column] < below) & (r.times > after))
    return float(r.times[hit[0]]) if hit.size else None


def run(name: str, overrides: dict | None = None):
    return cosim.load(HERE / f"{name}.yaml", overrides).run()


def main(names: list[str]) -> None:
    for name in names or CONTACT:
        r = run(name)
        delay_at = DELAY_AT.get(name)
        release = RELEASE[name]
        fig = contact_figures(r, delay_at=delay_at, release=release)
        drained = f"{fig.drained_s:.2f} s" if fig.drained_s is not None else "never"
        margins = ", ".join(f"{g} {m:.3f} J" for g, m in fig.margins_J.items())
        print(f"{name}: qE max {fig.qE_max_deg:.4f} deg; force ratio {fig.force_ratio:.3f} "
              f"(static prediction {fig.predicted_ratio:.3f}); contact force spread before "
              f"{fig.spread_before_N:.1f} N, after delay {fig.spread_after_N:.1f} N, at the end "
              f"{fig.spread_end_N:.1f} N; locked flywheel empty: {drained}; audit "
              f"{'passed' if fig.passed else 'FAILED'} ({margins}); controller generated "
              f"{fig.generated_over_storage:.2f} x its initial storage")


if __name__ == "__main__":
    main(sys.argv[1:])
