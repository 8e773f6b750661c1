"""Build source FMUs into self-contained, cached ``.fmu`` files.

A *source FMU* is a directory with a ``modelDescription.xml`` and C sources
implementing ``cosim/fmu/common/cosim_model.h`` (see ``fmus/README.md``).  It is
compiled with gcc together with the FMI skeleton chosen by ``fmiVersion``
(``cosim/fmu/common/fmi2_cosim.c`` or ``fmi3_cosim.c``) and the shared core, and
zipped into ``<cache>/<modelIdentifier>-<hash>.fmu``.  The hash covers the
model description, every packaged source file, the FMI headers, the compiler
version and the flags, so any change gives a new file and a rebuild.

A ``.fmu`` file without a binary for this platform but with C sources is
built the same way, from its own ``sources/`` only.

Examples
--------
>>> from cosim.fmu.build import resolve_fmu
>>> path = resolve_fmu("fmus/msd")           # doctest: +SKIP
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import FmuBuildError, FmuNotFoundError
from cosim.files import cache_folder
from cosim.notices import notice

__all__ = [
    "binary_platform",
    "build_fmu",
    "cache_dir",
    "resolve_fmu",
]

#: The FMI core every source FMU is built on: package data, so that an installed cosim
#: (a wheel, not only a checkout) builds FMUs.
COMMON_DIR = Path(__file__).resolve().parent / "common"
#: Files of ``COMMON_DIR`` compiled into every FMU besides the FMI skeleton.
COMMON_SOURCES = ("cosim_core.c",)
SKELETONS = {"2.0": "fmi2_cosim.c", "3.0": "fmi3_cosim.c"}
#: Compiler flags (part of the cache hash). ``-ffp-contract=off`` keeps
#: floating point results identical across machines and FMI versions; ``-flto``
#: inlines the model's equations into the shared core, which IEEE rounding allows.
CFLAGS = ("-shared", "-fPIC", "-O2", "-flto", "-std=c99", "-ffp-contract=off",
          "-fvisibility=hidden", "-Wall", "-Wextra",
          # C99 alone hides POSIX functions (strdup, ...): declared, they are not
          # implicitly int-returning, which truncates pointers and crashes at run time.
          "-D_POSIX_C_SOURCE=200809L",
          # What compiles but cannot run correctly is an error, not a warning.
          "-Werror=implicit-function-declaration", "-Werror=implicit-int",
          "-Werror=int-conversion", "-Werror=incompatible-pointer-types",
          "-Werror=return-type")
LIBS = ("-lm",)
#: Bump when the packaging changes, to invalidate cached FMUs.
BUILDER_VERSION = "1"


@dataclass
class _Build:
    """Everything needed to compile and package one FMU."""

    label: str                       # what to name in messages (source dir or .fmu)
    fmi_version: str                 # "2.0" or "3.0"
    model_identifier: str
    token: str                       # guid (FMI 2) or instantiationToken (FMI 3)
    entries: dict[str, bytes]        # archive name -> content (without the binary)
    c_files: list[str]               # archive names of the C files to compile
    defines: list[str] = field(default_factory=list)   # "NAME=VALUE"
    origins: dict[str, str] = field(default_factory=dict)  # archive name -> original path


def cache_dir() -> Path:
    """Directory of built FMUs: :func:`cosim.files.cache_folder` ``("fmus")``."""
    return cache_folder("fmus")


def binary_platform(fmi_version: str) -> str:
    """Name of the ``binaries/`` sub-folder for this platform.

    Parameters
    ----------
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.

    Returns
    -------
    str
        e.g. ``"linux64"`` for FMI 2 and ``"x86_64-linux"`` for FMI 3.
    """
    from fmpy import platform, platform_tuple

    return platform if fmi_version.startswith("2.") else platform_tuple


def resolve_fmu(path: str | os.PathLike, *, cache: str | os.PathLike | None = None) -> Path:
    """Return a runnable ``.fmu`` for `path`, building it if needed.

    Parameters
    ----------
    path : str or PathLike
        A ``.fmu`` file, or a source FMU directory containing
        ``modelDescription.xml``.
    cache : str or PathLike, optional
        Cache directory; default :func:`cache_dir`.

    Returns
    -------
    Path
        `path` itself for a ``.fmu`` that has a binary for this platform,
        otherwise the cached ``.fmu`` built from the sources.

    Raises
    ------
    FmuNotFoundError
        If nothing usable is at `path`.
    FmuBuildError
        If the FMU has neither a binary for this platform nor sources, or the
        build fails.
    """
    p = Path(path).expanduser()
    if p.is_dir():
        if not (p / "modelDescription.xml").is_file():
            raise FmuNotFoundError(
                f"{p} is a directory without modelDescription.xml, so it is not a source FMU")
        return build_fmu(p, cache=cache)
    if not p.is_file():
        raise FmuNotFoundError(
            f"no FMU at {p}: expected a .fmu file or a source FMU directory "
            "containing modelDescription.xml")
    if not zipfile.is_zipfile(p):
        raise FmuBuildError(f"{p} is not an FMU: not a zip archive")
    with zipfile.ZipFile(p) as zf:
        names = set(zf.namelist())
        if "modelDescription.xml" not in names:
            raise FmuBuildError(f"{p} is not an FMU: it has no modelDescription.xml")
        version, model_id, _ = _read_model_description(zf.read("modelDescription.xml"), str(p))
    plat = binary_platform(version)
    if f"binaries/{plat}/{model_id}.so" in names:
        return p
    if not any(n.startswith("sources/") and n.endswith(".c") for n in names):
        raise FmuBuildError(
            f"{p} has no binary binaries/{plat}/{model_id}.so for this platform and no "
            "C sources to build one from")
    return build_fmu(p, cache=cache)


def build_fmu(source: str | os.PathLike, *, cache: str | os.PathLike | None = None,
              force: bool = False) -> Path:
    """Build a source FMU directory (or a ``.fmu`` with sources) into the cache.

    Parameters
    ----------
    source : str or PathLike
        Source FMU directory, or ``.fmu`` file with a ``sources/`` folder.
    cache : str or PathLike, optional
        Cache directory; default :func:`cache_dir`.
    force : bool
        Rebuild even if the cached file exists.

    Returns
    -------
    Path
        ``<cache>/<modelIdentifier>-<16 hex digits of sha256>.fmu``.

    Raises
    ------
    FmuBuildError
        On invalid sources, a missing compiler or compiler errors (the
        message names the source and includes gcc's stderr).
    """
    source = Path(source).expanduser().resolve()
    spec = _from_zip(source) if source.is_file() else _from_directory(source)
    cc = _compiler()
    digest = _digest(spec, cc)
    root = Path(cache).expanduser() if cache is not None else cache_dir()
    root.mkdir(parents=True, exist_ok=True)
    target = root / f"{spec.model_identifier}-{digest}.fmu"
    if _intact(target) and not force:
        return target
    with open(root / f".{target.stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        if _intact(target) and not force:  # built by another process meanwhile
            return target
        if target.exists():
            notice(f"the cached {target.name} is damaged (not a whole zip archive): "
                   "building it again")
        notice(f"building FMU {spec.model_identifier} from its C sources ({cc}), "
               "first use only ...")
        with tempfile.TemporaryDirectory(dir=root, prefix=".build-") as tmp:
            tmp = Path(tmp)
            for name, data in spec.entries.items():
                (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                (tmp / name).write_bytes(data)
            binary = f"binaries/{binary_platform(spec.fmi_version)}/{spec.model_identifier}.so"
            (tmp / binary).parent.mkdir(parents=True)
            _compile(cc, tmp, spec, tmp / binary)
            archive = tmp / "fmu.zip"
            with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
                for name in sorted(spec.entries) + [binary]:
                    zf.write(tmp / name, name)
            os.replace(archive, target)
    return target


# ----------------------------------------------------------------- internals

def _intact(fmu: Path) -> bool:
    """A cached build is a whole zip archive (a truncated or overwritten one is not)."""
    if not fmu.is_file():
        return False
    try:
        with zipfile.ZipFile(fmu) as zf:
            return zf.testzip() is None
    except (OSError, zipfile.BadZipFile):
        return False


def _read_model_description(xml: bytes, label: str) -> tuple[str, str, str]:
    """Return (fmiVersion, modelIdentifier, guid or instantiationToken)."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise FmuBuildError(f"{label}: modelDescription.xml is not valid XML: {e}") from None
    version = root.get("fmiVersion", "")
    if version not in SKELETONS:
        raise FmuBuildError(f"{label}: unsupported fmiVersion {version!r} (need 2.0 or 3.0)")
    kinds = ("ModelExchange", "CoSimulation", "ScheduledExecution")
    ids = {e.get("modelIdentifier") for k in kinds for e in root.findall(k)}
    if len(ids) != 1 or None in ids:
        raise FmuBuildError(f"{label}: modelDescription.xml must declare exactly one "
                            f"modelIdentifier, found {sorted(map(str, ids))}")
    token = root.get("guid" if version == "2.0" else "instantiationToken", "")
    return version, ids.pop(), token


def _from_directory(src: Path) -> _Build:
    """Collect a source FMU directory plus cosim/fmu/common into a build spec."""
    md = src / "modelDescription.xml"
    if not md.is_file():
        raise FmuNotFoundError(f"{src} has no modelDescription.xml")
    md_bytes = md.read_bytes()
    version, model_id, token = _read_model_description(md_bytes, str(src))
    config = src / "build.json"
    if config.is_file():
        try:
            listed = json.loads(config.read_text())["sources"]
        except (ValueError, KeyError, TypeError) as e:
            raise FmuBuildError(f"{config}: expected {{\"sources\": [...]}}: {e}") from None
        model_c = [(src / s).resolve() for s in listed]
    else:
        model_c = sorted((src / "sources").glob("*.c"))
    if not model_c:
        raise FmuBuildError(f"{src}: no C sources (sources/*.c or build.json)")
    c_paths = [COMMON_DIR / SKELETONS[version]] + [COMMON_DIR / s for s in COMMON_SOURCES]
    c_paths += model_c
    header_dirs = dict.fromkeys([COMMON_DIR] + [p.parent for p in model_c])
    h_paths = [h for d in header_dirs for h in sorted(d.glob("*.h"))]

    spec = _Build(str(src), version, model_id, token,
                  {"modelDescription.xml": md_bytes}, [])
    for p in c_paths + h_paths:
        name = f"sources/{p.name}"
        if not p.is_file():
            raise FmuBuildError(f"{src}: source file {p} does not exist")
        if name in spec.entries:
            raise FmuBuildError(f"{src}: two source files named {p.name} "
                                f"({spec.origins[name]} and {p})")
        spec.entries[name] = p.read_bytes()
        spec.origins[name] = str(p)
        if p.suffix == ".c":
            spec.c_files.append(name)
    if token:
        spec.defines.append(f'COSIM_TOKEN="{token}"')
    c_names = [n.removeprefix("sources/") for n in spec.c_files]
    if version == "2.0":
        declared = {f.get("name") for f in ET.fromstring(md_bytes).iterfind("*/SourceFiles/File")}
        if declared and declared != set(c_names):
            raise FmuBuildError(
                f"{src}: modelDescription.xml lists SourceFiles {sorted(declared)} but the "
                f"FMU is built from {sorted(c_names)}")
    else:
        spec.entries["sources/buildDescription.xml"] = _build_description(
            model_id, c_names, spec.defines)
    return spec


def _build_description(model_id: str, c_names: list[str], defines: list[str]) -> bytes:
    """FMI 3 sources/buildDescription.xml for the packaged sources."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_id)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in c_names:
        ET.SubElement(files, "SourceFile", name=name)
    for d in defines:
        name, _, value = d.partition("=")
        ET.SubElement(files, "PreprocessorDefinition", name=name, value=value)
    ET.SubElement(config, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _from_zip(fmu: Path) -> _Build:
    """Build spec for a .fmu that carries its own sources/ (nothing added)."""
    with zipfile.ZipFile(fmu) as zf:
        entries = {i.filename: zf.read(i) for i in zf.infolist() if not i.is_dir()}
    version, model_id, _ = _read_model_description(entries["modelDescription.xml"], str(fmu))
    spec = _Build(str(fmu), version, model_id, "",
                  {n: d for n, d in entries.items() if not n.startswith("binaries/")}, [])
    if version == "2.0":
        md = ET.fromstring(entries["modelDescription.xml"])
        listed = list(dict.fromkeys(f.get("name") for f in md.iterfind("*/SourceFiles/File")))
    elif "sources/buildDescription.xml" in entries:
        bd = ET.fromstring(entries["sources/buildDescription.xml"])
        fileset = bd.find("BuildConfiguration/SourceFileSet")
        fileset = fileset if fileset is not None else ET.Element("none")
        listed = [f.get("name") for f in fileset.iterfind("SourceFile")]
        spec.defines = [f"{d.get('name')}={d.get('value')}" if d.get("value") is not None
                        else d.get("name") for d in fileset.iterfind("PreprocessorDefinition")]
    else:
        listed = []
    if not listed:
        listed = sorted(n.removeprefix("sources/") for n in entries
                        if n.startswith("sources/") and n.endswith(".c") and n.count("/") == 1)
    spec.c_files = [f"sources/{n}" for n in listed]
    missing = [n for n in spec.c_files if n not in entries]
    if missing:
        raise FmuBuildError(f"{fmu}: listed sources missing from the archive: {missing}")
    return spec


@functools.lru_cache(maxsize=None)
def _compiler_version(cc: str) -> str:
    out = subprocess.run([cc, "--version"], capture_output=True, text=True)
    machine = subprocess.run([cc, "-dumpmachine"], capture_output=True, text=True)
    return out.stdout + machine.stdout


def _compiler() -> str:
    """Path of the C compiler (``$CC`` or ``gcc``)."""
    name = os.environ.get("CC") or "gcc"
    cc = shutil.which(name)
    if cc is None:
        raise FmuBuildError(
            f"C compiler {name!r} not found on PATH: source FMUs are compiled on first use; "
            "install gcc (e.g. 'apt-get install gcc') or set CC")
    return cc


def _fmi_include_dir() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _digest(spec: _Build, cc: str) -> str:
    """16 hex digits of sha256 over everything that determines the FMU."""
    h = hashlib.sha256()

    def add(*parts: str | bytes) -> None:
        for part in parts:
            data = part.encode() if isinstance(part, str) else part
            h.update(len(data).to_bytes(8, "little") + data)

    add(BUILDER_VERSION, spec.fmi_version, _compiler_version(cc), *CFLAGS, *LIBS, *spec.defines)
    add(*spec.c_files)
    for name in sorted(spec.entries):
        add(name, spec.entries[name])
    for header in sorted(_fmi_include_dir().glob("*.h")):
        add(header.name, header.read_bytes())
    return h.hexdigest()[:16]


def _compile(cc: str, root: Path, spec: _Build, output: Path) -> None:
    """Compile the spec's C files (unpacked under `root`) into `output`.

    Raises
    ------
    FmuBuildError
        If the compiler fails; the message contains its stderr with paths
        mapped back to the original source files.
    """
    cmd = [cc, *CFLAGS, f"-I{root / 'sources'}", f"-I{_fmi_include_dir()}",
           *(f"-D{d}" for d in spec.defines), *(str(root / c) for c in spec.c_files),
           "-o", str(output), *LIBS]
    result = subprocess.run(cmd, capture_output=True, text=True)
    stderr = result.stderr
    for name, origin in spec.origins.items():
        stderr = stderr.replace(str(root / name), origin)
    if result.returncode != 0:
        raise FmuBuildError(
            f"compiling the FMU {spec.model_identifier} from {spec.label} failed "
            f"({Path(cc).name} exit code {result.returncode}):\n{stderr}")
    if stderr.strip():
        warnings.warn(f"compiler warnings building {spec.model_identifier} from "
                      f"{spec.label}:\n{stderr}", stacklevel=3)
