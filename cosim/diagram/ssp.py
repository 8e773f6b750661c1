"""Reading an SSP archive (``.ssp``) or a ``SystemStructure.ssd`` as a diagram document.

``cosim run system.ssp`` and ``include: system.ssp`` read the system's FMU
components as ``fmu:`` blocks (the archive unpacked once into the cache,
content-addressed), their inline or ``.ssv`` parameter values as
``parameters:``, and their connections as ``connections:`` (a
``ssc:LinearTransformation`` with no offset as a ``gain:``). The time comes from
``ssd:DefaultExperiment`` and the step from cosim's own annotation
(:mod:`cosim.export.ssp`) or libcosim's (``com.opensimulationplatform``,
``FixedStepAlgorithm baseStepSize``) when the archive has one; otherwise give
``time.step`` (``--set time.step=0.001``, or in the including YAML). SSP 1.0 and
2.0 are read. What cosim does not support is a located error naming the SSD
line: signal dictionaries, connectors of the system itself, nested systems,
map transformations, offsets, and connections of element types other than
FMU components.

Every value keeps the line of the SSD element it came from, so the diagram's
errors name ``SystemStructure.ssd:LINE`` inside the archive.
"""

from __future__ import annotations

import hashlib
import os
import xml.parsers.expat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.diagram.located import LocatedDoc
from cosim.errors import DiagramError, Location, Problem
from cosim.files import cache_folder, unzip_bounded

#: The annotation cosim writes with the base step (see cosim.export.ssp).
ANNOTATION = "org.cosim.experiment"
#: libcosim's (OSP's) annotation, whose FixedStepAlgorithm gives a base step.
OSP_ANNOTATION = "com.opensimulationplatform"


@dataclass
class _Node:
    tag: str                 # local name, namespace dropped
    attrs: dict
    line: int
    column: int
    children: list = field(default_factory=list)
    text: str = ""

    def all(self, tag: str) -> list["_Node"]:
        return [c for c in self.children if c.tag == tag]

    def one(self, tag: str) -> "_Node | None":
        found = self.all(tag)
        return found[0] if found else None


