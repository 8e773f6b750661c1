"""Native blocks. Importing this package registers every library block type."""

from cosim.blocks import (arithmetic, contact, coupling, delay, faults,  # noqa: F401
                          humans, lti, measurement, mechanics, sources)
from cosim.blocks.registry import BLOCK_TYPES, block_type, register_block
from cosim.teleop import controller  # noqa: F401,E402  (registers LeeLiController)

__all__ = ["BLOCK_TYPES", "block_type", "register_block"]
