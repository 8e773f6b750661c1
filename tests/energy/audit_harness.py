"""A property-based harness for the coupling check of the energy audit.

Every case is a small closed diagram of two passive blocks bonded by one power bond,
built deterministically from an integer seed (:func:`make_case`), under Gauss-Seidel
or Jacobi, at a random base step, with the impedance stepping at one or two base
steps and sometimes a timed event on a parameter. Either on a line:

* an admittance side (effort in): a native ``Mass``, or the ``fmus/msd`` FMU as a
  pure mass or with its internal spring;
* an impedance side (flow in): a native ``SpringDamper`` or the one-sided
  ``LineWall`` of tests/support.py;

or in the plane:

* the admittance is the ``Mass2D`` of tests/support.py (b = 0, ``F_ext`` left at 0);
* the impedance is the ``fmus/wall`` FMU (Kelvin-Voigt, law 0) with a random
  surface point and (unnormalised) normal, the mass thrown at it with a sideways
  velocity too.

Each side declares its energy or not: a native block by its class (this module
derives variants that say less), an FMU by its own ``cosim`` annotation (the FMU as
it is, ``annotated``) and by the YAML, or by the YAML alone: a ``bare`` copy without
the annotation (:func:`fmu_path`). What a side declared is recorded
(:func:`declarations`) and the view the audit took of its port is checked against
the declaration rule (:func:`expected_view`).

For a closed system of two blocks the energy the coupling created is the energy the
whole co-simulated system gained, less the work of the events:

    created_ref = sum over blocks [H(T) - H(0) + D(T)] - W_events,

each term computed here from the recorded states and held inputs by the block's law
(:func:`reference_created`), never from the audit nor from the blocks' energy
outputs. The audit's verdict on the bond (``checks.coupling.status``) is then judged
against it (:func:`reference_verdict`) and tabulated (:func:`confusion`).

``python -m tests.energy.audit_harness 1000`` (from the repository root) runs seeds
0..999 and prints the confusion table, the cases by evidence and by declaration, the
false passes, the views off the declaration rule and the inaccurate own views.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import cosim
from cosim import Block, scratch
from cosim.blocks.mechanics import Mass, SpringDamper
from tests.support import LineWall, Mass2D, without_energy_annotation

ROOT = Path(__file__).resolve().parents[2]
#: The source FMUs: msd (F in, x and v out, exact port integral E_port, its own
#: spring k and damper c) and the wall (p and v in, F out, 2-D vectors).
FMUS = {"msd": ROOT / "fmus" / "msd", "wall": ROOT / "fmus" / "wall"}
#: The wall FMU's scalars grouped as the native Wall's vectors (wall_fmu.yaml).
WALL_VECTORS = "{p: [p_x, p_y], v: [v_x, v_y], F: [F_x, F_y]}"
#: Each FMU's power port as the YAML writes it (the wall's over WALL_VECTORS).
FMU_PORTS = {"msd": ("flange", "F", "v"), "wall": ("contact", "F", "v")}

#: This module as the diagrams name it (also when it runs as ``__main__``).
MODULE = "tests.energy.audit_harness"
BOND = "bond"
ADMITTANCE, IMPEDANCE = "mass", "load"

#: The statuses of a coupling check (rows of the table) and the reference verdicts
#: (columns).
STATUSES = ("passed", "failed", "unverified")
WITHIN, CREATED, DESTROYED = "within tolerance", "created beyond", "destroyed beyond"
VERDICTS = (WITHIN, CREATED, DESTROYED)
#: The views that are a block's own account of its port energy, for the accuracy check.
OWN_VIEWS = ("exact", "balance")

#: The reference's accuracy band: a fraction of tolerance x net, at least FLOOR [J].
BAND, FLOOR = 0.05, 1e-9
#: Stability of the explicit coupling: k (r h)^2 / m and c (r h) / m at most these
#: (r h the impedance's own step).
STIFFNESS_NUMBER, DAMPING_NUMBER = 0.05, 0.5
#: Under Jacobi an undamped bond multiplies the energy by (1 + k h^2/m) per step: the
#: number of steps is capped so that this stays below e^JACOBI_GROWTH (20 x).
JACOBI_GROWTH = 3.0
#: Base step and run length bounds: h [s], steps.
H_RANGE, STEPS_RANGE = (1e-4, 5e-3), (200, 3000)
#: The share of cases in the plane (Mass2D against the wall FMU), and of FMU sides
#: that are bare copies (no annotation: the YAML alone declares their energy).
PLANAR_SHARE, BARE_SHARE = 0.25, 0.6


# ----------------------------------------------------------------- the test blocks

def variant(base: type[Block], name: str, passive: bool, keep_energy: bool) -> type[Block]:
    """A subclass of ``base`` that declares other energy metadata.

    Parameters
    ----------
    base : type
        A block class with one power port.
    name : str
        The subclass's name (``type: tests.energy.audit_harness:<name>`` in YAML).
    passive : bool
        Its ``passive_one_port``.
    keep_energy : bool
        True: it keeps ``base``'s stored and dissipated energy outputs [J]; False: it
        declares neither.

    Returns
    -------
    type
        The same dynamics, with that metadata.
    """
    attributes = {"passive_one_port": passive, "type_name": f"harness.{name}",
                  "__module__": MODULE,
                  "__doc__": f"{base.__name__}, "
                             + ("declared a passive one-port" if passive
                                else "not declared a passive one-port")
                             + ("" if keep_energy else ", with no energy outputs declared")
                             + "."}
    if not keep_energy:
        attributes.update(stored_energy=None, dissipated_energy=None)
    return type(name, (base,), attributes)


MassNotPassive = variant(Mass, "MassNotPassive", passive=False, keep_energy=True)
MassNoEnergy = variant(Mass, "MassNoEnergy", passive=False, keep_energy=False)
SpringDamperNotPassive = variant(SpringDamper, "SpringDamperNotPassive", False, True)
SpringDamperNoEnergy = variant(SpringDamper, "SpringDamperNoEnergy", False, False)
LineWallNotPassive = variant(LineWall, "LineWallNotPassive", passive=False, keep_energy=True)
LineWallNoEnergy = variant(LineWall, "LineWallNoEnergy", passive=False, keep_energy=False)
#: Mass2D declares its kinetic energy only (no dissipation, no passive_one_port): a
#: lossless mass (b = 0) may say it is a passive one-port.
Mass2DPassive = variant(Mass2D, "Mass2DPassive", passive=True, keep_energy=True)
Mass2DNoEnergy = variant(Mass2D, "Mass2DNoEnergy", passive=False, keep_energy=False)

#: Native model -> what it declares -> its class.
NATIVE_CLASSES = {
    "Mass": {"passive one-port": Mass, "not passive": MassNotPassive,
             "no energy": MassNoEnergy},
    "SpringDamper": {"passive one-port": SpringDamper, "not passive": SpringDamperNotPassive,
                     "no energy": SpringDamperNoEnergy},
    "LineWall": {"passive one-port": LineWall, "not passive": LineWallNotPassive,
                 "no energy": LineWallNoEnergy},
    "Mass2D": {"stored only": Mass2D, "passive one-port": Mass2DPassive,
               "no energy": Mass2DNoEnergy},
}


def type_name(cls: type[Block]) -> str:
    """The YAML ``type:`` of a native class: its registered name (``Mass``,
    ``test.LineWall``), or ``module:Class`` for the variants of this module."""
    return f"{MODULE}:{cls.__name__}" if cls.__module__ == MODULE else cls.type_name


#: Native model -> what it declares -> the YAML type naming that class.
NATIVE_TYPES = {model: {declared: type_name(cls) for declared, cls in classes.items()}
                for model, classes in NATIVE_CLASSES.items()}

_STORED, _BOTH = {"stored": "E_stored"}, {"stored": "E_stored", "dissipated": "E_dissipated"}
#: What the YAML may declare of an FMU: key -> (its ``energy:`` mapping or None, the
#: output its port's ``energy:`` names or None).
YAML_DECLARATIONS = {
    "energy+E_port": (_BOTH, "E_port"),
    "energy": (_BOTH, None),
    "passive one-port": ({**_BOTH, "passive_one_port": True}, None),
    "not passive": ({**_BOTH, "passive_one_port": False}, None),
    "stored": (_STORED, None),
    "E_port": (None, "E_port"),
    "none": (None, None),
}
#: The YAML declarations each FMU can take (the wall has no port-energy output).
FMU_DECLARATIONS = {"msd": tuple(YAML_DECLARATIONS),
                    "wall": tuple(k for k, (_, port) in YAML_DECLARATIONS.items()
                                  if port is None)}
FMU_VARIANTS = ("annotated", "bare")


# ----------------------------------------------------------------- the FMUs

#: Per process: the folder holding the bare copies, and each FMU's copy.
_BARE: dict = {}


def fmu_path(model: str, fmu: str) -> Path:
    """The source folder of FMU ``model`` (``msd`` or ``wall``) as a case uses it.

    ``annotated``: the FMU of the checkout, with its ``cosim`` energy annotation;
    ``bare``: a copy without it (:func:`tests.support.without_energy_annotation`),
    made once per process in a scratch folder of the process (removed at its exit).
    The copy builds into its own cached binary (a second process's copy has the same
    contents, so the same cache entry).
    """
    if fmu == "annotated":
        return FMUS[model]
    if model not in _BARE:
        if "folder" not in _BARE:
            _BARE["folder"] = scratch.folder("harness")
        _BARE[model] = without_energy_annotation(FMUS[model], _BARE["folder"])
    return _BARE[model]


def _adopt(bare: dict) -> None:
    """Pool initializer: use the parent's bare copies instead of making new ones."""
    _BARE.update(bare)


