"""The FMU part of a diagram as an SSP 1.0 archive (``cosim export DIAGRAM --ssp OUT.ssp``).

The archive holds ``SystemStructure.ssd`` at its root and every FMU under
``resources/``. Each FMU block becomes an ``ssd:Component`` with a connector per
input and output variable (type and unit from its modelDescription; units
defined in ``ssd:Units`` by their SI exponents) and its diagram parameters as an
inline ``ssv:ParameterSet``. Each connection between FMU variables becomes an
``ssd:Connection`` (a gain other than 1 a ``ssc:LinearTransformation``); a bond is
its two connections. The diagram's time becomes ``ssd:DefaultExperiment``, and
its base step and algorithm an annotation of type ``org.cosim.experiment`` that
:mod:`cosim.diagram.ssp` reads back (SSP 1.0 has no place for a step), and the
step once more in libcosim's ``com.opensimulationplatform`` annotation. Every
component's parameters are one set named ``parameters`` (ecos applies the set
named at start, libcosim each component's first binding).

Native blocks cannot travel in an SSP: a diagram with any is refused unless
``partial``, and then :func:`export_ssp` says which blocks and connections were
left out.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.engine.plan import Plan
from cosim.errors import CosimError, DiagramError, Problem
from cosim.files import atomic_path
from cosim.fmu.block import FmuBlock
from cosim.units import normalize

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: The annotation that carries what SSP 1.0 has no element for: the base step.
ANNOTATION = "org.cosim.experiment"
#: libcosim's annotation of the step (it runs an SSP without a step argument then).
OSP_ANNOTATION = "com.opensimulationplatform"
#: The name of every component's parameter set.
PARAMETER_SET = "parameters"

#: SI base exponents of the unit symbols cosim's FMUs use (ssc:BaseUnit attributes).
BASE = {"m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "A": {"A": 1}, "K": {"K": 1},
        "mol": {"mol": 1}, "cd": {"cd": 1}, "rad": {"rad": 1}, "g": {"kg": 1},
        "N": {"kg": 1, "m": 1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
        "W": {"kg": 1, "m": 2, "s": -3}, "Pa": {"kg": 1, "m": -1, "s": -2},
        "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "Hz": {"s": -1}}
FACTORS = {"g": 1e-3}

# ecos and libcosim match the prefixes as written, not the namespaces: these three.
for prefix, name in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
    ET.register_namespace(prefix, name)


@dataclass
class Exported:
    """What an export wrote and what it left out.

    Attributes
    ----------
    path : Path
        The archive.
    components : list of str
        FMU blocks exported.
    left_out : list of str
        Native blocks, with why.
    dropped : list of str
        Connections that touch a block left out.
    """

    path: Path
    components: list = field(default_factory=list)
    left_out: list = field(default_factory=list)
    dropped: list = field(default_factory=list)


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _unit_element(units: ET.Element, unit: str, known: set) -> bool:
    """Define ``unit`` in ``ssd:Units`` once; False if its symbols are not known."""
    if unit in known:
        return True
    exponents: dict[str, int] = {}
    factor = 1.0
    for symbol, power in normalize(unit):
        if symbol not in BASE:
            return False
        factor *= FACTORS.get(symbol, 1.0) ** power
        for base, e in BASE[symbol].items():
            exponents[base] = exponents.get(base, 0) + e * power
    element = ET.SubElement(units, _q(SSC, "Unit"), name=unit)
    attrs = {k: str(v) for k, v in exponents.items() if v}
    if factor != 1.0:
        attrs["factor"] = repr(factor)
    ET.SubElement(element, _q(SSC, "BaseUnit"), attrs)
    known.add(unit)
    return True


def _variable_of(plan: Plan) -> dict[int, tuple[str, str]]:
    """Index in ``s`` -> (FMU block, FMU variable) for every FMU input and output."""
    out = {}
    for b, block in enumerate(plan.blocks):
        if not isinstance(block, FmuBlock):
            continue
        for variable, (signal, element) in block.element_of.items():
            slot = plan.layout.signals[b].get(signal)
            if slot is not None:
                out[slot.start + element] = (block.name, variable)
    return out


def _value_element(parent: ET.Element, ns: str, value) -> None:
    if isinstance(value, bool):
        ET.SubElement(parent, _q(ns, "Boolean"), value="true" if value else "false")
    elif isinstance(value, int):
        ET.SubElement(parent, _q(ns, "Integer"), value=str(value))
    elif isinstance(value, float):
        ET.SubElement(parent, _q(ns, "Real"), value=repr(value))
    else:
        ET.SubElement(parent, _q(ns, "String"), value=str(value))


def native_problems(simulation, plan: Plan, natives: list, partial: bool,
                    holder: str) -> list[Problem]:
    """One located problem per native block, which ``holder`` cannot hold (none when
    ``partial``: they are left out)."""
    if partial:
        return []
    return [Problem(f"block '{b.name}' is a native {b.type_name} block, which {holder} "
                    "cannot hold", simulation.where(plan.block_paths.get(b.name, ("blocks",))),
                    plan.block_paths.get(b.name, ("blocks",)),
                    "export the FMU part alone with --partial, or make the block an FMU")
            for b in natives]


def _typed(value, kind: str | None):
    """A YAML value as the FMU variable's type (``k: 100`` is a Real k = 100.0)."""
    if kind == "Real" and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if kind in ("Integer", "Enumeration") and isinstance(value, float) and value.is_integer():
        return int(value)
    if kind == "Boolean" and value in (0, 1):
        return bool(value)
    return value