def _parse(data: bytes, label: str) -> _Node:
    """An XML document as a tree of nodes with their lines (expat, no dependency)."""
    parser = xml.parsers.expat.ParserCreate(namespace_separator="|")
    stack: list[_Node] = []
    root: list[_Node] = []

    def start(name, attrs):
        node = _Node(name.rsplit("|", 1)[-1], {k.rsplit("|", 1)[-1]: v for k, v in
                                               attrs.items()},
                     parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        (stack[-1].children if stack else root).append(node)
        stack.append(node)

    def end(name):
        stack.pop()

    def text(data):
        if stack:
            stack[-1].text += data

    parser.StartElementHandler, parser.EndElementHandler = start, end
    parser.CharacterDataHandler = text
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        raise DiagramError(Problem(f"not well-formed XML: {xml.parsers.expat.ErrorString(exc.code)}",
                                   Location(label, exc.lineno, exc.offset + 1))) from None
    return root[0]


class _Reader:
    """Turns one SSD into the data and locations of a diagram document."""

    def __init__(self, label: str, resources: Path):
        self.label, self.resources = label, resources
        self.data: dict = {"blocks": {}, "connections": []}
        self.locations: dict = {}
        #: OSP-IS: simulator -> variable -> causality, from its modelDescription.xml.
        self.causality: dict = {}
        self.problems: list[Problem] = []

    def at(self, node: _Node) -> Location:
        return Location(self.label, node.line, node.column)

    def put(self, path: tuple, node: _Node) -> None:
        self.locations[path] = self.at(node)

    def unique(self, name: str, node: _Node, what: str) -> bool:
        """Whether ``name`` names no block yet; a located problem if it does (one of
        two same-named components would be dropped)."""
        first = self.locations.get(("blocks", name))
        if first is None:
            return True
        self.problems.append(Problem(f"a second {what} named '{name}' (the first is at "
                                     f"line {first.line})", self.at(node), ("blocks", name),
                                     f"give each {what} its own name"))
        return False

    def refuse(self, node: _Node, what: str, hint: str | None = None) -> None:
        self.problems.append(Problem(f"{what} (ssd:{node.tag}): cosim does not support it",
                                     self.at(node), (), hint))

    def read(self, root: _Node) -> None:
        if root.tag != "SystemStructureDescription":
            self.problems.append(Problem(f"the root element is {root.tag}, not "
                                         "ssd:SystemStructureDescription", self.at(root)))
            return
        version = root.attrs.get("version", "")
        if version not in ("1.0", "2.0"):
            self.problems.append(Problem(f"SSP version {version!r}: cosim reads 1.0 and 2.0",
                                         self.at(root)))
        system = root.one("System")
        if system is None:
            self.problems.append(Problem("the SSD has no ssd:System", self.at(root)))
            return
        self.system(system)
        self.experiment(root.one("DefaultExperiment"), root)

    def system(self, system: _Node) -> None:
        for tag in ("SignalDictionaries", "ParameterBindings"):
            for node in system.all(tag):
                self.refuse(node, f"{tag} of the system", "bind parameters on the components")
        connectors = system.one("Connectors")
        if connectors is not None and connectors.children:
            self.refuse(connectors, "connectors of the system itself",
                        "connect the components to each other")
        elements = system.one("Elements")
        for node in (elements.children if elements is not None else []):
            if node.tag == "Component":
                self.component(node)
            elif node.tag == "System":
                self.refuse(node, "a nested system", "flatten it into one system")
            else:
                self.refuse(node, f"an element of type {node.tag}")
        connections = system.one("Connections")
        for node in (connections.children if connections is not None else []):
            self.connection(node)

    def component(self, node: _Node) -> None:
        name, source = node.attrs.get("name"), node.attrs.get("source", "")
        kind = node.attrs.get("type", "application/x-fmu-sharedlibrary")
        if not name or not source:
            self.problems.append(Problem("a component needs a name and a source", self.at(node)))
            return
        if kind != "application/x-fmu-sharedlibrary" or not source.endswith(".fmu"):
            self.refuse(node, f"component '{name}' of type {kind}", "components must be FMUs")
            return
        if not self.unique(name, node, "component"):
            return
        path = ("blocks", name)
        self.put(path, node)
        self.put(path + ("fmu",), node)
        block = {"fmu": str(self.resources / source)}
        parameters = self.parameters(node, path + ("parameters",))
        if parameters:
            block["parameters"] = parameters
        self.data["blocks"][name] = block

    def parameters(self, component: _Node, path: tuple) -> dict:
        out: dict = {}
        bindings = component.one("ParameterBindings")
        for binding in (bindings.all("ParameterBinding") if bindings is not None else []):
            if binding.attrs.get("prefix"):
                self.refuse(binding, "a parameter binding with a prefix")
                continue
            values = binding.one("ParameterValues")
            if values is not None:
                sets = values.all("ParameterSet")
            elif binding.attrs.get("source"):
                sets = self.ssv(binding)
            else:
                sets = []
            for pset in sets:
                params = pset.one("Parameters")
                for p in (params.all("Parameter") if params is not None else []):
                    value = self.value(p)
                    if value is not None:
                        out[p.attrs["name"]] = value
                        self.put(path + (p.attrs["name"],), p)
            if binding.one("ParameterMapping") is not None:
                self.refuse(binding.one("ParameterMapping"), "a parameter mapping")
        return out

    def ssv(self, binding: _Node) -> list:
        """The parameter sets of an ``.ssv`` file a binding names (inside the archive)."""
        source = binding.attrs["source"]
        path = (self.resources / source).resolve()
        if not path.is_relative_to(self.resources.resolve()) or not path.is_file():
            self.problems.append(Problem(f"parameter values file {source} is not in the "
                                         "archive", self.at(binding)))
            return []
        root = _parse(path.read_bytes(), str(path))
        return [root] if root.tag == "ParameterSet" else root.all("ParameterSet")

    def value(self, parameter: _Node):
        for child in parameter.children:
            raw = child.attrs.get("value")
            if raw is None:
                continue
            if child.tag == "Real":
                return float(raw)
            if child.tag in ("Integer", "Enumeration") and raw.lstrip("-").isdigit():
                return int(raw)
            if child.tag == "Boolean":
                return raw in ("true", "1")
            if child.tag == "String":
                return raw
        self.refuse(parameter, f"parameter '{parameter.attrs.get('name')}' without a value")
        return None

    def connection(self, node: _Node) -> None:
        a, b = node.attrs.get("startElement"), node.attrs.get("endElement")
        x, y = node.attrs.get("startConnector"), node.attrs.get("endConnector")
        if not a or not b:
            self.refuse(node, f"a connection with a connector of the system ({x} -> {y})",
                        "connect components to each other")
            return
        entry = {"from": f"{a}.{x}", "to": f"{b}.{y}"}
        for child in node.children:
            if child.tag == "LinearTransformation":
                if float(child.attrs.get("offset", 0.0)) != 0.0:
                    self.refuse(child, "a linear transformation with an offset")
                    return
                factor = float(child.attrs.get("factor", 1.0))
                if factor != 1.0:
                    entry["gain"] = factor
                    entry["check_units"] = False
            elif child.tag in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                               "EnumerationMappingTransformation"):
                self.refuse(child, "a mapping transformation")
                return
        k = len(self.data["connections"])
        self.data["connections"].append(entry)
        for key in ((), ("from",), ("to",), ("gain",), ("check_units",)):
            self.put(("connections", k) + key, node)

    def experiment(self, node: _Node | None, root: _Node) -> None:
        time: dict = {}
        where = node or root
        if node is not None:
            for key, attr in (("start", "startTime"), ("stop", "stopTime")):
                if attr in node.attrs:
                    time[key] = float(node.attrs[attr])
            for annotation in self._annotations(node):
                cosim = annotation.one("Experiment")
                fixed = (annotation.one("Algorithm") or _Node("", {}, 0, 0)).one(
                    "FixedStepAlgorithm")
                if annotation.attrs.get("type") == OSP_ANNOTATION and fixed is not None \
                        and "baseStepSize" in fixed.attrs and "step" not in time:
                    time["step"] = float(fixed.attrs["baseStepSize"])   # libcosim's step
                if annotation.attrs.get("type") == ANNOTATION and cosim is not None:
                    if "stepSize" in cosim.attrs:
                        time["step"] = float(cosim.attrs["stepSize"])
                    if cosim.attrs.get("algorithm") in ("jacobi", "gauss-seidel"):
                        self.data["algorithm"] = cosim.attrs["algorithm"]
                        self.put(("algorithm",), cosim)
        if time:
            self.data["time"] = time
            self.put(("time",), where)
            for key in time:
                self.put(("time", key), where)

    @staticmethod
    def _annotations(node: _Node) -> list:
        holder = node.one("Annotations")
        return holder.all("Annotation") if holder is not None else []


