"""Print the figures of the paper's contact experiments, measured from runs of experiments/*.yaml.

Run: python experiments/measure.py [NAME ...]   (default: every contact experiment)

For each experiment it prints the coordination error in static contact, the
Cartesian force ratio against the static prediction from rho and the two
Jacobians, the contact force spread before and after the delay switches on and
at the end, when the locked flywheel emptied, and the audit's passivity margins
(:func:`cosim.teleop.measure.contact_figures`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import cosim
from cosim.teleop import measure

HERE = Path(__file__).resolve().parent
CONTACT = ["contact_static", "contact_delay_35ms", "contact_delay_350ms", "model_uncertainty",
           "model_uncertainty_delay_35ms", "no_passive_implementation"]


def run(name: str, overrides: dict | None = None):
    """Run experiments/NAME.yaml (with ``overrides``)."""
    return cosim.load(HERE / f"{name}.yaml", overrides).run()


def main(names: list[str]) -> None:
    for name in names or CONTACT:
        r = run(name)
        fig = measure.contact_figures(r, delay_at=measure.DELAY_AT.get(name),
                                      release=measure.RELEASE[name])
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
