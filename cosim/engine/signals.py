"""Port references written in YAML: ``block.port``, ``arm.q[0]``, ``arm.q[0:2]``, ``arm.q[1,0]``.

The first dot separates the block from the port (port names of FMUs may
contain dots). A name that matches a port exactly wins over an element
selection, so an FMU variable called ``q[1]`` stays reachable. Element
indices are 0-based.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from cosim.errors import SelectionError

_SELECTION = re.compile(r"^(?P<port>.+?)\[(?P<sel>[^\[\]]*)\]$")


@dataclass(frozen=True)
class PortRef:
    """A parsed reference.

    Attributes
    ----------
    block : str
    port : str
    selection : str or None
        The text between brackets, if any.
    """

    block: str
    port: str
    selection: str | None = None

    def __str__(self) -> str:
        return f"{self.block}.{self.port}" + (f"[{self.selection}]" if self.selection else "")


def parse_ref(text: str, port_names=None) -> PortRef:
    """Split ``text`` into block, port and selection.

    Parameters
    ----------
    text : str
    port_names : collection of str, optional
        Ports of the block; an exact match of the full remainder wins.
    """
    block, _, rest = text.partition(".")
    if port_names is not None and rest in port_names:
        return PortRef(block, rest)
    m = _SELECTION.match(rest)
    if m:
        return PortRef(block, m.group("port"), m.group("sel").strip())
    return PortRef(block, rest)


def select(selection: str | None, size: int) -> list[int]:
    """Indices chosen by a selection in a vector of ``size`` elements.

    ``None`` selects all; ``"2"`` one; ``"0:2"`` a half-open range (Python
    slice rules, steps allowed); ``"1,0"`` a list.

    Raises
    ------
    SelectionError
        For unreadable text or an index outside ``0..size-1``.
    """
    if selection is None:
        return list(range(size))
    text = selection.replace(" ", "")
    try:
        if ":" in text:
            parts = [int(p) if p else None for p in text.split(":")]
            if len(parts) > 3:
                raise ValueError
            indices = list(range(size))[slice(*parts)]
            if not indices:
                raise SelectionError(f"[{selection}] selects no element of {size}")
            return indices
        indices = [int(p) for p in text.split(",")]
    except ValueError:
        raise SelectionError(f"cannot read the element selection [{selection}]; write [i], "
                             "[i:j] or [i,j,...]") from None
    for i in indices:
        if not 0 <= i < size:
            raise SelectionError(f"element {i} is out of range: the port has {size} "
                                 f"element(s), indices 0..{size - 1}")
    return indices