def _unpack(archive: Path) -> Path:
    """The archive unpacked into the cache, once per content (reused while it exists)."""
    digest = hashlib.sha256(archive.read_bytes()).hexdigest()[:16]
    target = cache_folder("ssp") / f"{archive.stem}-{digest}"
    if (target / "SystemStructure.ssd").is_file():
        return target
    staging = target.with_name(f".{target.name}.{os.getpid()}.partial")
    try:
        unzip_bounded(archive, staging)     # removes staging on failure
    except (OSError, zipfile.BadZipFile) as exc:
        raise DiagramError(Problem(f"cannot unpack {archive}: {exc}",
                                   Location(str(archive)))) from None
    try:
        os.replace(staging, target)
    except OSError:   # another process unpacked it meanwhile
        import shutil
        shutil.rmtree(staging, ignore_errors=True)
    return target


def read_ssp(path: Path) -> LocatedDoc:
    """The diagram document of an ``.ssp`` archive or an ``.ssd`` file.

    Raises
    ------
    DiagramError
        Located in the SSD, for everything it holds that cosim cannot run.
    """
    path = Path(path)
    if path.suffix == ".ssp":
        if not zipfile.is_zipfile(path):
            raise DiagramError(Problem(f"{path} is not an SSP archive (not a zip file)",
                                       Location(str(path))))
        folder = _unpack(path)
        ssd = folder / "SystemStructure.ssd"
        if not ssd.is_file():
            raise DiagramError(Problem(f"{path} has no SystemStructure.ssd at its root",
                                       Location(str(path))))
        label = f"{path}!SystemStructure.ssd"
    else:
        folder, ssd, label = path.parent, path, str(path)
    reader = _Reader(label, folder)
    reader.read(_parse(ssd.read_bytes(), label))
    if reader.problems:
        raise DiagramError(reader.problems)
    return LocatedDoc(reader.data, reader.locations, label)


