"""One line per fact about the machine a benchmark ran on, for its printout."""

from __future__ import annotations

import os
import platform
from importlib import metadata


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> str:
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
        return f"{pages * size / 2 ** 30:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        return "unknown memory"


def describe() -> str:
    """CPU, cores, memory, OS, Python and the versions of the packages that matter."""
    versions = []
    for name in ("cosim", "numba", "numpy", "fmpy", "libcosimpy", "ecospy"):
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            pass
    return (f"machine: {_cpu()}, {os.cpu_count()} cores, {_memory_gib()}, "
            f"{platform.system()} {platform.release()}, Python {platform.python_version()}; "
            + ", ".join(versions))
