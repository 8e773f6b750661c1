"""What the audit needs to know about a run, by column name: ports, bonds, blocks, groups.

The spec is built from the plan and written into ``run.json``, so that
``cosim audit DIR`` recomputes everything from the recorded files alone.
"""

from __future__ import annotations

import ast
import operator
from dataclasses import asdict, dataclass, field

from cosim.errors import DiagramError, Problem, choices, did_you_mean


@dataclass
class PortSpec:
    """A metered power port: ``held`` inputs against the trapezoid of ``moving`` outputs."""

    name: str
    block: str
    kind: str
    sign: float
    held: list
    moving: list
    exact: str | None = None


@dataclass
class BondSpec:
    name: str
    ports: list


@dataclass
class BlockSpec:
    name: str
    ports: list
    stored: str | None = None
    dissipated: str | None = None


@dataclass
class GroupSpec:
    """A set of blocks checked for passivity at their boundary.

    Attributes
    ----------
    weights : dict
        Boundary port -> weight (rho for the human side, say).
    storage : list of [column, weight]
        Weighted columns whose values at the start make the initial storage [J].
    checks : list
        Names of the checks ("passivity").
    """

    name: str
    blocks: list
    boundary: list
    weights: dict
    storage: list
    checks: list = field(default_factory=lambda: ["passivity"])


@dataclass
class AuditSpec:
    ports: list
    bonds: list
    blocks: list
    groups: list
    base_step: float

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "AuditSpec":
        return cls([PortSpec(**p) for p in data["ports"]], [BondSpec(**b) for b in data["bonds"]],
                   [BlockSpec(**b) for b in data["blocks"]],
                   [GroupSpec(**g) for g in data["groups"]], float(data["base_step"]))


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}


def evaluate_weight(text, parameters: dict) -> float:
    """A weight: a number, or arithmetic on ``block.parameter`` names ("controller.rho").

    Raises
    ------
    ValueError
        With what is wrong, for the caller to locate.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text)
    if not isinstance(text, str):
        raise ValueError(f"a weight is a number or an expression, got {text!r}")

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](walk(node.operand))
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            key = f"{node.value.id}.{node.attr}"
            if key not in parameters:
                hint = did_you_mean(key, parameters) or f"known: {choices(parameters)}"
                raise ValueError(f"no parameter {key} ({hint})")
            return float(parameters[key])
        raise ValueError(f"cannot read {ast.unparse(node)!r}: use numbers, + - * / ** and "
                         "block.parameter names")

    try:
        return walk(ast.parse(text, mode="eval"))
    except SyntaxError:
        raise ValueError(f"cannot read the expression {text!r}") from None


def build_spec(plan) -> AuditSpec:
    """The audit spec of a plan, with the diagram's ``audit.groups`` resolved.

    Raises
    ------
    DiagramError
        For a group naming an unknown block, port or column, or a bad weight.
    """
    layout = plan.layout
    names = layout.names
    columns = layout.columns()
    ports = []
    for mp in layout.ports:
        held = mp.effort if mp.sign > 0 else mp.flow
        moving = mp.flow if mp.sign > 0 else mp.effort
        ports.append(PortSpec(f"{names[mp.block]}.{mp.name}", names[mp.block], mp.kind, mp.sign,
                              [columns[i] for i in held], [columns[i] for i in moving],
                              columns[mp.exact_energy] if mp.exact_energy is not None else None))
    bonds = [BondSpec(b.name, [ports[i].name for i in b.ports]) for b in layout.bonds]
    blocks = []
    for b, block in enumerate(plan.blocks):
        def column(name):
            return f"{block.name}.{name}" if name and name in layout.signals[b] else None
        blocks.append(BlockSpec(block.name, [p.name for p in ports if p.block == block.name],
                                column(block.stored_energy), column(block.dissipated_energy)))
    groups = _groups(plan, ports, bonds, blocks, set(columns))
    return AuditSpec(ports, bonds, blocks, groups, plan.base_step)


def _groups(plan, ports, bonds, blocks, columns) -> list:
    spec = plan.diagram.doc.data.get("audit", {}).get("groups", {}) or {}
    problems = []
    parameters = {f"{b.name}.{k}": v for b in plan.blocks for k, v in b.params.items()
                  if isinstance(v, (int, float)) and not isinstance(v, bool)}
    partner = {}
    for bond in bonds:
        a, c = bond.ports
        partner[a], partner[c] = c, a
    owner = {p.name: p.block for p in ports}
    block_names = [b.name for b in blocks]
    out = []
    for name, g in spec.items():
        path = ("audit", "groups", name)
        members = list(g.get("blocks", []))
        for k, member in enumerate(members):
            if member not in block_names:
                problems.append(Problem(f"group '{name}' names unknown block '{member}'",
                                        plan.diagram.where(path + ("blocks", k)),
                                        path + ("blocks", k), did_you_mean(member, block_names)))
        inside = set(members)
        boundary = [p.name for p in ports if p.block in inside
                    and owner.get(partner.get(p.name), None) not in inside]
        weights = {}
        for port, text in (g.get("weights") or {}).items():
            where = path + ("weights", port)
            if port not in boundary:
                problems.append(Problem(f"'{port}' is not a boundary port of group '{name}'",
                                        plan.diagram.where(where), where,
                                        did_you_mean(port, boundary)
                                        or f"boundary ports: {choices(boundary)}"))
                continue
            try:
                weights[port] = evaluate_weight(text, parameters)
            except ValueError as exc:
                problems.append(Problem(str(exc), plan.diagram.where(where), where))
        given = g.get("storage")
        if given is None:
            given = [b.stored for b in blocks if b.name in inside and b.stored]
        storage = []
        for k, item in enumerate(given):
            where = path + ("storage", k)
            col = item["signal"] if isinstance(item, dict) else item
            if col not in columns:
                problems.append(Problem(f"group '{name}': no recorded signal '{col}'",
                                        plan.diagram.where(where), where,
                                        did_you_mean(col, columns)))
                continue
            try:
                weight = evaluate_weight(item.get("weight", 1.0), parameters) \
                    if isinstance(item, dict) else 1.0
            except ValueError as exc:
                problems.append(Problem(str(exc), plan.diagram.where(where), where))
                continue
            storage.append([col, weight])
        out.append(GroupSpec(name, members, boundary, weights, storage,
                             list(g.get("checks", ["passivity"]))))
    if problems:
        raise DiagramError(problems)
    return out
