"""What a report says, whatever its format: numbers, the audit's tables, the run's facts.

:mod:`cosim.report.text` (the summary, ``report.md``) and :mod:`cosim.report.html`
(``report.html``) lay the same content out.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def fmt(value) -> str:
    """A number with 4 significant digits ("{:.4g}"); "n/a" for None, "yes"/"no" for a bool."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"{float(value) + 0.0:.4g}"   # + 0.0: no "-0"
    return str(value)


def diagram_name(run: dict) -> str:
    """The diagram file's stem, the report's title."""
    source = run.get("diagram")
    return Path(source).stem if source else "(diagram from a string)"


def incomplete(run: dict) -> str | None:
    """The error line of a run that did not finish, None for a complete run."""
    status = run.get("status", "ok")
    if status == "ok":
        return None
    return f"{status}: {run.get('error') or 'no error recorded'}"


def check_rows(audit: dict) -> list[dict]:
    """One row per group check: group, check, passed, margin_J, t_min_s, violations (list),
    sampled_margin_J."""
    rows = []
    for group, g in audit.get("groups", {}).items():
        for check, c in g.get("checks", {}).items():
            rows.append({"group": group, "check": check, "passed": bool(c["passed"]),
                         "margin_J": c["margin_J"], "t_min_s": c["t_min_s"],
                         "violations": list(c.get("violations", [])),
                         "sampled_margin_J": c.get("sampled_margin_J")})
    return rows


def bond_notes(bond: dict) -> str:
    """ECCO's error estimate of a bond and what its correction removed, as a line's tail."""
    out = ""
    if "ecco" in bond:
        out += f"  ECCO {fmt(100 * bond['ecco']['relative_error'])} %"
    c = bond.get("correction")
    if c:
        out += (f"  {c['method']} removed {fmt(-c['correction_J'])} J (damping up to "
                f"{fmt(c['largest_damping'])}, {fmt(100 * c['saturated_fraction'])} % of "
                "samples at the bound)")
    return out


def warning_lines(audit: dict) -> list[str]:
    """One line per failed coupling or balance check, with its cure."""
    out = []
    for name, b in audit.get("bonds", {}).items():
        c = b.get("checks", {}).get("coupling")
        if c and not c["passed"]:
            what = "created" if c["created_J"] > 0 else "destroyed"
            out.append(f"bond {name}: the sampled coupling {what} {fmt(abs(c['created_J']))} J, "
                       f"{fmt(100 * abs(c['fraction_of_net']))} % of the net transfer "
                       f"(tolerance {fmt(100 * c['tolerance'])} %); cure: a smaller time.step "
                       f"or a faster rate for the blocks of {' / '.join(b['ports'])}"
                       + ("" if b.get("correction") or _sampled_side(audit, b)
                          else ", or a correction on the bond: coupling: {method: passivity, "
                          "max_damping: ...}"))
    for name, b in audit.get("blocks", {}).items():
        c = b.get("checks", {}).get("balance")
        if c and not c["passed"]:
            out.append(f"block {name}: energy delivered - storage change - dissipation = "
                       f"{fmt(c['residual_J'])} J, {fmt(100 * abs(c['fraction']))} % of the "
                       f"energy through its ports (tolerance {fmt(100 * c['tolerance'])} %)"
                       + _explained_by(audit, name))
    return out


def _sampled_side(audit: dict, bond: dict) -> bool:
    """Whether a side of the bond is a discrete-time block (a correction needs one rate,
    and a sampled controller usually steps slower than the plant)."""
    ports = audit.get("ports", {})
    return any(ports.get(p, {}).get("output") == "held" for p in bond["ports"])


def _explained_by(audit: dict, block: str) -> str:
    """Where a block's balance residual is the energy a bond's coupling created."""
    names = [n for n, b in audit.get("bonds", {}).items()
             if b.get("sides", {}).get("impedance", {}).get("port", "").split(".")[0] == block
             and b["sides"]["impedance"]["view"] == "balance"]
    return (f"; it is the energy bond {', '.join(names)} created (the block's own view is "
            "its balance)") if names else ""


