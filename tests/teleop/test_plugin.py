"""The teleop application registers itself through its entry point (cosim.teleop.plugin)."""

from __future__ import annotations

from cosim.blocks.registry import BLOCK_TYPES, block_type
from cosim.teleop import plugin


def test_the_teleop_application_is_a_declared_plugin():
    assert block_type("LeeLiController").__module__ == "cosim.teleop.controller"
    assert "teleop" in BLOCK_TYPES.plugins.loaded and not BLOCK_TYPES.plugins.failed


def test_registering_again_is_harmless():
    plugin.register()
    assert BLOCK_TYPES["LeeLiController"] is block_type("LeeLiController")
