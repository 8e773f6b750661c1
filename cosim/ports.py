"""Signals, parameters and power ports that blocks declare.

Sign convention
---------------
Power is positive INTO a block at each of its power ports. The effort of a
power port is always the force (or torque) acting on the block whose effort is
an *input*: the block with the effort output computes the force it applies to
its neighbour. Hence

* effort is an input (admittance causality):  P_in = + effort . flow
* effort is an output (impedance causality):  P_in = - effort . flow

and a bond, which is two plain connections (effort one way, flow the other),
conserves power exactly: what one side sends, the other receives.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass, field
from typing import Any


@dataclass(frozen=True)
class PortKind:
    """A kind of power port, named after the OSP-IS variable groups.

    Attributes
    ----------
    name : str
        e.g. ``"LinearMechanicalPort"``.
    effort : str
        Physical meaning of the effort, e.g. ``"force"``.
    effort_unit : str
    flow : str
    flow_unit : str
    """

    name: str
    effort: str
    effort_unit: str
    flow: str
    flow_unit: str


PORT_KINDS: dict[str, PortKind] = {k.name: k for k in (
    PortKind("LinearMechanicalPort", "force", "N", "velocity", "m/s"),
    PortKind("AngularMechanicalPort", "torque", "N.m", "angular velocity", "rad/s"),
    PortKind("ElectromagneticPort", "voltage", "V", "current", "A"),
    PortKind("HydraulicPort", "pressure", "Pa", "volume flow", "m3/s"),
)}


@dataclass(frozen=True)
class Signal:
    """An input or output of a block.

    Attributes
    ----------
    name : str
    size : int or str
        Number of elements, or the name of a parameter that sets it (an integer
        parameter's value, or an array parameter's length).
    unit : str
        Unit of every element ("" when dimensionless or unknown).
    default : float, sequence or None
        For inputs: value used when nothing is connected; ``None`` makes the
        input required.
    feedthrough : bool or tuple of str
        For outputs: which inputs this output depends on *directly* (at the
        same instant). ``True`` means all inputs, ``False`` none.
    description : str
    kind : str
        ``"Real"``, ``"Integer"`` or ``"Boolean"``; all travel as float64.
    """

    name: str
    size: int | str = 1
    unit: str = ""
    _: KW_ONLY
    default: Any = 0.0
    feedthrough: bool | tuple = False
    description: str = ""
    kind: str = "Real"


@dataclass(frozen=True)
class Parameter:
    """A parameter of a block.

    Attributes
    ----------
    name : str
    default : Any
        Value when the diagram does not set it; ``None`` makes it required.
    unit : str
    description : str
    kind : str
        ``"float"`` (scalar or array of floats), ``"int"``, ``"bool"``,
        ``"path"`` (a file, relative to the YAML file that names it), or
        ``"any"`` (not numeric; the block interprets it).
    tunable : bool
        Whether a timed event may change it during a run.
    size : int, "any" or None
        For ``float`` parameters: the number of elements; ``"any"`` allows a
        scalar or a vector of any length; None takes the default's size (a
        scalar default makes a scalar parameter).
    """

    name: str
    default: Any = None
    unit: str = ""
    description: str = ""
    kind: str = "float"
    tunable: bool = True
    size: int | str | None = None


@dataclass(frozen=True)
class PowerPort:
    """An effort and a flow of opposite causality that together carry power.

    Attributes
    ----------
    name : str
    kind : str
        A key of :data:`PORT_KINDS`.
    effort : tuple of (signal name, element)
        The effort elements; every element is one scalar of a declared signal.
    flow : tuple of (signal name, element)
    exact_energy : str or None
        An output carrying the energy that entered through this port [J] as the
        block itself integrates it (between samples), for the audit to compare
        with the sampled energy.
    """

    name: str
    kind: str
    effort: tuple = field(default_factory=tuple)
    flow: tuple = field(default_factory=tuple)
    exact_energy: str | None = None

    @property
    def size(self) -> int:
        return len(self.effort)


def power_port(name: str, kind: str, effort: str, flow: str, size: int,
               exact_energy: str | None = None) -> PowerPort:
    """A power port over whole vector signals ``effort`` and ``flow`` of ``size`` elements."""
    return PowerPort(name, kind, tuple((effort, i) for i in range(size)),
                     tuple((flow, i) for i in range(size)), exact_energy)
