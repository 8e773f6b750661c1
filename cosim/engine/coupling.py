"""Corrected bonds: the ``coupling:`` of a bond, resolved to a correction element.

A bond with ``coupling: {method: nepce | passivity, ...}`` (its own, or the
diagram's top-level ``coupling:``) gets one
:class:`~cosim.blocks.bond_correction.BondCorrection` block, made here before
the signals are laid out, and wired by :meth:`cosim.engine.wiring.Wiring.bond`
onto the effort path (impedance effort -> correction -> admittance effort),
with the admittance's flow and both sides' own energy views as its inputs. It
is a native kernel block, so both loops run it, bit-identically, and the
recorder keeps its outputs for the audit. ``zoh`` (the default) adds nothing.

What each method assumes, and costs:

* both correct the effort the admittance side receives by a damping on its
  flow; they need the two sides to step at one rate;
* the residual is measured from the sides' own views where the blocks report
  them (an exact port integral, or storage plus dissipation of a passive
  one-port), else from the sampled meter, which under Gauss-Seidel does not
  see everything the coupling creates (see :mod:`cosim.energy.audit`);
* a bounded damping (``max_damping``) keeps the correction stable: the
  explicit damping c on a mass m held over a step h is stable for c h / m < 2;
* where the admittance's flow depends directly on its effort (a feedthrough
  D = d flow / d effort), the correction uses the flow of the last sample (one
  step late) to avoid an algebraic loop, and its damping then feeds back through
  D: keep max_damping x D below 1 (at 1 it runs away, and the audit shows it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from cosim.blocks.bond_correction import BondCorrection
from cosim.block import BlockConfigError, own_view
from cosim.diagram.model import BondSpec, Diagram
from cosim.engine.signals import parse_ref
from cosim.errors import ProblemCollector, choices, did_you_mean
from cosim.ports import PORT_KINDS


@dataclass
class CorrectedBond:
    """A bond with a correction element.

    Attributes
    ----------
    bond : str
        The bond's name.
    block : BondCorrection
    method : str
    view_a, view_z : list of str
        Outputs of the admittance (impedance) side that make its own view of the
        port energy, summed; empty when the correction meters the port itself.
    """

    bond: str
    block: BondCorrection
    method: str
    view_a: list
    view_z: list


def correction_name(bond: str) -> str:
    """The name of a bond's correction block: ``contact`` -> ``contact_coupling``."""
    return re.sub(r"[^A-Za-z0-9_]", "_", bond) + "_coupling"


def _own_view(block, port) -> list:
    """The outputs whose sum is the block's own view of the energy into ``port``
    (none: the element meters the port)."""
    view = own_view(block, port)
    if view == "exact":
        return [port.exact_energy]
    if view == "balance":
        return [n for n in (block.stored_energy, block.dissipated_energy) if n]
    return []


def _end(text: str, by_name: dict):
    """(block, power port) a bond end names, or None (the wiring reports why)."""
    ref = parse_ref(text)
    block = by_name.get(ref.block)
    if block is None:
        return None
    ref = parse_ref(text, [s.name for s in block.input_signals + block.output_signals]
                    + [p.name for p in block.ports])
    port = next((p for p in block.ports if p.name == ref.port), None)
    return (block, port) if port is not None else None


