"""Capturing an FMU's own log messages so that errors can quote them."""

from __future__ import annotations

from collections import deque

from cosim.errors import FMI_STATUS_NAMES


class FmuLog:
    """The last messages an FMU instance logged.

    Parameters
    ----------
    instance : str
        Instance (block) name, used when printing.
    keep : int
        How many messages to keep.
    """

    def __init__(self, instance: str, keep: int = 50):
        self.instance = instance
        self.messages: deque[str] = deque(maxlen=keep)

    def add(self, status: int, category: bytes | str | None, message: bytes | str | None) -> None:
        def text(v):
            return v.decode("utf-8", "replace") if isinstance(v, bytes) else (v or "")
        self.messages.append(f"[{FMI_STATUS_NAMES.get(status, status)}] {text(category)}: "
                             f"{text(message)}".replace(": : ", ": "))

    def tail(self, n: int = 10) -> str:
        """The last ``n`` messages as indented lines ('' when there are none)."""
        lines = list(self.messages)[-n:]
        return "".join(f"\n    {line}" for line in lines)

    def clear(self) -> None:
        """Forget every message (the instance starts another run)."""
        self.messages.clear()
