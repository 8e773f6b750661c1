"""What the audit needs to know about a run, by column name: ports, bonds, blocks, groups.

The spec is built from the plan and written into ``run.json``, so that
``cosim audit DIR`` recomputes everything from the recorded files alone.
"""

from __future__ import annotations

import ast
import operator
from dataclasses import asdict, dataclass, field

from cosim.errors import DiagramError, Problem, choices, did_you_mean


#: Default tolerance of the coupling and balance checks: a fraction of the energy scale.
DEFAULT_TOLERANCE = 0.01


@dataclass
class PortSpec:
    """A metered power port and where the block's own view of its energy comes from.

    Attributes
    ----------
    held : list of str
        Columns of the port's input, held over each base step at the sampled value.
    moving : list of str
        Columns of the port's output.
    output_held : bool
        The output is held until the block's next sample (a discrete-time block),
        not moving between samples (see ``MeteredPort.output_held``).
    exact : str or None
        Column of the block's own integral of the port power [J].
    view : {"exact", "balance", "meter"}
        The block's own view of the energy it received through this port: its exact
        integral, its storage change plus dissipation (a passive one-port block),
        or, when it can say neither, the sampled meter.
    """

    name: str
    block: str
    kind: str
    sign: float
    held: list
    moving: list
    exact: str | None = None
    output_held: bool = False
    view: str = "meter"

    @property
    def effort(self) -> list:
        """The effort columns (the held input of an admittance, the output of an impedance)."""
        return self.held if self.sign > 0 else self.moving


@dataclass
class BondSpec:
    """Two bonded ports; ``tolerance`` is the coupling check's, a fraction of the net transfer."""

    name: str
    ports: list
    tolerance: float = DEFAULT_TOLERANCE


@dataclass
class BlockSpec:
    """A block's ports and energy columns; ``tolerance`` is its balance check's."""

    name: str
    ports: list
    stored: str | None = None
    dissipated: str | None = None
    tolerance: float = DEFAULT_TOLERANCE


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
    """The audit spec of a plan, with the diagram's ``audit`` section resolved.

    Raises
    ------
    DiagramError
        For a group naming an unknown block, port or column, a bad weight, a
        tolerance for an unknown bond or block, or a block declared a passive
        one-port that is not one.
    """
    layout = plan.layout
    names = layout.names
    columns = layout.columns()
    problems = []
    blocks = []
    for b, block in enumerate(plan.blocks):
        def column(name):
            return f"{block.name}.{name}" if name and name in layout.signals[b] else None
        blocks.append(BlockSpec(block.name, [f"{block.name}.{mp.name}" for mp in layout.ports
                                             if mp.block == b],
                                column(block.stored_energy), column(block.dissipated_energy)))
        if getattr(block, "passive_one_port", False) and \
                (len(blocks[-1].ports) != 1 or blocks[-1].stored is None):
            path = plan.block_paths[block.name] + ("energy", "passive_one_port")
            problems.append(Problem(
                f"block '{block.name}' is declared a passive one-port but has "
                f"{len(blocks[-1].ports)} power port(s) and "
                f"{'a' if blocks[-1].stored else 'no'} stored-energy output",
                plan.diagram.where(path), path,
                "a passive one-port has exactly one power port and declares its stored "
                "(and dissipated) energy; otherwise declare a per-port energy output"))
    ports = []
    for mp in layout.ports:
        block = plan.blocks[mp.block]
        exact = columns[mp.exact_energy] if mp.exact_energy is not None else None
        view = "exact" if exact else "balance" if getattr(block, "passive_one_port", False) \
            else "meter"
        ports.append(PortSpec(f"{names[mp.block]}.{mp.name}", names[mp.block], mp.kind, mp.sign,
                              [columns[i] for i in mp.held], [columns[i] for i in mp.moving],
                              exact, mp.output_held, view))
    bonds = [BondSpec(b.name, [ports[i].name for i in b.ports]) for b in layout.bonds]
    _tolerances(plan, bonds, blocks, problems)
    groups = _groups(plan, ports, bonds, blocks, set(columns), problems)
    if problems:
        raise DiagramError(problems)
    return AuditSpec(ports, bonds, blocks, groups, plan.base_step)


def _tolerances(plan, bonds, blocks, problems) -> None:
    """Apply ``audit.tolerances``: ``coupling`` and ``balance`` for the whole diagram,
    ``bonds: {name: tol}`` and ``blocks: {name: tol}`` for one bond or block."""
    spec = plan.diagram.doc.data.get("audit", {}).get("tolerances", {}) or {}
    for key, items in (("coupling", bonds), ("balance", blocks)):
        if key in spec:
            for item in items:
                item.tolerance = float(spec[key])
    for key, items in (("bonds", bonds), ("blocks", blocks)):
        known = {item.name: item for item in items}
        for name, value in (spec.get(key) or {}).items():
            path = ("audit", "tolerances", key, name)
            if name not in known:
                problems.append(Problem(f"audit.tolerances.{key} names unknown "
                                        f"{key[:-1]} '{name}'", plan.diagram.where(path), path,
                                        did_you_mean(name, known)
                                        or f"known: {choices(known)}"))
                continue
            known[name].tolerance = float(value)


def _groups(plan, ports, bonds, blocks, columns, problems) -> list:
    spec = plan.diagram.doc.data.get("audit", {}).get("groups", {}) or {}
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
    return out
