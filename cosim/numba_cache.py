"""Numba's cache of compiled kernels lives with cosim's other caches, never in the package.

numba writes the machine code of ``cache=True`` functions next to their source
(``cosim/**/__pycache__``) unless told otherwise: into a checkout, or into a
site-packages folder a user may not own. :func:`place_numba_cache` points it at
``$NUMBA_CACHE_DIR`` if the user set that, else ``$COSIM_CACHE_DIR/numba``, else
``~/.cache/cosim/numba``. It must run before the first cached kernel is defined,
so ``cosim/__init__.py`` calls it first.

A damaged cache file (a crash while numba wrote it, a full disk, garbage) made
numba raise at every run (``UnpicklingError``, ``ValueError`` from its index):
:func:`guard_numba_cache` makes numba treat such a file as a miss, removes it and
says so; the kernel is compiled again and cached anew.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from cosim.files import cache_folder
from cosim.notices import notice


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
    guard_numba_cache()


def guard_numba_cache() -> None:
    """Make numba read a damaged index or data file of its cache as a miss (see above)."""
    from numba.core import caching
    files = caching.IndexDataCacheFile
    if getattr(files, "_cosim_guarded", False):
        return
    load_index, load_data = files._load_index, files._load_data

    def damaged(path: str, exc: Exception) -> None:
        notice(f"numba's cache file {path} is damaged ({type(exc).__name__}): compiling "
               "that kernel again")
        try:
            os.unlink(path)
        except OSError:
            pass

    def guarded_index(self):
        try:
            return load_index(self)
        except OSError:
            return {}                      # unreadable, not damaged: a miss, file kept
        except Exception as exc:  # noqa: BLE001 - whatever unpickling garbage raises
            damaged(self._index_path, exc)
            return {}

    def guarded_data(self, name):
        try:
            return load_data(self, name)
        except OSError:
            raise                          # numba's load() takes it as a miss
        except Exception as exc:  # noqa: BLE001 - whatever unpickling garbage raises
            damaged(self._data_path(name), exc)
            raise OSError(f"damaged cache file {name}") from None

    files._load_index, files._load_data = guarded_index, guarded_data
    files._cosim_guarded = True
