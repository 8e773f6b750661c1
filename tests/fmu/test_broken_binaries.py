"""An FMU whose binary is truncated, corrupted, crashes on load or does not match its
modelDescription is a located error, never a dead process or an internal error."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

import cosim
from cosim.errors import DiagramError
from cosim.fmu.build import resolve_fmu

LIBRARY = "binaries/linux64/msd.so"
YAML = """
time: {{start: 0.0, stop: 0.1, step: 0.001}}
blocks:
  plant:
    fmu: {fmu}
"""

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the binaries here are Linux shared libraries")


def rewrite(msd_path: Path, target: Path, library=None, description=None) -> Path:
    """A copy of the msd FMU with its library bytes or its modelDescription replaced."""
    with zipfile.ZipFile(resolve_fmu(msd_path)) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == LIBRARY and library is not None:
                data = library(data)
            if item.filename == "modelDescription.xml" and description is not None:
                data = description(data)
            dst.writestr(item, data)
    return target


def problem_of(fmu: Path, tmp_path: Path) -> str:
    yaml = tmp_path / "broken.yaml"
    yaml.write_text(YAML.format(fmu=fmu))
    with pytest.raises(DiagramError) as err:
        cosim.load(yaml).validate()
    text = str(err.value)
    assert "broken.yaml:5:" in text and "blocks.plant.fmu" in text
    assert not list(Path(tempfile.gettempdir()).glob(f"cosim-fmu-{os.getpid()}-*"))
    return text


def test_a_truncated_binary_is_named_before_it_is_loaded(msd_path, tmp_path):
    fmu = rewrite(msd_path, tmp_path / "t.fmu", library=lambda b: b[:3000])
    assert "the binary is truncated (3000 bytes)" in problem_of(fmu, tmp_path)


def test_a_corrupted_binary_is_not_an_internal_error(msd_path, tmp_path):
    fmu = rewrite(msd_path, tmp_path / "c.fmu", library=lambda b: b"\x00" * len(b))
    text = problem_of(fmu, tmp_path)
    assert "is not an ELF shared library" in text and "re-export" in text


def test_a_binary_that_crashes_on_load_crashes_a_child_instead(msd_path, tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    source = tmp_path / "boom.c"
    source.write_text("__attribute__((constructor)) static void boom(void) "
                      "{ *(volatile int *)0 = 0; }\n")
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", tmp_path / "boom.so", source], check=True)
    boom = (tmp_path / "boom.so").read_bytes()
    fmu = rewrite(msd_path, tmp_path / "b.fmu", library=lambda b: boom)
    assert "kills the process that loads it (SIGSEGV" in problem_of(fmu, tmp_path)


def test_a_guid_from_another_build_is_located_with_its_cause(msd_path, tmp_path):
    def other_guid(xml: bytes) -> bytes:
        start = xml.index(b'guid="') + 6
        return xml[:start] + b"{00000000-0000-0000-0000-000000000000}" + \
            xml[xml.index(b'"', start):]
    fmu = rewrite(msd_path, tmp_path / "g.fmu", description=other_guid)
    text = problem_of(fmu, tmp_path)
    assert "does not match" in text and "different builds" in text


def test_a_good_binary_is_tried_once_then_remembered(msd_path, tmp_path, monkeypatch):
    # A cache of its own: the session cache is shared by the xdist workers, and another
    # worker may remember a binary of its own between the two validations.
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path / "cache"))
    cache = Path(os.environ["COSIM_CACHE_DIR"]) / "fmus" / "loadable"
    cosim.load(msd_path.parent.parent / "diagrams" / "examples" / "msd.yaml").validate()
    known = set(cache.iterdir())
    assert known
    cosim.load(msd_path.parent.parent / "diagrams" / "examples" / "msd.yaml").validate()
    assert set(cache.iterdir()) == known
