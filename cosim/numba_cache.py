"""Numba's cache of compiled kernels lives with cosim's other caches, never in the package.

numba writes the machine code of ``cache=True`` functions next to their source
(``cosim/**/__pycache__``) unless told otherwise: into a checkout, or into a
site-packages folder a user may not own. :func:`place_numba_cache` points it at
``$NUMBA_CACHE_DIR`` if the user set that, else ``$COSIM_CACHE_DIR/numba``, else
``~/.cache/cosim/numba``. It must run before the first cached kernel is defined,
so ``cosim/__init__.py`` calls it first.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from cosim.files import cache_folder


def numba_cache_dir() -> Path:
    """Where cosim's compiled kernels are cached."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]).expanduser()
    return cache_folder("numba")


def place_numba_cache() -> None:
    """Set numba's cache folder (also when numba was imported before cosim)."""
    where = str(numba_cache_dir())
    os.environ.setdefault("NUMBA_CACHE_DIR", where)
    config = sys.modules.get("numba.core.config")
    if config is not None and not config.CACHE_DIR:
        config.CACHE_DIR = where