def annotation(path: Path) -> dict:
    """What the ``cosim`` annotation of a source FMU's model description declares, read
    here with ElementTree (not by cosim): ``{stored, dissipated, supplied: output or
    None, passive_one_port: bool or None, ports: {name: port energy output or None}}``,
    or an empty dict for an FMU without one."""
    root = ET.parse(Path(path) / "modelDescription.xml").getroot()
    tools = [t for t in root.findall("./VendorAnnotations/Tool") if t.get("name") == "cosim"]
    if not tools or tools[0].find("Energy") is None:
        return {}
    energy = tools[0].find("Energy")
    one_port = energy.get("passiveOnePort")
    return {"stored": energy.get("stored"), "dissipated": energy.get("dissipated"),
            "supplied": energy.get("supplied"),
            "passive_one_port": None if one_port is None else one_port in ("true", "1"),
            "ports": {p.get("name"): p.get("energy") for p in energy.findall("PowerPort")}}


#: The annotation each FMU of the checkout carries.
ANNOTATIONS = {model: annotation(path) for model, path in FMUS.items()}


def accepts(model: str, fmu: str, declared: str) -> bool:
    """Whether the YAML declaration ``declared`` may be written for that FMU: anything
    for a bare copy; for an annotated FMU only what agrees with its annotation (where
    both say a value, the same one: else it is a diagram error, not a case)."""
    if fmu == "bare":
        return True
    energy, port_energy = YAML_DECLARATIONS[declared]
    note = ANNOTATIONS[model]
    port = FMU_PORTS[model][0]
    agrees = all(note.get(key) is None or note[key] == value
                 for key, value in (energy or {}).items())
    theirs = note["ports"].get(port)
    return agrees and (port_energy is None or theirs is None or theirs == port_energy)


