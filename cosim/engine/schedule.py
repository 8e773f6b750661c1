"""The order in which blocks are evaluated, from the feedthrough graph.

Nodes are ports. A connection is an edge from an output to an input; a
direct feedthrough is an edge from an input to an output of the same block.
A cycle in this graph is an algebraic loop: no order can evaluate it, and the
error names every port on it. Otherwise blocks are ordered so that each
feedthrough output is computed after the outputs it depends on; among the
orders that allow, data flow is followed where it can be (which is what
Gauss-Seidel needs), and diagram order breaks ties.

When two blocks depend on each other only through different ports (A.y1 ->
B.u -> B.y (feedthrough) -> A.u2 -> A.y2, with y1 independent of u2), no
block order is right, but evaluating the pair twice is: such blocks form a
group evaluated once per member, which settles exactly.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

from cosim.errors import AlgebraicLoop


@dataclass(frozen=True)
class Edge:
    """A connection between two blocks at port level."""

    src_block: int
    src_port: str
    dst_block: int
    dst_port: str


def _strongly_connected(n: int, succ: list[set[int]]) -> list[list[int]]:
    """Tarjan's algorithm, iterative; components in reverse topological order."""
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    out: list[list[int]] = []
    counter = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, iter(sorted(succ[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if index[w] == -1:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, iter(sorted(succ[w]))))
                    advanced = True
                    break
                if on_stack[w]:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp.append(w)
                    if w == v:
                        break
                out.append(sorted(comp))
    return out


def find_algebraic_loop(names: list[str], feedthrough: list[dict], edges: list[Edge]) -> None:
    """Raise :class:`AlgebraicLoop` if the port graph has a cycle.

    Parameters
    ----------
    names : list of str
        Block names by index.
    feedthrough : list of dict
        Per block: output name -> tuple of input names it depends on directly.
    edges : list of Edge
    """
    nodes: dict[tuple, int] = {}

    def node(key):
        return nodes.setdefault(key, len(nodes))

    pairs = []
    for e in edges:
        pairs.append((node((e.src_block, "out", e.src_port)), node((e.dst_block, "in", e.dst_port))))
    for b, ft in enumerate(feedthrough):
        for out, ins in ft.items():
            for i in ins:
                pairs.append((node((b, "in", i)), node((b, "out", out))))
    succ: list[set[int]] = [set() for _ in nodes]
    for a, c in pairs:
        succ[a].add(c)
    keys = {v: k for k, v in nodes.items()}
    for comp in _strongly_connected(len(nodes), succ):
        if len(comp) > 1 or comp[0] in succ[comp[0]]:
            raise AlgebraicLoop(_cycle_in(comp, succ, keys, names))


def _cycle_in(comp: list[int], succ, keys, names) -> list[str]:
    """One simple cycle through a strongly connected component, as port names."""
    members = set(comp)
    start = comp[0]
    path, seen = [start], {start}
    while True:
        nxt = min(w for w in succ[path[-1]] if w in members)
        if nxt in seen:
            path = path[path.index(nxt):]
            break
        path.append(nxt)
        seen.add(nxt)
    shown = []
    for v in path:
        b, direction, port = keys[v]
        label = f"{names[b]}.{port}"
        if not shown or shown[-1] != label:
            shown.append(label)
    return shown


def evaluation_order(n_blocks: int, feedthrough: list[dict], edges: list[Edge]) -> list[list[int]]:
    """Groups of blocks in evaluation order.

    Returns
    -------
    list of list of int
        Each group is evaluated in turn; a group of k blocks (mutually dependent
        through distinct ports) is evaluated k times.
    """
    hard: list[set[int]] = [set() for _ in range(n_blocks)]  # must come before
    soft: list[set[int]] = [set() for _ in range(n_blocks)]  # data flow
    for e in edges:
        if e.src_block == e.dst_block:
            continue
        soft[e.src_block].add(e.dst_block)
        if any(e.dst_port in ins for ins in feedthrough[e.dst_block].values()):
            hard[e.src_block].add(e.dst_block)
    # Rank blocks by data flow (cycles broken by diagram order).
    comps = _strongly_connected(n_blocks, soft)[::-1]
    rank = {b: i for i, comp in enumerate(comps) for b in comp}
    flow_rank = [rank[b] * n_blocks + b for b in range(n_blocks)]
    # Condense the hard graph and sort its components, preferring data-flow rank.
    hard_comps = _strongly_connected(n_blocks, hard)
    comp_of = {b: i for i, comp in enumerate(hard_comps) for b in comp}
    n_comp = len(hard_comps)
    indegree = [0] * n_comp
    comp_succ: list[set[int]] = [set() for _ in range(n_comp)]
    for a in range(n_blocks):
        for c in hard[a]:
            ca, cc = comp_of[a], comp_of[c]
            if ca != cc and cc not in comp_succ[ca]:
                comp_succ[ca].add(cc)
                indegree[cc] += 1
    key = [min(flow_rank[b] for b in comp) for comp in hard_comps]
    ready = [(key[i], i) for i in range(n_comp) if indegree[i] == 0]
    heapq.heapify(ready)
    groups = []
    while ready:
        _, i = heapq.heappop(ready)
        groups.append(sorted(hard_comps[i], key=lambda b: flow_rank[b]))
        for j in comp_succ[i]:
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, (key[j], j))
    return groups
