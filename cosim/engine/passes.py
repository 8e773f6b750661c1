"""What each pass of a base step does to each block, decided once per plan.

Both loops (the Python one in :mod:`cosim.engine.loop` and the compiled one in
:mod:`cosim.engine.compiled`) walk these lists, so they run the same calls in
the same order. Entries name slots by index.

Output pass (``output``, and ``first`` at step 0)
    ``(slot, ratio, gathers, computes)``: a block gathers its inputs there
    only if an output needs them now; it computes its outputs under Jacobi,
    when it steps slower than the base rate, or when an output depends
    directly on an input. Under Gauss-Seidel a base-rate block publishes its
    outputs right after its update, so otherwise it is not recomputed. At
    step 0 every block computes. A group of k mutually dependent blocks is
    listed k times: it settles after k passes.
Sampling pass (``sampling``)
    ``(slot, ratio)``: blocks that will not gather again before their update
    sample their inputs once all outputs of t_n are known.
Update pass (``update``)
    ``(slot, ratio, gathers, refresh)``: under Gauss-Seidel a continuous-time
    block re-gathers just before its update, and a base-rate block publishes
    its new outputs at once (``refresh``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Passes:
    """The per-step schedule of a plan (see the module docstring)."""

    first: list[tuple[int, int, bool, bool]]
    output: list[tuple[int, int, bool, bool]]
    sampling: list[tuple[int, int]]
    update: list[tuple[int, int, bool, bool]]


def plan_passes(plan) -> Passes:
    """The passes of ``plan`` (a :class:`~cosim.engine.plan.Plan`)."""
    jacobi = plan.algorithm == "jacobi"
    slots = plan.slots
    order = [i for g in plan.groups for i in g]
    output_order = [i for g in plan.groups for _ in range(len(g)) for i in g]
    first = [(i, slots[i].ratio, slots[i].src.size > 0 and slots[i].feedthrough,
              jacobi or slots[i].ratio > 1 or slots[i].feedthrough) for i in output_order]
    output = [e for e in first if e[2] or e[3]]
    regathers = [not jacobi and not slots[i].block.discrete_time for i in order]
    sampling = [(i, slots[i].ratio) for i, again in zip(order, regathers)
                if slots[i].src.size and not again]
    update = [(i, slots[i].ratio, again and slots[i].src.size > 0,
               not jacobi and slots[i].ratio == 1) for i, again in zip(order, regathers)]
    return Passes(first, output, sampling, update)