#: OSP variable group kinds -> (cosim port kind, effort sub-group, flow sub-group).
OSP_GROUPS = {"LinearMechanicalPort": ("LinearMechanicalPort", "Force", "LinearVelocity"),
              "AngularMechanicalPort": ("AngularMechanicalPort", "Torque", "AngularVelocity")}


def read_osp(path: Path) -> LocatedDoc:
    """The diagram document of an ``OspSystemStructure.xml`` (libcosim's OSP-IS).

    Simulators become ``fmu:`` blocks (their ``InitialValues`` parameters), each
    FMU's ``<modelName>_OspModelDescription.xml`` (beside the FMU or the file) its
    power ports (``LinearMechanicalPort`` and ``AngularMechanicalPort`` groups),
    ``VariableConnection`` a connection and ``VariableGroupConnection`` a bond;
    ``BaseStepSize`` and ``StartTime`` the time (the stop time is not in OSP-IS:
    give ``time.stop``). Functions, signal groups and other group kinds are
    located errors.
    """
    path = Path(path)
    reader = _Reader(str(path), path.parent)
    root = _parse(path.read_bytes(), str(path))
    data, put = reader.data, reader.put
    if root.tag != "OspSystemStructure":
        raise DiagramError(Problem(f"the root element is {root.tag}, not OspSystemStructure",
                                   reader.at(root)))
    time: dict = {}
    for tag, key in (("StartTime", "start"), ("BaseStepSize", "step")):
        node = root.one(tag)
        if node is not None:
            time[key] = float(node.text)
            put(("time", key), node)
    if time:
        data["time"] = time
        put(("time",), root)
    algorithm = root.one("Algorithm")
    if algorithm is not None and algorithm.text.strip() not in ("fixedStep", ""):
        reader.refuse(algorithm, f"the algorithm {algorithm.text.strip()!r}",
                      "cosim steps at a fixed step")
    data["algorithm"] = "jacobi-plain"   # libcosim's fixed-step algorithm
    if root.one("Functions") is not None:
        reader.refuse(root.one("Functions"), "functions (a LinearTransformation, a sum)",
                      "put the function in an FMU or a native block of an including YAML")
    simulators = root.one("Simulators")
    for node in (simulators.children if simulators is not None else []):
        _simulator(reader, path, node)
    connections = root.one("Connections")
    data["bonds"] = []
    for node in (connections.children if connections is not None else []):
        _osp_connection(reader, node)
    if reader.problems:
        raise DiagramError(reader.problems)
    return LocatedDoc(data, reader.locations, str(path))


