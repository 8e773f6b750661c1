"""The energy audit of a recorded run: ports, bonds, blocks and groups, with passivity checks.

Every quantity is computed from the recorded samples by the meter's one rule:
over [t_k, t_k+1] a block holds its input and its output moves, so

    dE_port = sign * held(t_k) . (moving(t_k) + moving(t_k+1)) / 2 * (t_k+1 - t_k)

(``sign`` makes it the energy INTO the block). From it:

* ports: the sampled energy in, and where the block integrates its own port
  power (an FMU can), exact minus sampled;
* bonds: the residual = energy received - energy sent = E_a + E_b, the energy
  the sampled coupling created (> 0) or destroyed (< 0), also as a fraction of
  the energy that went through (both ways: the integral of |power|);
* blocks: energy in - change of storage - dissipation = balance residual;
* groups: the weighted supply through the boundary ports against minus the
  initial storage at every sample (energetic passivity (3); controller
  passivity (4)/(64) for a group holding the controller alone), with margin,
  time of the minimum and every interval of violation.
"""

from __future__ import annotations

import numpy as np

from cosim.energy.spec import AuditSpec

#: A check fails when supply + storage goes below -TOLERANCE x (energy scale).
TOLERANCE = 1e-9


def port_energy_series(times: np.ndarray, column, port) -> np.ndarray:
    """Cumulative sampled energy into the block through ``port`` at every sample [J]."""
    held = np.column_stack([column(c) for c in port.held])
    moving = np.column_stack([column(c) for c in port.moving])
    h = np.diff(times)
    power = (held[:-1] * (moving[:-1] + moving[1:])).sum(axis=1) * 0.5 * port.sign
    return np.concatenate([[0.0], np.cumsum(power * h)])


def _intervals(times: np.ndarray, bad: np.ndarray) -> list:
    """[[t_begin, t_end], ...] of the runs where ``bad`` holds."""
    if not bad.any():
        return []
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(times[a]), float(times[b])] for a, b in zip(starts, ends)]


def audit(times: np.ndarray, column, spec: AuditSpec) -> dict:
    """The audit of a run.

    Parameters
    ----------
    times : ndarray
        Sample times [s]; every base step must be recorded.
    column : callable
        ``column(name)`` -> the recorded samples of a signal element.
    spec : AuditSpec

    Returns
    -------
    dict
        The content of ``audit.json`` (see the module docstring), plus
        ``"series"``: per-port and per-group time series for the report.
    """
    series = {"time": times}
    ports = {}
    for port in spec.ports:
        energy = port_energy_series(times, column, port)
        series[f"port:{port.name}"] = energy
        entry = {"block": port.block, "kind": port.kind, "energy_J": float(energy[-1]),
                 "exact_energy_J": None, "exact_minus_sampled_J": None}
        if port.exact:
            exact = column(port.exact)
            entry["exact_energy_J"] = float(exact[-1] - exact[0])
            entry["exact_minus_sampled_J"] = entry["exact_energy_J"] - entry["energy_J"]
        ports[port.name] = entry
    bonds = {}
    for bond in spec.bonds:
        a, b = (ports[p] for p in bond.ports)
        sent = max(-a["energy_J"], -b["energy_J"])
        # Energy through the bond in either direction: the integral of |power|.
        through = max(float(np.abs(np.diff(series[f"port:{p}"])).sum()) for p in bond.ports)
        residual = a["energy_J"] + b["energy_J"]
        exact = [p["exact_energy_J"] if p["exact_energy_J"] is not None else p["energy_J"]
                 for p in (a, b)]
        has_exact = any(p["exact_energy_J"] is not None for p in (a, b))
        bonds[bond.name] = {
            "ports": bond.ports, "through_J": through, "sent_J": sent,
            "net_J": max(abs(a["energy_J"]), abs(b["energy_J"])),
            "residual_J": residual,
            "residual_fraction": residual / through if through > 0 else 0.0,
            "exact_residual_J": sum(exact) if has_exact else None,
        }
    blocks = {}
    for block in spec.blocks:
        if block.stored is None:
            continue
        energy_in = sum(ports[p]["energy_J"] for p in block.ports)
        stored = column(block.stored)
        dissipated = column(block.dissipated) if block.dissipated else np.zeros(2)
        change, lost = float(stored[-1] - stored[0]), float(dissipated[-1] - dissipated[0])
        residual = energy_in - change - lost
        scale = max(abs(energy_in), abs(change), abs(lost), 1e-300)
        blocks[block.name] = {"energy_in_J": energy_in, "stored_change_J": change,
                              "dissipated_J": lost, "balance_residual_J": residual,
                              "balance_fraction": residual / scale}
    groups = {}
    for group in spec.groups:
        supply = np.zeros_like(times)
        for name in group.boundary:
            supply = supply + group.weights.get(name, 1.0) * series[f"port:{name}"]
        storage0 = float(sum(weight * column(c)[0] for c, weight in group.storage))
        series[f"group:{group.name}"] = supply
        margin_series = supply + storage0
        scale = max(abs(storage0), float(np.max(np.abs(supply))), 1e-300)
        checks = {}
        for check in group.checks:
            bad = margin_series < -TOLERANCE * scale
            k = int(np.argmin(margin_series))
            checks[check] = {"passed": not bool(bad.any()), "margin_J": float(margin_series[k]),
                             "t_min_s": float(times[k]), "violations": _intervals(times, bad)}
        groups[group.name] = {"blocks": group.blocks, "boundary": group.boundary,
                              "weights": group.weights, "initial_storage_J": storage0,
                              "final_supply_J": float(supply[-1]), "checks": checks}
    failed = [f"{g}.{c}" for g, v in groups.items() for c, r in v["checks"].items()
              if not r["passed"]]
    return {"ports": ports, "bonds": bonds, "blocks": blocks, "groups": groups,
            "summary": {"passed": not failed, "failed": failed,
                        "checks": sum(len(v["checks"]) for v in groups.values())},
            "series": series}
