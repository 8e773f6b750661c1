"""A native block lowered to calls of its compiled kernels."""

from __future__ import annotations

import hashlib
import inspect
from pathlib import Path

from cosim.engine.views import offset_in
from cosim.kernel import compiled


class NativeLowering:
    """Calls of one native block's ``output`` and ``update`` kernels.

    The block's views become slices of the plan's arrays, made once per call
    into the loop; the kernels are injected as globals of the generated module.

    Parameters
    ----------
    i : int
        Slot index.
    slot : Slot
    plan : Plan
    """

    def __init__(self, i: int, slot, plan):
        self.i = i
        self.kernels = {f"K{i}o": slot.output, f"K{i}u": slot.update}
        self.views = []
        for name, view, base, base_name in (("u", slot.u, plan.s, "s"),
                                            ("y", slot.y, plan.s, "s"),
                                            ("x", slot.x, plan.x, "x"),
                                            ("p", slot.p, plan.p, "p")):
            at = offset_in(view, base)
            self.views.append(f"{name}{i} = {base_name}[{at}:{at + view.size}]")
        self.args: dict[str, object] = {}

    @property
    def globals(self) -> dict:
        return {name: compiled(fn) for name, fn in self.kernels.items()}

    def setup(self) -> list[str]:
        return self.views

    def output(self, t: str) -> list[str]:
        i = self.i
        return [f"K{i}o({t}, u{i}, x{i}, p{i}, y{i})"]

    def update(self, t: str, h: str) -> list[str]:
        i = self.i
        return [f"K{i}u({t}, {h}, u{i}, x{i}, p{i})"]

    def key(self) -> str:
        """The kernels' identity and the source of their modules: a changed kernel or
        helper beside it is a new loop (cosim's own files are all in the key anyway)."""
        parts = []
        for fn in self.kernels.values():
            try:
                text = Path(inspect.getsourcefile(fn)).read_bytes()
            except (OSError, TypeError):
                text = fn.__code__.co_code
            parts.append(f"{fn.__module__}.{fn.__qualname__}:"
                         f"{hashlib.sha256(text).hexdigest()[:16]}")
        return ";".join(parts)

