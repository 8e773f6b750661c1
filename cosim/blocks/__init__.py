"""Native blocks. Importing this package registers every library block type."""

from cosim.blocks import mechanics, sources, arithmetic  # noqa: F401  (registration)
from cosim.blocks.registry import BLOCK_TYPES, block_type, register_block

__all__ = ["BLOCK_TYPES", "block_type", "register_block"]
