"""What each pass of a base step does to each block, decided once per plan.

Both loops (the Python one in :mod:`cosim.engine.loop` and the compiled one in
:mod:`cosim.engine.compiled`) walk these lists, so they run the same calls in
the same order. Entries name slots by index.

Output pass (``output``, and ``first`` at step 0)
    ``(slot, ratio, gathers, computes)``: a block gathers its inputs there
    only if an output needs them now (never under ``jacobi-plain``, the plain
    Jacobi of libcosim and ecos: outputs then see the inputs of the last step); it computes its outputs under Jacobi,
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
    its new outputs at once (``refresh``) - unless the next output pass computes
    them again anyway and no block updated after it re-gathers them, when
    nobody could see the published values.
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.engine.views import offset_in


@dataclass(frozen=True)
class Passes:
    """The per-step schedule of a plan (see the module docstring)."""

    first: list[tuple[int, int, bool, bool]]
    output: list[tuple[int, int, bool, bool]]
    sampling: list[tuple[int, int]]
    update: list[tuple[int, int, bool, bool]]


def plan_passes(plan) -> Passes:
    """The passes of ``plan`` (a :class:`~cosim.engine.plan.Plan`)."""
    plain = plan.algorithm == "jacobi-plain"
    jacobi = plain or plan.algorithm == "jacobi"
    slots = plan.slots
    order = [i for g in plan.groups for i in g]
    output_order = [i for g in plan.groups for _ in range(len(g)) for i in g]
    # Plain Jacobi (as libcosim and ecos step): no block takes the new outputs of t_n
    # before its own output, so a feedthrough output uses the inputs of t_n-1.
    first = [(i, slots[i].ratio, slots[i].src.size > 0 and slots[i].feedthrough and not plain,
              jacobi or slots[i].ratio > 1 or slots[i].feedthrough) for i in output_order]
    output = [e for e in first if e[2] or e[3]]
    regathers = [not jacobi and not slots[i].block.discrete_time for i in order]
    sampling = [(i, slots[i].ratio) for i, again in zip(order, regathers)
                if slots[i].src.size and not again]
    update = []
    for k, (i, again) in enumerate(zip(order, regathers)):
        refresh = not jacobi and slots[i].ratio == 1 and \
            not (_recomputed(slots[i]) and not _read_later(plan, i, order[k + 1:], regathers[k + 1:]))
        update.append((i, slots[i].ratio, again and slots[i].src.size > 0, refresh))
    return Passes(first, output, sampling, update)


def _recomputed(slot) -> bool:
    """Whether the next output pass computes the block's outputs again (Gauss-Seidel)."""
    return slot.ratio == 1 and slot.src.size > 0 and slot.feedthrough


def _read_later(plan, i: int, later: list[int], regathers: list[bool]) -> bool:
    """Whether a block updated after block ``i`` re-gathers one of its outputs."""
    y = plan.slots[i].y
    begin = offset_in(y, plan.s)
    end = begin + y.size
    return any(again and ((plan.slots[j].src >= begin) & (plan.slots[j].src < end)).any()
               for j, again in zip(later, regathers))
