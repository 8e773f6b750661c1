"""Generated loops as modules on disk, so numba's cache keeps their machine code.

A loop's file name is a hash of its source, of every source file of the
``cosim`` package and of each kernel it calls (numba's own cache would not
notice a change in a helper that a kernel calls), and of the numba, numpy
and Python versions. The same diagram structure in a later process loads
the cached machine code instead of compiling. Files are written atomically,
so parallel sweep workers can share the directory.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import platform
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np

from cosim.files import cache_folder

_LOADED: dict[str, object] = {}


def loops_dir() -> Path:
    """The compiled loops' cache: :func:`cosim.files.cache_folder` ``("loops")``."""
    return cache_folder("loops")


@functools.lru_cache(maxsize=1)
def package_digest() -> str:
    """sha256 over the source files of the cosim package."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]  # the cosim package
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def load_loop(source: str, key: str, injected: dict):
    """The module holding the generated loop ``source``, with ``injected`` as globals."""
    h = hashlib.sha256()
    for part in (source, key, package_digest(), numba.__version__, np.__version__,
                 platform.python_version(), platform.machine()):
        h.update(part.encode())
        h.update(b"\0")
    name = f"cosim_loop_{h.hexdigest()[:24]}"
    module = _LOADED.get(name)
    if module is not None:
        return module
    directory = loops_dir()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    vars(module).update(injected)  # before numba first reads the globals
    sys.modules[name] = module
    _LOADED[name] = module
    return module