# ----------------------------------------------------------------- the cases

@dataclass(frozen=True)
class Side:
    """One block of a case.

    Attributes
    ----------
    model : {"Mass", "msd", "Mass2D", "SpringDamper", "LineWall", "wall"}
        Its law (``msd``: the FMU, a pure mass when its ``k`` is 0; ``wall``: the
        wall FMU).
    declared : str
        What energy metadata the diagram gives it: a key of ``NATIVE_CLASSES[model]``
        for a native block, of :data:`YAML_DECLARATIONS` (the YAML's) for an FMU.
    parameters : dict
        Its parameters as the YAML gives them [SI units].
    ratio : int
        Its step in base steps.
    fmu : {"annotated", "bare"} or None
        For an FMU: whether it carries its own energy annotation.
    """

    model: str
    declared: str
    parameters: dict
    ratio: int = 1
    fmu: str | None = None

    @property
    def stiffness_key(self) -> str:
        """The name of its stiffness parameter [N/m] (impedances)."""
        return "stiffness" if self.model == "wall" else "k"

    @property
    def damping_key(self) -> str:
        """The name of its damping parameter [N s/m] (impedances)."""
        return "damping" if self.model == "wall" else "c"

    def label(self) -> str:
        """``model[declared]``, with the FMU's variant."""
        return f"{self.model}[{self.fmu + ': ' if self.fmu else ''}{self.declared}]"


@dataclass(frozen=True)
class Event:
    """A timed event: at base step ``step`` set ``block.parameter`` to ``value``."""

    step: int
    block: str
    parameter: str
    value: float


@dataclass(frozen=True)
class Case:
    """A generated diagram: two bonded blocks, the algorithm, the step and an event.

    Attributes
    ----------
    seed : int
    admittance, impedance : Side
        The blocks named ``mass`` and ``load``.
    algorithm : {"gauss-seidel", "jacobi"}
    h : float
        Base step [s].
    n_steps : int
        Base steps in the run (a multiple of the impedance's ratio).
    event : Event or None
    """

    seed: int
    admittance: Side
    impedance: Side
    algorithm: str
    h: float
    n_steps: int
    event: Event | None = None

    @property
    def stop(self) -> float:
        """Run length [s]."""
        return self.n_steps * self.h

    @property
    def planar(self) -> bool:
        """Whether the case is in the plane (Mass2D against the wall FMU)."""
        return self.impedance.model == "wall"

    def side(self, name: str) -> Side:
        """The side whose block is named ``name``."""
        return self.admittance if name == ADMITTANCE else self.impedance

    def parameter(self, name: str, key: str, step: int) -> float:
        """Parameter ``key`` of block ``name`` in force at base step ``step``."""
        e = self.event
        if e is not None and e.block == name and e.parameter == key and step >= e.step:
            return e.value
        return self.side(name).parameters[key]

    def label(self) -> str:
        """A one-line description: sides, declarations, algorithm, step, event."""
        ratio = f" every {self.impedance.ratio}" if self.impedance.ratio > 1 else ""
        event = f", event {self.event.block}.{self.event.parameter}" if self.event else ""
        return (f"{self.admittance.label()} / {self.impedance.label()}{ratio}, "
                f"{self.algorithm}, h={self.h:.3g} s x {self.n_steps}{event}")


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """A draw uniform in log between ``low`` and ``high`` (same units)."""
    return float(math.exp(rng.uniform(math.log(low), math.log(max(low, high)))))


def _draw_fmu_declaration(rng: np.random.Generator, model: str) -> tuple[str, str]:
    """(variant, YAML declaration) of an FMU side: a bare copy (BARE_SHARE) with any
    declaration, or the annotated FMU with one that agrees with its annotation."""
    fmu = "bare" if rng.random() < BARE_SHARE else "annotated"
    choices = [d for d in FMU_DECLARATIONS[model] if accepts(model, fmu, d)]
    return fmu, str(rng.choice(choices))


def _draw_admittance(rng: np.random.Generator) -> Side:
    """The effort-in block on the line: native Mass, msd as a pure mass (k = 0) or
    with a spring."""
    model = str(rng.choice(["Mass", "msd-mass", "msd-spring"]))
    m = float(rng.uniform(0.2, 5.0))
    if model == "Mass":
        declared = str(rng.choice(list(NATIVE_CLASSES["Mass"])))
        return Side("Mass", declared, {"m": m, "x0": 0.0, "v0": 0.0})
    fmu, declared = _draw_fmu_declaration(rng, "msd")
    k = 0.0 if model == "msd-mass" else _log_uniform(rng, 10.0, 2e3)
    return Side("msd", declared, {"m": m, "k": k, "c": 0.0, "x0": 0.0, "v0": 0.0}, fmu=fmu)


def _draw_damping(rng: np.random.Generator) -> float:
    """An impedance's damping [N s/m]: 0 in 30 % of the cases, else up to 50."""
    return 0.0 if rng.random() < 0.3 else float(rng.uniform(0.0, 50.0))


def _draw_ratio(rng: np.random.Generator) -> int:
    """The impedance's step in base steps: 2 in 30 % of the cases."""
    return 2 if rng.random() < 0.3 else 1


def _draw_impedance(rng: np.random.Generator) -> Side:
    """The flow-in block on the line: SpringDamper or LineWall, stepping every 1 or 2
    base steps."""
    model = str(rng.choice(["SpringDamper", "LineWall"]))
    declared = str(rng.choice(list(NATIVE_CLASSES[model])))
    c, ratio = _draw_damping(rng), _draw_ratio(rng)
    if model == "SpringDamper":
        parameters = {"k": _log_uniform(rng, 10.0, 5e4), "c": c,
                      "s0": float(rng.uniform(-0.05, 0.05))}
    else:
        parameters = {"k": _log_uniform(rng, 1e3, 1e5), "c": c}
    return Side(model, declared, parameters, ratio)