def plan_corrections(diagram: Diagram, blocks: list, ratios: list, base_step: float,
                     problems: ProblemCollector) -> dict[str, CorrectedBond]:
    """A correction element for every bond whose coupling asks for one.

    Parameters
    ----------
    diagram : Diagram
    blocks, ratios : list
        The diagram's instantiated blocks and their steps over the base step.
    base_step : float
        [s]
    problems : ProblemCollector
        Receives a located problem for a coupling that cannot be built.

    Returns
    -------
    dict
        Bond name -> :class:`CorrectedBond`.
    """
    by_name = {b.name: b for b in blocks}
    rate = {b.name: r for b, r in zip(blocks, ratios)}
    bond_names = [b.name for b in diagram.bonds]
    for name, coupling in diagram.coupling_by_bond.items():
        if name not in bond_names:
            problems.add(f"coupling.bonds names unknown bond '{name}'",
                         diagram.where(coupling.path), coupling.path,
                         did_you_mean(name, bond_names) or f"bonds: {choices(bond_names)}")
    out: dict[str, CorrectedBond] = {}
    for spec in diagram.bonds:
        coupling = spec.coupling
        if coupling is None or coupling.method == "zoh":
            continue
        corrected = _correction(diagram, spec, by_name, rate, base_step, problems)
        if corrected is not None:
            out[spec.name] = corrected
            by_name[corrected.block.name] = corrected.block
    return out


def _correction(diagram: Diagram, spec: BondSpec, by_name: dict, rate: dict,
                base_step: float, problems: ProblemCollector) -> CorrectedBond | None:
    coupling = spec.coupling
    where = diagram.where(coupling.path)
    ends = [_end(text, by_name) for text in spec.ports]
    if None in ends:
        return None  # an unknown block or port: the wiring says which
    (block_1, port_1), (block_2, port_2) = ends
    inputs_1 = {s.name for s in block_1.input_signals}
    inputs_2 = {s.name for s in block_2.input_signals}
    effort_in_1 = port_1.effort[0][0] in inputs_1
    if effort_in_1 == (port_2.effort[0][0] in inputs_2) or port_1.size != port_2.size:
        return None  # causality or size: the wiring reports it
    (a_block, a_port), (z_block, z_port) = ((ends[0], ends[1]) if effort_in_1
                                            else (ends[1], ends[0]))
    name = correction_name(spec.name)
    if name in by_name:
        problems.add(f"bond '{spec.name}' needs a correction block named '{name}', which is "
                     "the name of a block of the diagram", where, coupling.path,
                     f"rename block '{name}'")
        return None
    if rate[a_block.name] != rate[z_block.name]:
        problems.add(f"coupling {coupling.method} of bond '{spec.name}' needs both sides to "
                     f"step at one rate: '{a_block.name}' steps every {rate[a_block.name]} "
                     f"base steps, '{z_block.name}' every {rate[z_block.name]}", where,
                     coupling.path, "give both blocks the same step:, or use method: zoh")
        return None
    kind = PORT_KINDS.get(a_port.kind)
    units = (kind.effort_unit, kind.flow_unit) if kind else ("", "")
    if coupling.max_damping is None:
        problems.add(f"coupling {coupling.method} of bond '{spec.name}' needs max_damping "
                     f"[{units[0]}/({units[1]})]: the largest damping the correction may add",
                     where, coupling.path,
                     "take it well above k h / 2 of the stiffest spring across the bond and "
                     "below 2 m / h of the lightest mass on its admittance side")
        return None
    effort_inputs = {n for n, _ in a_port.effort}
    flow_names = {n for n, _ in a_port.flow}
    flow_feedthrough = not any(set(s.feedthrough) & effort_inputs
                               for s in a_block.output_signals if s.name in flow_names)
    view_a, view_z = _own_view(a_block, a_port), _own_view(z_block, z_port)
    step = rate[a_block.name] * base_step
    try:
        block = BondCorrection(name, {
            "method": coupling.method, "gain": coupling.gain,
            "max_damping": coupling.max_damping, "step": step,
            "view_a": bool(view_a), "view_z": bool(view_z),
            "held_a": bool(a_block.discrete_time), "held_z": bool(z_block.discrete_time),
            "size": a_port.size, "flow_feedthrough": flow_feedthrough,
            "effort_unit": units[0], "flow_unit": units[1]}, step)
    except BlockConfigError as exc:
        problems.add(str(exc), where, coupling.path, exc.suggestion)
        return None
    return CorrectedBond(spec.name, block, coupling.method, view_a, view_z)
