"""The teleop application's plugin: what it adds to the generic library.

Declared in ``pyproject.toml`` as the entry point ``teleop`` of the group
``cosim.plugins`` and called once by :mod:`cosim.plugins`, the first time a
registry is asked for something it does not hold. It registers the block type
``LeeLiController``.
"""

from __future__ import annotations

from cosim.blocks.registry import register_block
from cosim.teleop.controller import LeeLiController


def register() -> None:
    """Register the application's extensions (idempotent)."""
    register_block(LeeLiController)
