"""The registry of native block types, looked up by ``type:`` in YAML.

A type is either a registered name (``Sine``) or an import path of a user's
own class (``mypackage.models:Gripper``), so a researcher's block is a plain
Python class that needs no change to this package. The library's own blocks
register when :mod:`cosim.blocks` is imported; an application's register when
its plugin loads (:mod:`cosim.plugins`), the first time a type is asked for
that is not known yet.
"""

from __future__ import annotations

import importlib

from cosim.block import Block
from cosim.errors import UnknownBlockType, choices, did_you_mean
from cosim.plugins import Registry

#: Block type name -> class.
BLOCK_TYPES: Registry[type[Block]] = Registry("block type")


def register_block(cls: type[Block]) -> type[Block]:
    """Class decorator: make ``cls`` available as ``type: cls.type_name``."""
    if not cls.__dict__.get("type_name"):
        cls.type_name = cls.__name__
    return BLOCK_TYPES.register(cls.type_name, cls)


def block_type(name: str) -> type[Block]:
    """The class registered as ``name``, or imported from ``module:Class``.

    Raises
    ------
    UnknownBlockType
        With a did-you-mean over the registered names, and the plugins that
        failed to load (one of them may have brought the type).
    """
    if name in BLOCK_TYPES:
        return BLOCK_TYPES[name]
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            cls = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise UnknownBlockType(f"cannot import block type '{name}': {exc}",
                                   "check the module is importable and the class name") from None
        if not (isinstance(cls, type) and issubclass(cls, Block)):
            raise UnknownBlockType(f"'{name}' is not a subclass of cosim.Block", None)
        return cls
    failed = BLOCK_TYPES.plugins.failure_note()
    raise UnknownBlockType(f"unknown block type '{name}'" + (f"; {failed}" if failed else ""),
                           did_you_mean(name, BLOCK_TYPES)
                           or f"registered types: {choices(BLOCK_TYPES, limit=100)}")
