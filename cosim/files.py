"""Files: read within a byte limit, written atomically, hashed, values JSON can hold."""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

#: The most a file of each kind that cosim reads may hold [bytes]: a diagram (YAML,
#: run.json, SSP/OSP XML) and a data file a block reads (a recorded profile).
DOCUMENT_LIMIT = 16 * 2**20
DATA_LIMIT = 256 * 2**20


#: The most an archive (an FMU, an SSP) may unpack to [bytes], and the largest ratio of
#: a member's unpacked to packed size above 1 MiB unpacked (a zip bomb's is 1000 or more;
#: shared libraries and XML compress by 3-30).
UNPACK_LIMIT = 2**30
UNPACK_RATIO = 200


class InputFileError(OSError):
    """A file cosim will not read: not a regular file, or larger than its limit."""


def unzip_bounded(archive: Path, target: Path, limit: int = UNPACK_LIMIT) -> None:
    """Unpack the zip ``archive`` into the folder ``target``, which it creates.

    Every member must stay inside ``target`` (no absolute path, no ``..``), and the
    whole must unpack to at most ``limit`` bytes, each member of more than 1 MiB at
    most :data:`UNPACK_RATIO` times its packed size; the sizes are counted as the
    bytes come, not taken from the archive's headers. On any failure ``target`` is
    removed.

    Raises
    ------
    InputFileError
        What is wrong with the archive (a member outside, too large, a bomb).
    OSError, zipfile.BadZipFile
        When it cannot be read or written.
    """
    import shutil
    import zipfile

    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    root = target.resolve()
    try:
        with zipfile.ZipFile(archive) as zf:
            left = limit
            for info in zf.infolist():
                name = info.filename
                inside = (root / name).resolve()
                if name.startswith(("/", "\\")) or not inside.is_relative_to(root):
                    raise InputFileError(f"the member {name!r} would be written outside the "
                                         "folder it is unpacked into")
                if info.is_dir():
                    inside.mkdir(parents=True, exist_ok=True)
                    continue
                inside.parent.mkdir(parents=True, exist_ok=True)
                written = 0
                with zf.open(info) as source, open(inside, "wb") as out:
                    while chunk := source.read(1 << 20):
                        written += len(chunk)
                        left -= len(chunk)
                        if left < 0:
                            raise InputFileError(
                                f"it unpacks to more than {limit / 2**30:g} GiB, the most "
                                "cosim unpacks")
                        if written > (1 << 20) and written > UNPACK_RATIO * max(
                                info.compress_size, 1):
                            raise InputFileError(
                                f"the member {name!r} unpacks to more than {UNPACK_RATIO} "
                                "times its packed size (a zip bomb?)")
                        out.write(chunk)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise


def not_a_regular_file(path: Path) -> str | None:
    """Why ``path`` (which exists) is not a file cosim reads (a device, a FIFO, a
    socket), without opening it; None for a regular file or a folder."""
    mode = os.stat(path).st_mode
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode)
            or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "no file")
    return f"it is {kind}, not a regular file (cosim reads files only)"


def read_bounded(path: Path, limit: int = DOCUMENT_LIMIT) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    A device (``/dev/zero``), a FIFO or a socket is refused before it is opened (a FIFO
    would block the open), and so is a file larger than ``limit``; a file that grows
    while it is read is cut off at ``limit + 1`` bytes and refused.

    Raises
    ------
    InputFileError
        What is wrong with the file, with the limit where it is the size.
    OSError
        When the file cannot be read (missing, a folder, no permission).
    """
    path = Path(path)
    if stat.S_ISDIR(os.stat(path).st_mode):
        raise IsADirectoryError("it is a folder, not a file")
    why = not_a_regular_file(path)
    if why:
        raise InputFileError(why)
    with open(path, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise InputFileError(f"it is larger than the {limit / 2**20:g} MiB cosim reads from "
                             "such a file")
    return data


@contextmanager
def atomic_path(target: Path):
    """Yield a temporary path next to ``target``; rename it onto ``target`` on success."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are for everyone to read
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def sha256_of(path: Path) -> str:
    """The sha256 of a file's content, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def content_sha256(path: Path) -> str:
    """The sha256 of what ``path`` holds, hex: a file's bytes, or for a folder (an FMU's
    sources) every file under it, by relative name and content, in sorted order."""
    path = Path(path)
    if not path.is_dir():
        return sha256_of(path)
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(f.relative_to(path).as_posix().encode() + b"\0")
        h.update(sha256_of(f).encode())
    return h.hexdigest()


def jsonable(value):
    """``value`` with what JSON cannot hold (paths, numpy scalars) as text or lists."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def cache_path(kind: str) -> Path:
    """Where cosim caches things of ``kind`` (``fmus``, ``loops``, ``numba``, ``ssp``,
    ``lti``): ``$COSIM_CACHE_DIR/<kind>`` if that is set, else ``~/.cache/cosim/<kind>``."""
    base = os.environ.get("COSIM_CACHE_DIR")
    return (Path(base).expanduser() if base else Path.home() / ".cache" / "cosim") / kind


#: Cache folders found writable in this process, and the temporary ones that stand in
#: for those that are not.
_WRITABLE: set = set()
_STAND_INS: dict = {}


def cache_folder(kind: str) -> Path:
    """The cache folder of ``kind`` (:func:`cache_path`), made if needed.

    A cache that cannot be written (a read-only home, a path that is a file, a full
    disk) costs only the caching: a temporary folder of this process stands in for
    it (removed at exit), and a notice says so once.
    """
    folder = cache_path(kind)
    if folder in _WRITABLE:
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-"):
            pass
    except OSError as exc:
        if folder not in _STAND_INS:
            from cosim.notices import notice
            from cosim.scratch import folder as scratch_folder
            _STAND_INS[folder] = scratch_folder(f"cache-{kind}")
            notice(f"the cache folder {folder} cannot be written ({exc.strerror or exc}): "
                   f"using {_STAND_INS[folder]} for this run, so what it compiles is not "
                   "kept (set COSIM_CACHE_DIR to a writable folder)")
        return _STAND_INS[folder]
    _WRITABLE.add(folder)
    return folder
