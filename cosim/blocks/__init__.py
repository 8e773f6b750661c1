"""Native blocks. Importing this package registers every library block type."""

from cosim.blocks import (arithmetic, contact, coupling, delay, humans, lti,  # noqa: F401
                          measurement, mechanics, sources)
from cosim.blocks.registry import BLOCK_TYPES, block_type, register_block

__all__ = ["BLOCK_TYPES", "block_type", "register_block"]