def audit_tables(audit: dict) -> dict:
    """The audit's tables, key -> (header, rows of cells); cells are strings.

    Keys: ``checks``, ``ports``, ``bonds``, ``blocks`` (see :data:`AUDIT_SECTIONS`).
    """
    checks = [[r["group"], r["check"], "PASS" if r["passed"] else "FAIL", fmt(r["margin_J"]),
               fmt(r["t_min_s"]), str(len(r["violations"])), fmt(r["sampled_margin_J"])]
              for r in check_rows(audit)]
    ports = [[name, p["block"], p["kind"], p.get("output", "moving"), fmt(p["energy_J"]),
              fmt(p["exact_energy_J"]), p.get("view", "meter"), fmt(p.get("view_energy_J"))]
             for name, p in audit.get("ports", {}).items()]
    bonds = []
    for name, b in audit.get("bonds", {}).items():
        c = b.get("checks", {}).get("coupling", {})
        sides = b.get("sides", {})
        views = " / ".join(f"{sides[s]['port']} ({sides[s]['view']})"
                           for s in ("admittance", "impedance") if s in sides)
        correction = b.get("correction")
        bonds.append([name, views or " / ".join(b["ports"]), fmt(b.get("transfer_J")),
                      fmt(b.get("net_J")), fmt(b["through_J"]), fmt(b["residual_J"]),
                      fmt(c.get("fraction_of_net")), fmt(b.get("peak_created_J")),
                      fmt(b.get("metered_residual_J")),
                      fmt(b["ecco"]["relative_error"]) if "ecco" in b else "n/a",
                      f"{correction['method']}: {fmt(correction['correction_J'])}"
                      if correction else "zoh",
                      ("PASS" if c["passed"] else "FAIL") if c else "n/a"])
    blocks = [[name, fmt(b["energy_in_J"]), fmt(b.get("supplied_J", 0.0)),
               fmt(b["stored_change_J"]), fmt(b["dissipated_J"]),
               fmt(b["balance_residual_J"]), fmt(b["balance_fraction"]),
               ("PASS" if b["checks"]["balance"]["passed"] else "FAIL")
               if "checks" in b else "n/a"]
              for name, b in audit.get("blocks", {}).items()]
    return {
        "checks": (["group", "check", "passed", "margin_J", "t_min_s", "violations",
                    "sampled_margin_J"], checks),
        "ports": (["port", "block", "kind", "output", "sampled_J", "exact_J", "view",
                   "view_J"], ports),
        "bonds": (["bond", "admittance / impedance (view)", "transfer_J", "net_J", "through_J",
                   "created_J", "fraction_of_net", "peak_created_J", "metered_residual_J",
                   "ecco_error", "correction_J", "coupling"], bonds),
        "blocks": (["block", "energy_in_J", "supplied_J", "stored_change_J", "dissipated_J",
                    "balance_residual_J", "fraction_of_through", "balance"], blocks),
    }


#: (key of :func:`audit_tables`, title, what the table shows, the text when it is empty).
AUDIT_SECTIONS = (
    ("checks", "Passivity checks",
     ("Weighted supply through each group's boundary, as the neighbours delivered it, plus "
      "its initial storage, at every sample: the margin is the minimum, t_min_s its time, "
      "violations the number of intervals below zero; sampled_margin_J is the same minimum "
      "on the group's own sampled ports."),
     "No checks: the diagram declares no `audit.groups`."),
    ("ports", "Ports",
     ("Sampled energy into each block through each power port (input held, output moving "
      "or held as the block's waveform is); exact is the block's own integral where it "
      "keeps one; view is the block's own account of the port that the bonds use (exact, "
      "balance: storage change + dissipation of a passive one-port, or meter)."),
     "No power ports."),
    ("bonds", "Bonds",
     ("Transfer = what the admittance side integrated (its view); created = impedance view "
      "+ admittance view, the energy the sampled coupling created (> 0) or destroyed (< 0), "
      "as a fraction of the net transfer (the largest |transfer|), and its largest value "
      "during the run (peak); the coupling check passes within its tolerance. Metered "
      "residual: both sides' sampled views, which under Gauss-Seidel agree by summation by "
      "parts and hide the created energy. ECCO error: the per-step power mismatch at the "
      "communication points, summed in absolute value over the energy through the bond. "
      "Correction: the bond's coupling method and the energy its correction put into the "
      "admittance side (< 0: removed)."),
     "No bonds."),
    ("blocks", "Block balances",
     ("Energy delivered (the bond's transfer at a bonded port; the sampled energy where "
      "the block's view of the port is its own balance) + energy its internal sources "
      "supplied - change of storage - "
      "dissipation, as a fraction of the energy through the block's ports."),
     "No block declares its stored energy."),
)


def run_facts(run: dict) -> list[str]:
    """One line per fact of the run: diagram, time span and step, algorithm, steps, overrides."""
    time = run.get("time") or {}
    facts = []
    if run.get("diagram"):
        facts.append(f"diagram: {run['diagram']}")
    if time:
        facts.append(f"time: {fmt(time.get('start'))} to {fmt(time.get('stop'))} s, "
                     f"step {fmt(time.get('step'))} s")
    if run.get("algorithm"):
        facts.append(f"algorithm: {run['algorithm']}")
    if run.get("steps") is not None:
        facts.append(f"steps: {run['steps']}, samples: {run.get('samples', 'n/a')}")
    if run.get("status", "ok") != "ok" and run.get("samples") and time.get("step"):
        last = (time.get("start") or 0.0) + (run["samples"] - 1) * time["step"] \
            * run.get("record_every", 1)
        facts.append(f"recorded up to t = {fmt(last)} s of the planned {fmt(time.get('stop'))} s")
    if run.get("overrides"):
        facts.append("overrides: " + ", ".join(f"{k}={v}" for k, v in run["overrides"].items()))
    return facts
