"""Energy declarations an FMU carries in its own model description, for any diagram.

An FMU may say which of its outputs carry its stored, dissipated and supplied
energy [J], whether it is a passive one-port, and its power ports with the
output that integrates each port's power exactly, in a vendor annotation of the
tool ``cosim`` (FMI 2: ``<VendorAnnotations><Tool name="cosim">``; FMI 3:
``<Annotations><Annotation type="cosim">``)::

    <Tool name="cosim">
      <Energy stored="E_stored" dissipated="E_dissipated" passiveOnePort="true">
        <PowerPort name="flange" kind="LinearMechanicalPort" effort="F" flow="v"
                   energy="E_port"/>
      </Energy>
    </Tool>

(FMI's schema allows one element inside a tool's annotation: ``Energy`` holds the
ports.) ``effort`` and ``flow`` list FMU variables (space-separated for a vector
port).
A diagram that uses the FMU gets these without writing ``energy:`` or ``ports:``
in YAML; where it writes them too, they must agree (:func:`merge_energy`).
"""

from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import BlockConfigError, FmuError
from cosim.ports import PORT_KINDS

#: The ``energy:`` keys of a block and the attributes of ``<Energy>`` that carry them.
ENERGY_ATTRIBUTES = {"stored": "stored", "dissipated": "dissipated", "supplied": "supplied",
                     "passive_one_port": "passiveOnePort"}


@dataclass(frozen=True)
class EnergyAnnotation:
    """What an FMU declares of its energy.

    Attributes
    ----------
    energy : dict
        ``stored`` / ``dissipated`` / ``supplied``: output names; ``passive_one_port``:
        bool. Only the keys the FMU declares.
    ports : dict
        Port name -> ``{"kind", "effort": [variables], "flow": [variables],
        "energy": output or absent}``.
    """

    energy: dict = field(default_factory=dict)
    ports: dict = field(default_factory=dict)


def _model_description(path: Path) -> bytes:
    if path.is_dir():
        return (path / "modelDescription.xml").read_bytes()
    with zipfile.ZipFile(path) as archive:
        return archive.read("modelDescription.xml")


def _tool_element(root: ET.Element) -> ET.Element | None:
    for tool in root.findall("./VendorAnnotations/Tool"):          # FMI 2
        if tool.get("name") == "cosim":
            return tool
    for note in root.findall("./Annotations/Annotation"):          # FMI 3
        if note.get("type") == "cosim":
            return note
    return None


def _boolean(text: str, where: str) -> bool:
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise FmuError(f"{where}: passiveOnePort must be true or false, got {text!r}")


def read_energy_annotation(path: str | Path) -> EnergyAnnotation:
    """The ``cosim`` energy annotation of an FMU (a ``.fmu`` or a source folder).

    Returns an empty annotation for an FMU that has none.

    Raises
    ------
    FmuError
        For an annotation that cannot be read (a port without kind, effort or flow).
    """
    path = Path(path)
    try:
        root = ET.fromstring(_model_description(path))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        raise FmuError(f"cannot read the model description of {path}: {exc}") from None
    tool = _tool_element(root)
    if tool is None:
        return EnergyAnnotation()
    where = f"{path.name}: the cosim annotation"
    energy = {}
    element = tool.find("Energy")
    if element is not None:
        for key, attribute in ENERGY_ATTRIBUTES.items():
            value = element.get(attribute)
            if value is not None:
                energy[key] = _boolean(value, where) if key == "passive_one_port" else value
    ports = {}
    for port in tool.findall("./Energy/PowerPort"):
        missing = [a for a in ("name", "kind", "effort", "flow") if not port.get(a)]
        if missing:
            raise FmuError(f"{where} has a PowerPort without {', '.join(missing)}")
        ports[port.get("name")] = {"kind": port.get("kind"),
                                   "effort": port.get("effort").split(),
                                   "flow": port.get("flow").split(),
                                   **({"energy": port.get("energy")} if port.get("energy")
                                      else {})}
    return EnergyAnnotation(energy, ports)


def _variables(names, vectors: dict) -> list:
    """The FMU variables a YAML effort or flow names (vector names expanded)."""
    names = names if isinstance(names, list) else [names]
    return [v for n in names for v in (vectors.get(n) or [n])]


def merge_energy(energy: dict, ports: dict | None, vectors: dict,
                 annotation: EnergyAnnotation, fmu: str) -> tuple[dict, dict]:
    """The block's energy declarations and power ports: the YAML's and the FMU's.

    Parameters
    ----------
    energy : dict
        The YAML's ``energy:`` (keys of :data:`ENERGY_ATTRIBUTES`).
    ports : dict or None
        The YAML's ``ports:``; None or empty: the FMU's ports are the block's.
    vectors : dict
        The YAML's ``vectors:`` (vector name -> FMU variables), to compare ports.
    annotation : EnergyAnnotation
    fmu : str
        The FMU's file name, for messages.

    Returns
    -------
    (dict, dict)
        ``energy`` and ``ports`` with what the FMU declares and the YAML left out.

    Raises
    ------
    BlockConfigError
        Located (``path`` relative to the block) where the YAML says other than
        the FMU.
    """
    merged = dict(annotation.energy)
    for key, value in energy.items():
        declared = annotation.energy.get(key)
        if declared is not None and value is not None and declared != value:
            raise BlockConfigError(
                f"energy.{key} is {value!r} here, but {fmu} declares {declared!r} in its "
                "model description", None,
                f"write {declared!r} or leave energy.{key} out (the FMU's own declaration "
                "applies)", path=("energy", key))
        if value is not None:
            merged[key] = value
    if not ports:
        return merged, {name: dict(p) for name, p in annotation.ports.items()}
    by_variables = {(tuple(p["effort"]), tuple(p["flow"])): (name, p)
                    for name, p in annotation.ports.items()}
    out = {}
    for name, port in ports.items():
        port = dict(port)
        key = (tuple(_variables(port.get("effort"), vectors)),
               tuple(_variables(port.get("flow"), vectors)))
        match = by_variables.get(key) or (
            (name, annotation.ports[name]) if name in annotation.ports else None)
        if match is not None:
            declared_name, declared = match
            for field_name in ("kind", "energy"):
                mine, theirs = port.get(field_name), declared.get(field_name)
                if field_name == "kind" and mine not in PORT_KINDS:
                    continue   # an unknown kind: the plan says so, with a did-you-mean
                if mine is not None and theirs is not None and mine != theirs:
                    raise BlockConfigError(
                        f"port '{name}' has {field_name} {mine!r} here, but {fmu} declares "
                        f"{theirs!r} for its port '{declared_name}'", None,
                        f"write {theirs!r} or leave it out", path=("ports", name, field_name))
            if (key[0], key[1]) != (tuple(declared["effort"]), tuple(declared["flow"])):
                raise BlockConfigError(
                    f"port '{name}' joins {list(key[0])} and {list(key[1])} here, but {fmu} "
                    f"declares its port '{name}' with effort {declared['effort']} and flow "
                    f"{declared['flow']}", None, "name the FMU's variables, or rename the "
                    "port", path=("ports", name))
            if "energy" in declared:
                port.setdefault("energy", declared["energy"])
        out[name] = port
    return merged, out
