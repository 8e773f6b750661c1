"""The FMU kinds cosim runs: the one place a kind is added.

A kind is an FMI major version and an interface, run by one instance class
(:class:`cosim.fmu.instance.FmuInstance`). The class carries everything else
that depends on the kind: which FMI types it exchanges, its function names and
their ctypes prototypes, whether cosim integrates it (model exchange) or it
steps itself, and what the compiled loop can report as failed. The FMU block
(:mod:`cosim.fmu.block`) and the compiled loop's FMU lowering
(:mod:`cosim.engine.compiled.fmi_calls`) only look kinds up here.

Importing this module does not import fmpy.
"""

from __future__ import annotations

from cosim.fmu.fmi2 import Fmi2CoSimulation, Fmi2ModelExchange
from cosim.fmu.fmi3 import Fmi3CoSimulation
from cosim.fmu.instance import FmuInstance

#: (FMI major version, interface) -> the class that runs an FMU of that kind.
KINDS: dict[tuple[str, str], type[FmuInstance]] = {
    ("2", "CoSimulation"): Fmi2CoSimulation,
    ("2", "ModelExchange"): Fmi2ModelExchange,
    ("3", "CoSimulation"): Fmi3CoSimulation,
}


def major_version(fmi_version: str) -> str:
    """``"2"`` for ``"2.0"``: the part of ``fmiVersion`` that decides the kind."""
    return fmi_version.split(".", 1)[0]


def instance_class(fmi_version: str, interface: str) -> type[FmuInstance] | None:
    """The class that runs ``interface`` of an FMU of ``fmi_version``, or None if cosim
    does not run that kind."""
    return KINDS.get((major_version(fmi_version), interface))


def instance_classes() -> tuple[type[FmuInstance], ...]:
    """Every kind's class, in the order of :data:`KINDS`."""
    return tuple(KINDS.values())
