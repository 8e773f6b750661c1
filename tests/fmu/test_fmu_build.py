"""Tests of cosim.fmu.build: compiling source FMUs, the cache, errors."""

from __future__ import annotations

import concurrent.futures
import ctypes
import re
import shutil
import subprocess
import warnings
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

import cosim
from cosim.errors import FmuBuildError, FmuNotFoundError
from cosim.files import cache_path
from cosim.fmu import build
from cosim.fmu.build import COMMON_DIR, build_fmu, resolve_fmu

REPO = Path(__file__).parents[2]
FMUS = REPO / "fmus"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch) -> Path:
    """Every test builds into its own cache, never into ~/.cache: the built FMUs'
    folder of it."""
    path = tmp_path / "cache"
    monkeypatch.setenv("COSIM_CACHE_DIR", str(path))
    return path / "fmus"


@pytest.fixture
def compile_calls(monkeypatch) -> list:
    """Count calls of the compile step (still compiling)."""
    calls = []
    original = build._compile

    def counting(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(build, "_compile", counting)
    return calls


def copy_msd(tmp_path: Path) -> Path:
    dst = tmp_path / "msd"
    shutil.copytree(FMUS / "msd", dst)
    return dst


def strip_binaries(fmu: Path, dst: Path, keep_sources: bool = True) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dst, "w") as out:
        for name in src.namelist():
            if name.startswith("binaries/") or (not keep_sources and name.startswith("sources/")):
                continue
            out.writestr(name, src.read(name))
    return dst


@pytest.mark.parametrize("name, platform", [("msd", "linux64"), ("msd3", "x86_64-linux")])
def test_build_layout_and_cache_hit(name, platform, cache, compile_calls):
    path = resolve_fmu(FMUS / name)
    assert path.parent == cache
    assert re.fullmatch(rf"{name}-[0-9a-f]{{16}}\.fmu", path.name)
    names = zipfile.ZipFile(path).namelist()
    assert f"binaries/{platform}/{name}.so" in names
    for source in ("modelDescription.xml", "sources/cosim_model.h", "sources/cosim_core.h",
                   "sources/cosim_core.c", "sources/msd_model.c"):
        assert source in names
    skeleton = "fmi2_cosim.c" if name == "msd" else "fmi3_cosim.c"
    assert f"sources/{skeleton}" in names
    assert ("sources/buildDescription.xml" in names) == (name == "msd3")
    assert len(compile_calls) == 1

    mtime = path.stat().st_mtime_ns
    again = resolve_fmu(str(FMUS / name))
    assert again == path
    assert path.stat().st_mtime_ns == mtime
    assert len(compile_calls) == 1, "second call must hit the cache"
    assert not list(cache.glob(".build-*")), "temporary build directories are removed"


@pytest.mark.parametrize("name", ["msd", "msd3"])
def test_built_fmus_validate(name):
    assert validate_fmu(str(resolve_fmu(FMUS / name))) == []


def test_changed_source_rebuilds(tmp_path, compile_calls):
    src = copy_msd(tmp_path)
    first = resolve_fmu(src)
    model_c = src / "sources" / "msd_model.c"
    model_c.write_text(model_c.read_text().replace("mass-spring-damper", "mass-spring-damper (edited)"))
    second = resolve_fmu(src)
    assert second != first
    assert second.name.startswith("msd-") and first.is_file() and second.is_file()
    assert len(compile_calls) == 2
    assert b"(edited)" in zipfile.ZipFile(second).read("sources/msd_model.c")


def test_changed_model_description_rebuilds(tmp_path):
    src = copy_msd(tmp_path)
    first = resolve_fmu(src)
    md = src / "modelDescription.xml"
    md.write_text(md.read_text().replace('stopTime="5"', 'stopTime="6"'))
    assert resolve_fmu(src) != first


def test_syntax_error_reports_gcc_stderr(tmp_path):
    src = copy_msd(tmp_path)
    model_c = src / "sources" / "msd_model.c"
    model_c.write_text(model_c.read_text() + "\nint broken = ;\n")
    with pytest.raises(FmuBuildError) as info:
        resolve_fmu(src)
    message = str(info.value)
    assert str(src) in message
    assert "error" in message and "expected expression" in message
    assert f"{model_c}:" in message, "gcc's paths are mapped back to the original file"