def _draw_planar(rng: np.random.Generator) -> tuple[Side, Side]:
    """Mass2D (b = 0) and the wall FMU (Kelvin-Voigt) through a random point near the
    origin with a random normal of length 0.5..2 (the FMU normalises it)."""
    m = float(rng.uniform(0.2, 5.0))
    mass = Side("Mass2D", str(rng.choice(list(NATIVE_CLASSES["Mass2D"]))),
                {"m": m, "b": 0.0, "p0": [0.0, 0.0], "v0": [0.0, 0.0]})
    fmu, declared = _draw_fmu_declaration(rng, "wall")
    angle, length = float(rng.uniform(0.0, 2 * math.pi)), float(rng.uniform(0.5, 2.0))
    c, ratio = _draw_damping(rng), _draw_ratio(rng)
    wall = Side("wall", declared, {
        "law": 0, "point_x": float(rng.uniform(-0.5, 0.5)),
        "point_y": float(rng.uniform(-0.5, 0.5)),
        "normal_x": length * math.cos(angle), "normal_y": length * math.sin(angle),
        "stiffness": _log_uniform(rng, 1e3, 1e5), "damping": c}, ratio, fmu)
    return mass, wall


def _step_bound(admittance: Side, impedance: Side) -> float:
    """The largest base step [s] that keeps the explicit coupling stable."""
    m = admittance.parameters["m"]
    k, c = (impedance.parameters[impedance.stiffness_key],
            impedance.parameters[impedance.damping_key])
    bound = math.sqrt(STIFFNESS_NUMBER * m / k)
    if c > 0:
        bound = min(bound, DAMPING_NUMBER * m / c)
    return bound / impedance.ratio


def wall_frame(side: Side) -> tuple[np.ndarray, np.ndarray]:
    """The wall FMU's surface point [m] and unit normal (into free space)."""
    p = side.parameters
    normal = np.array([p["normal_x"], p["normal_y"]])
    return np.array([p["point_x"], p["point_y"]]), normal / math.sqrt(normal @ normal)


def _initial_state(rng: np.random.Generator, impedance: Side, stop: float) -> dict:
    """The mass's initial state. Against a wall: towards it, at most stop / 2 away at
    its normal speed (the msd's spring, centred on the line wall, only brings it
    sooner); in the plane also with a tangential velocity. On the spring: anywhere
    near the origin. x0 [m], v0 [m/s] (p0, v0 vectors in the plane)."""
    if impedance.model == "SpringDamper":
        return {"x0": float(rng.uniform(-0.05, 0.05)), "v0": float(rng.uniform(-1.0, 1.0))}
    v0 = float(rng.uniform(0.1, 1.0))
    gap = v0 * stop * float(rng.uniform(0.0, 0.5))
    if impedance.model == "LineWall":
        return {"x0": -gap, "v0": v0}
    point, n = wall_frame(impedance)
    tangent = np.array([-n[1], n[0]])
    along, sideways = float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-1.0, 1.0))
    p0 = point + gap * n + along * tangent
    v = -v0 * n + sideways * tangent
    return {"p0": [float(p0[0]), float(p0[1])], "v0": [float(v[0]), float(v[1])]}


