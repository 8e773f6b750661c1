"""Print the figures of the paper's contact experiments, measured from runs of experiments/*.yaml.

Run: python experiments/measure.py [--coupling METHOD] [NAME ...]
(default: every contact experiment, the contact bond under zoh as the YAML says);
python experiments/measure.py --verdicts prints the rows of experiments/README.md's
table of coupling verdicts.

For each experiment it prints the coordination error in static contact, the
Cartesian force ratio against the static prediction from rho and the two
Jacobians, the contact force spread before and after the delay switches on and
at the end, when the locked flywheel emptied, and the audit's passivity margins
(:func:`cosim.teleop.measure.contact_figures`). ``--coupling nepce`` or
``--coupling passivity`` runs the same experiments with the slave-wall bond
corrected (max_damping 1000 N s/m), and prints the energy the bond created.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cosim
from cosim.teleop import measure

HERE = Path(__file__).resolve().parent
CONTACT = ["contact_static", "contact_delay_35ms", "contact_delay_350ms", "model_uncertainty",
           "model_uncertainty_delay_35ms", "no_passive_implementation"]


def run(name: str, overrides: dict | None = None):
    """Run experiments/NAME.yaml (with ``overrides``)."""
    return cosim.load(HERE / f"{name}.yaml", overrides).run()


def main(names: list[str], coupling: str = "zoh") -> None:
    overrides = {} if coupling == "zoh" else {"coupling": {"bonds": {"contact": {
        "method": coupling, "max_damping": 1000.0}}}}
    for name in names or CONTACT:
        r = run(name, overrides)
        fig = measure.contact_figures(r, delay_at=measure.DELAY_AT.get(name),
                                      release=measure.RELEASE[name])
        bond = r.audit()["bonds"]["contact"]
        drained = f"{fig.drained_s:.2f} s" if fig.drained_s is not None else "never"
        margins = ", ".join(f"{g} {m:.3f} J" for g, m in fig.margins_J.items())
        print(f"{name} ({coupling}): qE max {fig.qE_max_deg:.4f} deg; force ratio "
              f"{fig.force_ratio:.3f} (static prediction {fig.predicted_ratio:.3f}); contact "
              f"force spread before {fig.spread_before_N:.1f} N, after delay "
              f"{fig.spread_after_N:.1f} N, at the end {fig.spread_end_N:.1f} N; locked "
              f"flywheel empty: {drained}; audit {'passed' if fig.passed else 'FAILED'} "
              f"({margins}); controller generated {fig.generated_over_storage:.2f} x its "
              f"initial storage; the contact bond created "
              f"{bond['residual_J'] / bond['net_J']:+.3%} of its net transfer")


#: The experiments of experiments/README.md's table of coupling verdicts, in its order.
VERDICT_TABLE = ["contact_static", "contact_delay_35ms", "contact_delay_35ms_mild",
                 "contact_delay_35ms_aggressive", "contact_delay_350ms", "model_uncertainty",
                 "model_uncertainty_delay_35ms", "no_passive_implementation", "tool_rendering",
                 "pvfc_energy"]

#: How a status reads in the table.
WORDS = {"passed": "pass", "failed": "FAIL", "unverified": "unverified"}


def verdict_row(name: str) -> str:
    """One row of the table of coupling verdicts: the two passivity margins [J], each
    bond's created energy with its share of the net transfer and its status, and each
    block's balance (share of the energy through) or its unverified balance."""
    audit = run(name).audit()
    margins = ", ".join(f"{audit['groups'][g]['checks']['passivity']['margin_J']:.4g}"
                        for g in ("teleoperator", "controller"))
    bonds = "; ".join(
        f"{bond} {b['residual_J']:+.3g} J ({100 * b['checks']['coupling']['fraction_of_net']:.2g}"
        f" %) {WORDS[b['checks']['coupling']['status']]}" for bond, b in audit["bonds"].items())
    blocks = ", ".join(
        f"{block} unverified" if b["balance_residual_J"] is None else
        f"{block} {100 * b['balance_fraction']:.2g} % {WORDS[b['checks']['balance']['status']]}"
        for block, b in audit["blocks"].items())
    return f"| `{name}` | {margins} | {bonds} | {blocks} |"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*")
    parser.add_argument("--coupling", choices=["zoh", "nepce", "passivity"], default="zoh")
    parser.add_argument("--verdicts", action="store_true",
                        help="print experiments/README.md's table of coupling verdicts")
    args = parser.parse_args()
    if args.verdicts:
        for name in args.names or VERDICT_TABLE:
            print(verdict_row(name))
    else:
        main(args.names, args.coupling)