def export_ssp(simulation, out: str | Path, partial: bool = False) -> Exported:
    """Write the FMU part of ``simulation`` (a :class:`cosim.pipeline.Simulation`) as SSP.

    Raises
    ------
    DiagramError
        If the diagram has native blocks and ``partial`` is False (naming them), or no
        FMU block at all.
    """
    out = Path(out)
    plan = simulation.plan()
    try:
        return _write(simulation, plan, out, partial)
    finally:
        plan.close()


def _write(simulation, plan: Plan, out: Path, partial: bool) -> Exported:
    fmus = [b for b in plan.blocks if isinstance(b, FmuBlock)]
    natives = [b for b in plan.blocks if not isinstance(b, FmuBlock)]
    problems = native_problems(simulation, plan, natives, partial, "an SSP")
    if not fmus:
        problems.append(Problem("the diagram has no FMU block: an SSP holds FMUs only",
                                simulation.where(("blocks",)), ("blocks",)))
    if problems:
        raise DiagramError(problems)
    result = Exported(out, [b.name for b in fmus],
                      [f"{b.name} ({b.type_name}: native blocks cannot travel in an SSP)"
                       for b in natives])
    root = ET.Element(_q(SSD, "SystemStructureDescription"), version="1.0",
                      name=simulation.source.stem if simulation.source else "cosim",
                      generationTool="cosim")
    system = ET.SubElement(root, _q(SSD, "System"), name="system")
    elements = ET.SubElement(system, _q(SSD, "Elements"))
    units = ET.Element(_q(SSD, "Units"))
    known: set = set()
    sources = {}
    specs = {s.name: s for s in simulation.blocks}
    for block in fmus:
        source = f"resources/{block.name}.fmu"
        sources[source] = block.fmu_path
        component = ET.SubElement(elements, _q(SSD, "Component"), name=block.name,
                                  type="application/x-fmu-sharedlibrary", source=source)
        connectors = ET.SubElement(component, _q(SSD, "Connectors"))
        for variable in block.iface.inputs + block.iface.outputs:
            kind = "input" if variable.causality == "input" else "output"
            connector = ET.SubElement(connectors, _q(SSD, "Connector"), name=variable.name,
                                      kind=kind)
            attrs = {}
            if variable.kind == "Real" and variable.unit and \
                    _unit_element(units, variable.unit, known):
                attrs["unit"] = variable.unit
            ET.SubElement(connector, _q(SSC, variable.kind if variable.kind in
                                       ("Real", "Integer", "Boolean", "String")
                                       else "Real"), attrs)
        given = specs[block.name].parameters
        if given:
            bindings = ET.SubElement(component, _q(SSD, "ParameterBindings"))
            binding = ET.SubElement(bindings, _q(SSD, "ParameterBinding"))
            values = ET.SubElement(binding, _q(SSD, "ParameterValues"))
            # One set name for every component: ecos applies the set named at start
            # (merged across components), libcosim each component's first binding.
            pset = ET.SubElement(values, _q(SSV, "ParameterSet"), version="1.0",
                                 name=PARAMETER_SET)
            params = ET.SubElement(pset, _q(SSV, "Parameters"))
            kinds = {v.name: v.kind for v in block.iface.parameters}
            for name, value in given.items():
                p = ET.SubElement(params, _q(SSV, "Parameter"), name=name)
                _value_element(p, SSV, _typed(value, kinds.get(name)))
    connections = ET.SubElement(system, _q(SSD, "Connections"))
    variable = _variable_of(plan)
    names = plan.layout.columns()
    for dst, (src, gain, _path) in sorted(plan.layout.sources.items(),
                                          key=lambda item: (item[1][2], item[0])):
        if src not in variable or dst not in variable:
            result.dropped.append(f"{names[src]} -> {names[dst]}")
            continue
        (a, x), (b, y) = variable[src], variable[dst]
        connection = ET.SubElement(connections, _q(SSD, "Connection"), startElement=a,
                                   startConnector=x, endElement=b, endConnector=y)
        if gain != 1.0:
            ET.SubElement(connection, _q(SSC, "LinearTransformation"), factor=repr(gain),
                          offset="0.0")
    if len(units):
        root.insert(1, units)
    experiment = ET.SubElement(root, _q(SSD, "DefaultExperiment"),
                               startTime=repr(plan.start), stopTime=repr(plan.stop))
    annotations = ET.SubElement(experiment, _q(SSD, "Annotations"))
    note = ET.SubElement(annotations, _q(SSC, "Annotation"), type=ANNOTATION)
    ET.SubElement(note, "Experiment", stepSize=repr(plan.base_step),
                  algorithm=plan.algorithm)
    osp = ET.SubElement(annotations, _q(SSC, "Annotation"), type=OSP_ANNOTATION)
    algorithm = ET.SubElement(osp, _q(OSP, "Algorithm"))
    ET.SubElement(algorithm, _q(OSP, "FixedStepAlgorithm"), baseStepSize=repr(plan.base_step))
    ET.indent(root)
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            for name, path in sources.items():
                zf.write(path, name)
    except OSError as exc:
        raise CosimError(f"cannot write {out}: {exc.strerror}") from None
    return result