def _simulator(reader: _Reader, path: Path, node: _Node) -> None:
    name, source = node.attrs.get("name"), node.attrs.get("source", "")
    if not name or not source.endswith(".fmu"):
        reader.problems.append(Problem("a simulator needs a name and a .fmu source",
                                       reader.at(node)))
        return
    if not reader.unique(name, node, "simulator"):
        return
    fmu = (path.parent / source).resolve()
    block: dict = {"fmu": str(fmu)}
    where = ("blocks", name)
    reader.put(where, node)
    reader.put(where + ("fmu",), node)
    values = node.one("InitialValues")
    parameters = {}
    for initial in (values.all("InitialValue") if values is not None else []):
        value = reader.value(initial)
        if value is not None:
            parameters[initial.attrs["variable"]] = value
            reader.put(where + ("parameters", initial.attrs["variable"]), initial)
    if parameters:
        block["parameters"] = parameters
    described = _model_of(fmu)
    reader.causality[name] = {v.attrs.get("name"): v.attrs.get("causality", "local")
                              for v in (described.one("ModelVariables").children
                                        if described is not None and
                                        described.one("ModelVariables") is not None else [])}
    ports = _osp_ports(reader, fmu, described, path.parent, where)
    if ports:
        block["ports"] = ports
    reader.data["blocks"][name] = block


def _model_of(fmu: Path) -> _Node | None:
    """The modelDescription.xml of a .fmu (None if it cannot be read: the plan says why)."""
    try:
        with zipfile.ZipFile(fmu) as zf:
            return _parse(zf.read("modelDescription.xml"), str(fmu))
    except (OSError, KeyError, zipfile.BadZipFile, DiagramError):
        return None


def _osp_ports(reader: _Reader, fmu: Path, described: _Node | None, folder: Path,
               where: tuple) -> dict:
    """The power ports an FMU's OspModelDescription declares (none without one)."""
    if described is None:
        return {}
    model = described.attrs.get("modelName", fmu.stem)
    for candidate in (fmu.parent / f"{model}_OspModelDescription.xml",
                      folder / f"{model}_OspModelDescription.xml"):
        if candidate.is_file():
            break
    else:
        return {}
    root = _parse(candidate.read_bytes(), str(candidate))
    groups = root.one("VariableGroups")
    ports = {}
    for group in (groups.children if groups is not None else []):
        if group.tag not in OSP_GROUPS:
            continue   # a group cosim has no port kind for: its variables stay signals
        kind, effort, flow = OSP_GROUPS[group.tag]
        roles = {}
        for role in (effort, flow):
            sub = group.one(role)
            roles[role] = [v.attrs["ref"] for v in (sub.all("Variable") if sub else [])]
        if roles[effort] and len(roles[effort]) == len(roles[flow]):
            ports[group.attrs["name"]] = {"kind": kind, "effort": roles[effort],
                                          "flow": roles[flow]}
            reader.locations[where + ("ports", group.attrs["name"])] = \
                Location(str(candidate), group.line, group.column)
    return ports


def _osp_connection(reader: _Reader, node: _Node) -> None:
    if node.tag == "VariableConnection":
        a, b = node.all("Variable")[:2]
        # OSP-IS takes the direction from the variables' causality, not their order.
        if reader.causality.get(a.attrs["simulator"], {}).get(a.attrs["name"]) == "input":
            a, b = b, a
        entry = {"from": f"{a.attrs['simulator']}.{a.attrs['name']}",
                 "to": f"{b.attrs['simulator']}.{b.attrs['name']}"}
        k = len(reader.data["connections"])
        reader.data["connections"].append(entry)
        for key in ((), ("from",), ("to",)):
            reader.put(("connections", k) + key, node)
    elif node.tag == "VariableGroupConnection":
        a, b = node.all("VariableGroup")[:2]
        k = len(reader.data["bonds"])
        reader.data["bonds"].append({"between": [f"{a.attrs['simulator']}.{a.attrs['name']}",
                                                 f"{b.attrs['simulator']}.{b.attrs['name']}"]})
        for key in ((), ("between",), ("between", 0), ("between", 1)):
            reader.put(("bonds", k) + key, node)
    else:
        reader.refuse(node, f"a {node.tag}", "connect variables or variable groups")
