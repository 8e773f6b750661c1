"""Is an FMU's shared library safe to load into this process?

Loading a library runs the loader and the library's own initialisers inside
the process: a truncated file makes the loader touch pages past the end of the
file (SIGBUS, the process dies without a word), a crashing initialiser takes the
process with it. Two checks say beforehand what is wrong:

* :func:`check_elf`, on every load: the file is an ELF shared object of this
  machine's class and byte order, and every segment and the section table lie
  inside the file (what truncation breaks);
* :func:`trial_load`, the first time a binary's content is seen: the library is
  loaded in a child process first, so that a crash there is reported instead of
  suffered.
"""

from __future__ import annotations

import hashlib
import signal
import struct
import subprocess
import sys
from pathlib import Path

from cosim.errors import FmuLoadError
from cosim.fmu.build import cache_dir

_ELF_MAGIC = b"\x7fELF"
_PT_LOAD = 1


def check_elf(library: Path, label: str) -> None:
    """Raise :class:`FmuLoadError` unless ``library`` is a whole ELF file of this machine.

    Parameters
    ----------
    library : Path
        The shared library.
    label : str
        How to name it in the message (the FMU and the path inside it).
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        data = library.read_bytes()
    except OSError as exc:
        raise FmuLoadError(f"{label}: cannot read the binary: {exc.strerror}") from None
    if len(data) < 64 or data[:4] != _ELF_MAGIC:
        raise FmuLoadError(f"{label}: the binary is not an ELF shared library (it starts "
                           f"with {data[:4]!r}): a corrupted file, or not built for Linux")
    bits, order = data[4], data[5]
    if bits != (2 if sys.maxsize > 2 ** 32 else 1) or order != (1 if sys.byteorder == "little"
                                                                else 2):
        raise FmuLoadError(f"{label}: the binary is a {32 * bits}-bit "
                           f"{'little' if order == 1 else 'big'}-endian ELF file, not one "
                           "for this machine")
    end = "<" if order == 1 else ">"
    if bits == 2:
        phoff, shoff = struct.unpack_from(end + "QQ", data, 32)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(end + "HHHH", data, 54)
        segment, offsets = end + "IIQQQQQQ", (2, 5)   # p_offset, p_filesz
    else:
        phoff, shoff = struct.unpack_from(end + "II", data, 28)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(end + "HHHH", data, 42)
        segment, offsets = end + "IIIIIIII", (1, 4)
    size = len(data)
    short = f"{label}: the binary is truncated ({size} bytes)"
    if phoff + phnum * phentsize > size or shoff + shnum * shentsize > size:
        raise FmuLoadError(f"{short}: its header tables reach past the end")
    for k in range(phnum):
        fields = struct.unpack_from(segment, data, phoff + k * phentsize)
        if fields[0] == _PT_LOAD and fields[offsets[0]] + fields[offsets[1]] > size:
            raise FmuLoadError(f"{short}: segment {k} ends at byte "
                               f"{fields[offsets[0]] + fields[offsets[1]]}")


def trial_load(library: Path, label: str, timeout: float = 120.0) -> None:
    """Load ``library`` in a child process; raise :class:`FmuLoadError` if that fails."""
    code = "import ctypes, sys; ctypes.CDLL(sys.argv[1])"
    try:
        child = subprocess.run([sys.executable, "-I", "-S", "-c", code, str(library)],
                               capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise FmuLoadError(f"{label}: loading the binary did not finish in {timeout:g} s "
                           "(in a child process)") from None
    if child.returncode < 0:
        name = signal.Signals(-child.returncode).name
        raise FmuLoadError(f"{label}: loading the binary kills the process that loads it "
                           f"({name}; tried in a child process)")
    if child.returncode != 0:
        reason = (child.stderr.strip().splitlines() or ["no message"])[-1]
        raise FmuLoadError(f"{label}: the binary cannot be loaded: {reason}")


def check_before_loading(library: Path, label: str) -> None:
    """The checks due before ``library`` is loaded into this process: :func:`check_elf`,
    and :func:`trial_load` the first time this content is seen (remembered by its
    sha256 in the FMU cache, so each binary costs one child process, once)."""
    check_elf(library, label)
    digest = hashlib.sha256(library.read_bytes()).hexdigest()
    marker = cache_dir() / "loadable" / digest
    if marker.is_file():
        return
    trial_load(library, label)
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except OSError:   # a read-only cache: try again next time
        pass
