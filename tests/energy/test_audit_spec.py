"""The audit spec from the diagram's typed audit section: what it resolves, where it points.

Every mistake in ``audit:`` is a located problem: the file and line of the
offending value, its YAML path, and a suggestion where a name is close.
"""

from __future__ import annotations

import textwrap

import pytest

import cosim
from cosim.diagram.model import AuditTolerances, ItemTolerance, WeightedTerm
from cosim.energy.spec import build_spec
from cosim.errors import DiagramError

HEAD = """\
time: {stop: 0.01, step: 0.001}
blocks:
  mass: {type: Mass, parameters: {m: 2.0}}
  spring: {type: SpringDamper, parameters: {k: 100.0}}
bonds:
  - {between: [mass.flange, spring.flange], name: b}
audit:
"""


def load(tmp_path, audit: str):
    path = tmp_path / "d.yaml"
    path.write_text(HEAD + textwrap.indent(textwrap.dedent(audit).strip("\n"), "  ") + "\n")
    return path, cosim.load(path)


def test_the_typed_view_keeps_each_entry_and_its_yaml_path(tmp_path):
    _, diagram = load(tmp_path, """
        groups:
          g:
            blocks: [spring]
            weights: {spring.flange: 2 * mass.m}
            storage: [{signal: spring.E_spring, weight: 0.5}, mass.E_kinetic]
            checks: [lossless]
          h: {blocks: [mass]}
        tolerances: {coupling: 0.02, blocks: {mass: 0.1}}
        """)
    g, h = diagram.audit.groups
    assert (g.name, g.blocks, g.checks, g.path) == ("g", ("spring",), ("lossless",),
                                                    ("audit", "groups", "g"))
    assert g.weights == (WeightedTerm("spring.flange", "2 * mass.m",
                                      ("audit", "groups", "g", "weights", "spring.flange")),)
    assert g.storage == (WeightedTerm("spring.E_spring", 0.5, g.path + ("storage", 0)),
                         WeightedTerm("mass.E_kinetic", 1.0, g.path + ("storage", 1)))
    assert g.block_path(0) == g.path + ("blocks", 0) and g.check_path(0) == g.path + ("checks", 0)
    assert (h.storage, h.checks, h.weights) == (None, None, ())
    assert diagram.audit.tolerances == AuditTolerances(
        0.02, None, (), (ItemTolerance("mass", 0.1, ("audit", "tolerances", "blocks", "mass")),))


def test_the_spec_resolves_weights_storage_checks_and_tolerances(tmp_path):
    _, diagram = load(tmp_path, """
        groups:
          g:
            blocks: [spring]
            weights: {spring.flange: 2 * mass.m}
            storage: [{signal: spring.E_spring, weight: 0.5 / mass.m}, mass.E_kinetic]
            checks: [lossless, passivity]
          h: {blocks: [mass, spring]}
        tolerances: {coupling: 0.02, balance: 0.03, blocks: {mass: 0.1}}
        """)
    plan = diagram.plan()
    try:
        spec = build_spec(plan)
    finally:
        plan.close()
    g, h = spec.groups
    assert (g.boundary, g.weights) == (["spring.flange"], {"spring.flange": 4.0})
    assert g.storage == [["spring.E_spring", 0.25], ["mass.E_kinetic", 1.0]]
    assert g.checks == ["lossless", "passivity"]
    assert (h.boundary, h.checks) == ([], ["passivity"])
    assert h.storage == [["mass.E_kinetic", 1.0], ["spring.E_spring", 1.0]]
    assert [b.tolerance for b in spec.bonds] == [0.02]
    assert {b.name: b.tolerance for b in spec.blocks} == {"mass": 0.1, "spring": 0.03}


@pytest.mark.parametrize("audit, line, yaml_path, expected", [
    ("groups: {g: {blocks: [spring, mas]}}", 8, "audit.groups.g.blocks[1]",
     "group 'g' names unknown block 'mas' (did you mean 'mass'?)"),
    ("groups: {g: {blocks: [spring], weights: {mass.flange: 2}}}", 8,
     "audit.groups.g.weights.mass.flange",
     "'mass.flange' is not a boundary port of group 'g' (did you mean 'spring.flange'?)"),
    ("groups: {g: {blocks: [spring], weights: {spring.flange: spring.kk}}}", 8,
     "audit.groups.g.weights.spring.flange",
     "no parameter spring.kk (did you mean 'spring.k'?)"),
    ("groups:\n  g:\n    blocks: [spring]\n    storage: [spring.E_sping]", 11,
     "audit.groups.g.storage[0]",
     "group 'g': no recorded signal 'spring.E_sping' (did you mean 'spring.E_spring'?)"),
    ("groups:\n  g:\n    blocks: [spring]\n    storage:\n      - {signal: spring.E_spring, "
     "weight: 1 +}", 12, "audit.groups.g.storage[0]", "cannot read the expression '1 +'"),
    ("tolerances:\n  blocks: {sprin: 0.1}", 9, "audit.tolerances.blocks.sprin",
     "audit.tolerances.blocks names unknown block 'sprin' (did you mean 'spring'?)"),
])
def test_a_mistake_in_the_audit_section_is_located(tmp_path, audit, line, yaml_path, expected):
    path, diagram = load(tmp_path, audit)
    with pytest.raises(DiagramError) as info:
        diagram.validate()
    problem, = info.value.problems
    assert (problem.location.file, problem.location.line) == (str(path), line), str(problem)
    assert str(problem).endswith(f"{yaml_path}: {expected}"), str(problem)