def test_missing_paths(tmp_path):
    with pytest.raises(FmuNotFoundError, match="no FMU at"):
        resolve_fmu(tmp_path / "nothing.fmu")
    with pytest.raises(FileNotFoundError):
        resolve_fmu(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FmuNotFoundError, match="without modelDescription.xml"):
        resolve_fmu(tmp_path / "empty")


def test_missing_compiler(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(FmuBuildError, match="no-such-compiler-xyz.*not found"):
        resolve_fmu(FMUS / "msd")


def test_sourcefiles_must_match_build(tmp_path):
    src = copy_msd(tmp_path)
    md = src / "modelDescription.xml"
    md.write_text(md.read_text().replace('<File name="msd_model.c"/>', '<File name="other.c"/>'))
    with pytest.raises(FmuBuildError, match="SourceFiles"):
        resolve_fmu(src)


def test_fmu_with_binary_is_returned_as_is(tmp_path):
    built = resolve_fmu(FMUS / "msd")
    copy = tmp_path / "copy.fmu"
    shutil.copy(built, copy)
    assert resolve_fmu(copy) == copy


@pytest.mark.slow
@pytest.mark.parametrize("name", ["msd", "msd3"])
def test_fmu_without_binary_is_rebuilt_from_its_sources(name, tmp_path, monkeypatch):
    """The packaged sources alone are enough to build the FMU again."""
    built = resolve_fmu(FMUS / name)
    bare = strip_binaries(built, tmp_path / f"{name}-bare.fmu")
    other_cache = tmp_path / "other-cache"
    monkeypatch.setenv("COSIM_CACHE_DIR", str(other_cache))
    rebuilt = resolve_fmu(bare)
    assert rebuilt.parent == other_cache / "fmus" and rebuilt.name.startswith(f"{name}-")
    assert validate_fmu(str(rebuilt)) == []
    kwargs = dict(stop_time=0.5, output_interval=1e-3, output=["x", "E_port"])
    a = fmpy.simulate_fmu(str(built), **kwargs)
    b = fmpy.simulate_fmu(str(rebuilt), **kwargs)
    assert (a["x"] == b["x"]).all()


def test_fmu_without_binary_or_sources(tmp_path):
    built = resolve_fmu(FMUS / "msd")
    bare = strip_binaries(built, tmp_path / "bare.fmu", keep_sources=False)
    with pytest.raises(FmuBuildError, match="no binary binaries/linux64/msd.so"):
        resolve_fmu(bare)


def test_not_a_zip(tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip")
    with pytest.raises(FmuBuildError, match="not a zip"):
        resolve_fmu(junk)


def _build_in_subprocess(src: str) -> str:
    return str(build_fmu(src))


def test_concurrent_builds_do_not_collide(tmp_path):
    src = copy_msd(tmp_path)
    with concurrent.futures.ProcessPoolExecutor(4) as pool:
        paths = list(pool.map(_build_in_subprocess, [str(src)] * 4))
    assert len(set(paths)) == 1
    assert zipfile.ZipFile(paths[0]).testzip() is None
    assert validate_fmu(paths[0]) == []


@pytest.mark.parametrize("skeleton", ["fmi2_cosim.c", "fmi3_cosim.c"])
def test_c_sources_have_no_warnings(skeleton, tmp_path):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not installed")
    common = COMMON_DIR
    cmd = [gcc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-fPIC",
           "-shared", f"-I{common}", f"-I{FMI_HEADERS}", str(common / skeleton),
           str(common / "cosim_core.c"), str(FMUS / "msd" / "sources" / "msd_model.c"),
           "-o", str(tmp_path / "out.so"), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0 and result.stderr == "", result.stderr


@pytest.mark.parametrize("name, header, prefix", [
    ("msd", "fmi2Functions.h", "FMI2_Export"),
    ("msd3", "fmi3Functions.h", "FMI3_Export"),
])
def test_binary_exports_every_fmi_function_and_nothing_else(name, header, prefix, tmp_path):
    text = (FMI_HEADERS / header).read_text()
    functions = set(re.findall(rf"{prefix}\s+\w+TYPE\s+(\w+)\s*;", text))
    assert len(functions) > 40
    fmu = resolve_fmu(FMUS / name)
    with zipfile.ZipFile(fmu) as zf:
        so = next(n for n in zf.namelist() if n.endswith(".so"))
        zf.extract(so, tmp_path)
    lib = ctypes.CDLL(str(tmp_path / so))
    missing = sorted(f for f in functions if not hasattr(lib, f))
    assert missing == []
    nm = shutil.which("nm")
    if nm:
        out = subprocess.run([nm, "-D", "--defined-only", str(tmp_path / so)],
                             capture_output=True, text=True).stdout
        exported = {line.split()[-1] for line in out.splitlines() if line.split()[1:2] == ["T"]}
        assert exported == functions, "only FMI functions are exported (-fvisibility=hidden)"


def test_every_cache_has_one_rule(monkeypatch):
    monkeypatch.delenv("COSIM_CACHE_DIR")
    assert cache_path("fmus") == Path.home() / ".cache" / "cosim" / "fmus"
    monkeypatch.setenv("COSIM_CACHE_DIR", "/some/where")
    for kind in ("fmus", "loops", "numba", "ssp", "lti"):
        assert cache_path(kind) == Path("/some/where") / kind


@pytest.mark.slow
def test_a_posix_function_is_declared_so_its_pointer_survives(tmp_path):
    """strdup under -std=c99 alone is implicitly int: the pointer would be cut to 32 bits."""
    src = copy_msd(tmp_path)
    model_c = src / "sources" / "msd_model.c"
    model_c.write_text(model_c.read_text().replace(
        "#include <math.h>\n", "#include <math.h>\n#include <stdlib.h>\n#include <string.h>\n")
        + '\nchar *cosim_test_label(void) { return strdup("msd"); }\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not even a compiler warning
        built = resolve_fmu(src)
    assert built.exists()


@pytest.mark.slow
def test_an_implicit_declaration_is_a_build_error_naming_the_source_line(tmp_path):
    src = copy_msd(tmp_path)
    model_c = src / "sources" / "msd_model.c"
    text = model_c.read_text() + "\ndouble cosim_test_use(void) { return undeclared_helper(); }\n"
    model_c.write_text(text)
    with pytest.raises(FmuBuildError) as info:
        resolve_fmu(src)
    message = str(info.value)
    assert re.search(r"error: implicit declaration of function .undeclared_helper.", message)
    assert f"{model_c}:{text.count(chr(10))}:" in message


@pytest.mark.parametrize("name", ["x", ""])
def test_a_duplicate_or_empty_variable_name_is_a_located_error(tmp_path, name):
    """Two variables named alike would both be recorded as one column (or as '')."""
    src = copy_msd(tmp_path)
    md = src / "modelDescription.xml"
    text = md.read_text()
    assert text.count('name="v"') == 1
    md.write_text(text.replace('name="v"', f'name="{name}"'))
    diagram = tmp_path / "d.yaml"
    diagram.write_text(f"time: {{stop: 0.1, step: 0.01}}\nblocks:\n  plant: {{fmu: {src}}}\n")
    with pytest.raises(cosim.DiagramError) as info:
        cosim.load(diagram).validate()
    problem = info.value.problems[0]
    assert problem.path == ("blocks", "plant", "fmu")
    assert (f"the variable name {name!r} twice" if name else "a variable without a name") \
        in problem.message


def test_a_damaged_cached_build_is_built_again(cache, compile_calls):
    first = resolve_fmu(FMUS / "msd")
    first.write_bytes(first.read_bytes()[:1000])        # truncated, as a full disk leaves it
    again = resolve_fmu(FMUS / "msd")
    assert again == first and len(compile_calls) == 2
    with zipfile.ZipFile(again) as zf:
        assert zf.testzip() is None and "modelDescription.xml" in zf.namelist()