def _draw_event(rng: np.random.Generator, admittance: Side, impedance: Side, h: float,
                n_steps: int) -> Event | None:
    """Sometimes (30 %) an event changing the impedance's stiffness or the mass's m
    mid-run, at a sample of the block (a multiple of its ratio), within the stability
    bounds."""
    if rng.random() >= 0.3:
        return None
    choices = [(ADMITTANCE, "m"), (IMPEDANCE, impedance.stiffness_key)]
    block, parameter = choices[int(rng.integers(len(choices)))]
    ratio = impedance.ratio if block == IMPEDANCE else 1
    step = ratio * int(rng.integers(int(0.2 * n_steps) // ratio, int(0.8 * n_steps) // ratio))
    old = (admittance if block == ADMITTANCE else impedance).parameters[parameter]
    new = old * float(rng.uniform(0.5, 2.0))
    rh = impedance.ratio * h
    k, c = (impedance.parameters[impedance.stiffness_key],
            impedance.parameters[impedance.damping_key])
    if parameter == "m":   # heavy enough for the coupling to stay stable
        new = max(new, 0.2, k * rh * rh / STIFFNESS_NUMBER, c * rh / DAMPING_NUMBER)
    else:
        new = min(new, STIFFNESS_NUMBER * admittance.parameters["m"] / (rh * rh))
    return Event(step, block, parameter, new)


def make_case(seed: int) -> Case:
    """The case of ``seed``: every draw from ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    seed : int
        Any non-negative integer.

    Returns
    -------
    Case
        Sides (in the plane in PLANAR_SHARE of the cases), algorithm, base step h in
        [1e-4, 5e-3] s (within the stability bound), 200..3000 steps (fewer under
        Jacobi when k h^2 / m is large), an event in 30 % of the cases.
    """
    rng = np.random.default_rng(seed)
    algorithm = str(rng.choice(["gauss-seidel", "jacobi"]))
    if rng.random() < PLANAR_SHARE:
        admittance, impedance = _draw_planar(rng)
    else:
        admittance, impedance = _draw_admittance(rng), _draw_impedance(rng)
    h = _log_uniform(rng, H_RANGE[0], min(H_RANGE[1], _step_bound(admittance, impedance)))
    low, high = STEPS_RANGE
    if algorithm == "jacobi":
        growth = (impedance.parameters[impedance.stiffness_key] * h * h
                  / admittance.parameters["m"])
        high = int(min(high, max(low, JACOBI_GROWTH / growth)))
    n_steps = int(rng.integers(low, high + 1))
    n_steps -= n_steps % impedance.ratio
    admittance = replace(admittance, parameters={
        **admittance.parameters,
        **_initial_state(rng, impedance, n_steps * h)})
    event = _draw_event(rng, admittance, impedance, h, n_steps)
    return Case(seed, admittance, impedance, algorithm, h, n_steps, event)


# ----------------------------------------------------------------- declarations

def declarations(side: Side) -> dict:
    """What ``side`` declared of its energy, as the audit's rule reads it.

    A native block: its class's attributes. An FMU: its annotation (if ``annotated``;
    :data:`ANNOTATIONS`, read independently of cosim) completed by the YAML's
    ``energy:`` and port ``energy:`` (a bare copy: the YAML's alone).

    Returns
    -------
    dict
        ``stored``, ``dissipated``, ``supplied`` (bool: an output is named),
        ``passive_one_port`` (bool or None: not said), ``port_energy`` (bool: the
        port names an exact energy output), ``ports`` (number of power ports),
        ``discrete_time`` (bool), ``source`` (where it came from).
    """
    if side.fmu is None:
        cls = NATIVE_CLASSES[side.model][side.declared]
        return {"stored": bool(cls.stored_energy),
                "dissipated": bool(getattr(cls, "dissipated_energy", None)),
                "supplied": bool(getattr(cls, "supplied_energy", None)),
                "passive_one_port": getattr(cls, "passive_one_port", None),
                "port_energy": any(p.exact_energy for p in cls.power_ports),
                "ports": len(cls.power_ports), "discrete_time": bool(cls.discrete_time),
                "source": "class"}
    note = ANNOTATIONS[side.model] if side.fmu == "annotated" else {}
    energy, port_energy = YAML_DECLARATIONS[side.declared]
    merged = {key: note.get(key) for key in ("stored", "dissipated", "supplied",
                                             "passive_one_port")}
    merged.update({key: value for key, value in (energy or {}).items() if value is not None})
    port = FMU_PORTS[side.model][0]
    exact = port_energy or (note.get("ports") or {}).get(port)
    sources = [s for s, said in (("annotation", bool(note)),
                                 ("yaml", energy is not None or port_energy is not None))
               if said]
    return {"stored": bool(merged["stored"]), "dissipated": bool(merged["dissipated"]),
            "supplied": bool(merged["supplied"]),
            "passive_one_port": merged["passive_one_port"], "port_energy": bool(exact),
            "ports": 1, "discrete_time": False, "source": "+".join(sources) or "nothing"}


def expected_view(declared: dict) -> str:
    """The view the audit must take of a port, by the declaration rule.

    ``exact`` if the port declares an energy output; else ``balance`` if the block is a
    passive one-port with a stored energy: ``passive_one_port`` true, or not said and
    one power port with stored AND dissipated energy and no supplied energy; else
    ``held`` for a discrete-time block; else ``meter``.
    """
    if declared["port_energy"]:
        return "exact"
    passive = declared["passive_one_port"]
    if passive is None:
        passive = (declared["ports"] == 1 and declared["stored"] and declared["dissipated"]
                   and not declared["supplied"])
    if passive and declared["stored"]:
        return "balance"
    return "held" if declared["discrete_time"] else "meter"


def declared_summary(declared: dict) -> str:
    """A short text of a declaration: ``stored+dissipated, passive=None, E_port``."""
    energy = "+".join(k for k in ("stored", "dissipated", "supplied") if declared[k]) or "-"
    passive = declared["passive_one_port"]
    port = ", port energy" if declared["port_energy"] else ""
    return f"{energy}, passive={'-' if passive is None else passive}{port}"


# ----------------------------------------------------------------- the diagram

def _mapping(values: dict) -> str:
    """A YAML flow mapping of numbers and lists of numbers, written exactly (repr)."""
    return "{" + ", ".join(f"{k}: {v!r}" for k, v in values.items()) + "}"


def _yaml_energy(energy: dict) -> str:
    """An ``energy:`` flow mapping (booleans as YAML writes them)."""
    return "{" + ", ".join(f"{k}: {str(v).lower() if isinstance(v, bool) else v}"
                           for k, v in energy.items()) + "}"


def block_yaml(side: Side, h: float) -> str:
    """The YAML of one block (indented under its name), its step ``side.ratio`` x h [s].

    An FMU names its path (the bare copy's for ``bare``), gets its ``energy:`` and port
    ``energy:`` as declared, and its port in YAML except an annotated FMU that declares
    nothing in YAML (its ports are the annotation's).
    """
    step = f"\n    step: {side.ratio * h!r}" if side.ratio > 1 else ""
    if side.fmu is None:
        return (f"\n    type: {NATIVE_TYPES[side.model][side.declared]}"
                f"\n    parameters: {_mapping(side.parameters)}{step}")
    energy, port_energy = YAML_DECLARATIONS[side.declared]
    text = f"\n    fmu: {fmu_path(side.model, side.fmu)}\n    parameters: " \
           f"{_mapping(side.parameters)}{step}"
    if energy is not None:
        text += f"\n    energy: {_yaml_energy(energy)}"
    if side.model == "wall":
        text += f"\n    vectors: {WALL_VECTORS}"
    if side.fmu == "bare" or side.declared != "none":
        port, effort, flow = FMU_PORTS[side.model]
        exact = f", energy: {port_energy}" if port_energy else ""
        text += (f"\n    ports: {{{port}: {{kind: LinearMechanicalPort, effort: {effort}, "
                 f"flow: {flow}{exact}}}}}")
    return text


def diagram_text(case: Case) -> str:
    """The case as a diagram: YAML text for :func:`cosim.loads`."""
    model = case.impedance.model
    port = "flange" if model == "SpringDamper" else "contact"
    position = {"LineWall": "x", "wall": "p"}.get(model)
    connections = (f"\nconnections:\n  - {{from: {ADMITTANCE}.{position}, "
                   f"to: {IMPEDANCE}.{position}}}" if position else "")
    events = ""
    if case.event is not None:
        e = case.event
        events = (f"\nevents:\n  - {{at: {e.step * case.h!r}, block: {e.block}, "
                  f"parameter: {e.parameter}, value: {e.value!r}}}")
    return (f"time: {{start: 0.0, stop: {case.stop!r}, step: {case.h!r}}}\n"
            f"algorithm: {case.algorithm}\nengine: python\nblocks:"
            f"\n  {ADMITTANCE}:{block_yaml(case.admittance, case.h)}"
            f"\n  {IMPEDANCE}:{block_yaml(case.impedance, case.h)}"
            f"{connections}\nbonds:\n  - {{between: [{ADMITTANCE}.flange, {IMPEDANCE}.{port}], "
            f"name: {BOND}}}{events}\n")


def run(case: Case) -> cosim.Result:
    """Run the case's diagram on the Python loop.

    Raises
    ------
    AssertionError
        If the run did not finish.
    """
    result = cosim.loads(diagram_text(case), name=f"<harness seed {case.seed}>").run(
        engine="python")
    assert result.status == "ok", (case.seed, result.error)
    return result


# ----------------------------------------------------------------- the reference

def column(recording, name: str) -> np.ndarray:
    """A recorded signal: shape (samples,) for a scalar, (samples, 2) for a planar
    vector (``mass.p``, ``load.v``, ...)."""
    if name in recording.columns:
        return np.asarray(recording[name])
    return np.column_stack([recording[f"{name}[0]"], recording[f"{name}[1]"]])


def block_steps(n_steps: int, ratio: int) -> tuple[np.ndarray, np.ndarray]:
    """The base steps at which a block stepping every ``ratio`` base steps updates, and
    the length of each update [base steps] (the last one may be shorter)."""
    starts = np.arange(0, n_steps, ratio)
    return starts, np.minimum(starts + ratio, n_steps) - starts


def held_inputs(case: Case, recording, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """(the input ``load.<signal>`` the impedance held over each of its updates, each
    update's length [s]). A sample n records the inputs the blocks applied over
    [t_n, t_n+1], and a block stepping every r base steps holds them over its step."""
    starts, lengths = block_steps(case.n_steps, case.impedance.ratio)
    return column(recording, f"{IMPEDANCE}.{signal}")[starts], lengths * case.h


def elongation(case: Case, recording, step: int) -> float:
    """The spring's elongation s [m] at base step ``step``: s0 plus the held velocity
    times the length of every update that started before it."""
    v, dt = held_inputs(case, recording, "v")
    starts, _ = block_steps(case.n_steps, case.impedance.ratio)
    return case.impedance.parameters["s0"] + float(np.sum((v * dt)[starts < step]))


def penetration(side: Side, position: np.ndarray) -> np.ndarray:
    """The wall FMU's penetration d = -(p - point) . n [m] (> 0 in contact) of the
    positions ``position`` [m] (shape (..., 2))."""
    point, n = wall_frame(side)
    return -((np.asarray(position) - point) @ n)


def stored(case: Case, recording, name: str, step: int, parameters: dict) -> float:
    """The energy block ``name`` stores at base step ``step`` [J], by its law, with
    ``parameters`` (before or after an event: :func:`parameters_at`).

    Mass: m v^2 / 2; msd FMU: m v^2 / 2 + k x^2 / 2 (v, x its outputs at t_n); Mass2D:
    m |v|^2 / 2; SpringDamper: k s^2 / 2 (s from its held inputs); LineWall: k x^2 / 2
    while the position it sees at t_n, the mass's x output, is > 0; wall FMU:
    stiffness d^2 / 2 while d > 0, d the penetration along its normal of the position
    it sees at t_n, the mass's p output.
    """
    model = case.side(name).model
    if model == "Mass2D":
        v = column(recording, f"{ADMITTANCE}.v")[step]
        return 0.5 * parameters["m"] * float(v @ v)
    if model == "wall":
        d = float(penetration(case.impedance, column(recording, f"{ADMITTANCE}.p")[step]))
        return 0.5 * parameters["stiffness"] * d * d if d > 0.0 else 0.0
    v, x = recording[f"{ADMITTANCE}.v"][step], recording[f"{ADMITTANCE}.x"][step]
    if model == "Mass":
        return 0.5 * parameters["m"] * v * v
    if model == "msd":
        return 0.5 * parameters["m"] * v * v + 0.5 * parameters["k"] * x * x
    if model == "SpringDamper":
        return 0.5 * parameters["k"] * elongation(case, recording, step) ** 2
    return 0.5 * parameters["k"] * x * x if x > 0.0 else 0.0


def dissipation_steps(case: Case, recording) -> np.ndarray:
    """The energy the impedance dissipated in each of its updates [J], with the inputs
    it held over the update (:func:`held_inputs`) and the parameters in force at its
    start.

    SpringDamper: c v^2 dt; LineWall: c v^2 dt while x > 0; wall FMU (Kelvin-Voigt):
    (f - k d) r dt while d > 0, r = -v . n the normal velocity into the wall and
    f = max(k d + c r, 0) the normal force, i.e. c r^2 dt while the wall pushes and
    -k d r dt once it is clipped at zero (the mass receding faster than the spring
    relaxes: f = 0 does no work, so the spring energy k d r dt released is lost).
    """
    side = case.impedance
    starts, _ = block_steps(case.n_steps, side.ratio)
    c = side.parameters[side.damping_key]
    v, dt = held_inputs(case, recording, "v")
    if side.model == "wall":
        p, _ = held_inputs(case, recording, "p")
        _, n = wall_frame(side)
        d, rate = penetration(side, p), -(v @ n)
        k = np.array([case.parameter(IMPEDANCE, "stiffness", s) for s in starts])
        force = np.maximum(k * d + c * rate, 0.0)
        return np.where(d > 0.0, (force - k * d) * rate * dt, 0.0)
    power = c * v * v * dt
    if side.model == "LineWall":
        x, _ = held_inputs(case, recording, "x")
        power = np.where(x > 0.0, power, 0.0)
    return power


def dissipated(case: Case, recording, name: str) -> float:
    """The energy block ``name`` dissipated over the run [J] (:func:`dissipation_steps`
    summed); 0 for the masses (msd with c = 0, Mass2D with b = 0)."""
    if name == ADMITTANCE:
        return 0.0
    return float(np.sum(dissipation_steps(case, recording)))


def parameters_at(case: Case, name: str, step: int) -> dict:
    """Block ``name``'s parameters in force at base step ``step``."""
    return {key: case.parameter(name, key, step) for key in case.side(name).parameters}


def event_work(case: Case, recording) -> float:
    """The work of the timed event [J]: the stored energy with the new parameter minus
    with the old one, at the same state (0 without an event)."""
    e = case.event
    if e is None or e.step > case.n_steps:
        return 0.0
    before, after = parameters_at(case, e.block, e.step - 1), parameters_at(case, e.block, e.step)
    return (stored(case, recording, e.block, e.step, after)
            - stored(case, recording, e.block, e.step, before))


def reference_created(case: Case, recording) -> float:
    """The energy the coupling created [J] (< 0: destroyed): what the closed system
    gained, sum of H(T) - H(0) + D over both blocks, minus the events' work."""
    gained = 0.0
    for name in (ADMITTANCE, IMPEDANCE):
        gained += (stored(case, recording, name, case.n_steps,
                          parameters_at(case, name, case.n_steps))
                   - stored(case, recording, name, 0, parameters_at(case, name, 0))
                   + dissipated(case, recording, name))
    return float(gained - event_work(case, recording))


def allowance(tolerance: float, net: float) -> float:
    """The reference's accuracy band [J]: max(BAND x tolerance x net, FLOOR)."""
    return max(BAND * tolerance * net, FLOOR)


def reference_verdict(created: float, tolerance: float, net: float) -> str:
    """Whether ``created`` [J] is beyond ``tolerance`` x ``net`` [J] plus the band."""
    limit = tolerance * net + allowance(tolerance, net)
    return CREATED if created > limit else DESTROYED if created < -limit else WITHIN


# ----------------------------------------------------------------- judging a case

@dataclass(frozen=True)
class Outcome:
    """A case, the audit's verdict on its bond and the reference.

    Attributes
    ----------
    case : Case
    status : {"passed", "failed", "unverified"}
        The coupling check's status.
    verdict : str
        One of :data:`VERDICTS`.
    created_J, created_ref : float
        The audit's and the reference's created energy [J].
    net_J, tolerance : float
        The bond's net transfer [J] and the check's tolerance.
    views : tuple of str
        The (admittance, impedance) ports' views, as the audit took them.
    declared : tuple of dict
        What each side declared (:func:`declarations`).
    """

    case: Case
    status: str
    verdict: str
    created_J: float
    created_ref: float
    net_J: float
    tolerance: float
    views: tuple = ("meter", "meter")
    declared: tuple = field(default=(), compare=False)

    @property
    def expected_views(self) -> tuple:
        """The views the declaration rule gives each side (:func:`expected_view`)."""
        declared = self.declared or (declarations(self.case.admittance),
                                     declarations(self.case.impedance))
        return tuple(expected_view(d) for d in declared)

    @property
    def view_mismatch(self) -> bool:
        """The audit took another view of a side than its declarations give."""
        return tuple(self.views) != self.expected_views

    @property
    def false_pass(self) -> bool:
        """The audit passed a bond that created or destroyed more than the tolerance."""
        return self.status == "passed" and self.verdict != WITHIN

    @property
    def own_views(self) -> bool:
        """Both sides' evidence is a block's own account (exact or balance)."""
        return all(v in OWN_VIEWS for v in self.views)

    def accuracy_error(self) -> float | None:
        """|created_J - created_ref| beyond max(5 % |created_ref|, 1e-9 J) [J] where both
        views are own views (> 0: inaccurate), None where the accuracy is not claimed."""
        if not self.own_views:
            return None
        return abs(self.created_J - self.created_ref) - max(BAND * abs(self.created_ref),
                                                             FLOOR)

    def describe(self) -> str:
        """One line: seed, case, views, the audit's and the reference's figures."""
        return (f"seed {self.case.seed}: {self.case.label()}; views {self.views[0]}/"
                f"{self.views[1]} (declared: {'/'.join(self.expected_views)}); "
                f"{self.status}, created_J {self.created_J:.4g} J, "
                f"created_ref {self.created_ref:.4g} J ({self.verdict}, tol x net "
                f"{self.tolerance * self.net_J:.3g} J)")


def coupling_status(check: dict) -> str:
    """The check's status; before the audit gave one, its pass or fail."""
    return check.get("status", "passed" if check["passed"] else "failed")


def views_of(audit: dict) -> tuple:
    """The (admittance, impedance) views of the bond's ports in an audit."""
    bond = audit["bonds"][BOND]
    return tuple(audit["ports"][bond["sides"][s]["port"]]["view"]
                 for s in ("admittance", "impedance"))


def judge(case: Case) -> Outcome:
    """Run ``case``, audit it and set its verdict beside the reference's."""
    recording = run(case)
    audit = recording.audit()
    bond = audit["bonds"][BOND]
    check = bond["checks"]["coupling"]
    created = reference_created(case, recording)
    tolerance, net = float(check["tolerance"]), float(bond["net_J"])
    return Outcome(case, coupling_status(check), reference_verdict(created, tolerance, net),
                   float(check["created_J"]), created, net, tolerance, views_of(audit),
                   (declarations(case.admittance), declarations(case.impedance)))


def prepare() -> dict:
    """Make this process's bare copies and build every FMU once (before a pool
    starts); returns the copies for :func:`_adopt`."""
    from cosim.fmu.build import resolve_fmu
    for model in FMUS:
        for fmu in FMU_VARIANTS:
            resolve_fmu(fmu_path(model, fmu))
    return dict(_BARE)


def judge_seeds(seeds, jobs: int = 1) -> list[Outcome]:
    """:func:`judge` of ``make_case(seed)`` for every seed, on ``jobs`` processes (they
    share this process's bare FMU copies)."""
    seeds = list(seeds)
    if jobs <= 1:
        return [judge(make_case(s)) for s in seeds]
    with ProcessPoolExecutor(jobs, initializer=_adopt, initargs=(prepare(),)) as pool:
        return list(pool.map(_judge_seed, seeds, chunksize=max(1, len(seeds) // (4 * jobs))))


def _judge_seed(seed: int) -> Outcome:
    return judge(make_case(seed))


# ----------------------------------------------------------------- tables

def confusion(outcomes) -> dict:
    """(status, verdict) -> number of cases, every pair present."""
    counts = Counter((o.status, o.verdict) for o in outcomes)
    return {(s, v): counts[(s, v)] for s in STATUSES for v in VERDICTS}


def confusion_markdown(outcomes) -> str:
    """The confusion table: rows the audit's status, columns the reference verdict."""
    table = confusion(outcomes)
    lines = ["| audit \\ reference | " + " | ".join(VERDICTS) + " |",
             "|---|" + "---:|" * len(VERDICTS)]
    lines += [f"| {s} | " + " | ".join(str(table[(s, v)]) for v in VERDICTS) + " |"
              for s in STATUSES]
    return "\n".join(lines)


def evidence_markdown(outcomes) -> str:
    """Cases by evidence (admittance view, impedance view, algorithm): how many, each
    status, the false passes and the inaccurate own-view figures."""
    groups: dict = {}
    for o in outcomes:
        groups.setdefault((o.views[0], o.views[1], o.case.algorithm), []).append(o)
    lines = ["| admittance view | impedance view | algorithm | cases | passed | failed | "
             "unverified | false passes | inaccurate |", "|---|---|---|" + "---:|" * 6]
    for key in sorted(groups):
        group = groups[key]
        status = Counter(o.status for o in group)
        inaccurate = sum(1 for o in group if (o.accuracy_error() or 0.0) > 0.0)
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {len(group)} | "
                     + " | ".join(str(status[s]) for s in STATUSES)
                     + f" | {sum(o.false_pass for o in group)} | {inaccurate} |")
    return "\n".join(lines)


def declarations_markdown(outcomes) -> str:
    """Cases by what each side declared (the FMU's variant and the YAML's key, and
    the declarations they add up to), the view the rule gives and the audit's."""
    counts = Counter()
    for o in outcomes:
        expected = o.expected_views
        for k, name in enumerate(("admittance", "impedance")):
            side = getattr(o.case, name)
            declared = o.declared[k] if o.declared else declarations(side)
            counts[(name, side.model, side.fmu or "native", side.declared,
                    declared_summary(declared), expected[k], o.views[k])] += 1
    lines = ["| side | model | fmu | declared | adds up to | rule's view | audit's view | "
             "cases |", "|---|---|---|---|---|---|---|---:|"]
    lines += ["| " + " | ".join(key) + f" | {n} |" for key, n in sorted(counts.items())]
    return "\n".join(lines)


def report(outcomes) -> str:
    """The confusion table, the cases by evidence and by declaration, the false passes,
    the views off the rule and the inaccurate own-view cases, as Markdown."""
    false = [o for o in outcomes if o.false_pass]
    mismatched = [o for o in outcomes if o.view_mismatch]
    inaccurate = [o for o in outcomes if (o.accuracy_error() or 0.0) > 0.0]
    parts = [f"## Coupling check against the reference ({len(outcomes)} cases)", "",
             confusion_markdown(outcomes), "", "## Cases by evidence", "",
             evidence_markdown(outcomes), "", "## Declarations and views", "",
             declarations_markdown(outcomes), "", f"## False passes ({len(false)})", ""]
    parts += [f"- {o.describe()}" for o in false] or ["none"]
    parts += ["", f"## Views off the declaration rule ({len(mismatched)})", ""]
    parts += [f"- {o.describe()}" for o in mismatched] or ["none"]
    parts += ["", f"## Own views off the reference by more than 5 % ({len(inaccurate)})", ""]
    parts += [f"- {o.describe()}" for o in inaccurate] or ["none"]
    return "\n".join(parts)


def main(argv=None) -> int:
    """``python -m tests.energy.audit_harness [N] [--jobs J]``: judge seeds 0..N-1 and
    print the report; exit 1 if there is a false pass or a view off the rule."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seeds", nargs="?", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    outcomes = judge_seeds(range(args.seeds), args.jobs)
    print(report(outcomes))
    return 1 if any(o.false_pass or o.view_mismatch for o in outcomes) else 0


if __name__ == "__main__":
    from tests.energy import audit_harness   # the classes the diagrams name, once
    sys.exit(audit_harness.main())
