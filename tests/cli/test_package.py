"""cosim as a package: a built wheel runs a diagram, --version, python -m cosim, notices."""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
import threading
import zipfile

import pytest

from cosim.notices import LOGGER, if_slow

from ..conftest import ROOT


def test_version_and_python_dash_m():
    for command in ([sys.executable, "-m", "cosim", "--version"],
                    [sys.executable, "-m", "cosim.cli", "--version"]):
        out = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert out.stdout.startswith("cosim 0.") and "numba" in out.stdout


@pytest.mark.slow  # two processes, a cold FMU build: 5-6 s
def test_a_first_fmu_build_says_so_and_quiet_is_quiet(tmp_path):
    env = dict(os.environ, COSIM_CACHE_DIR=str(tmp_path / "cache"))
    msd = ROOT / "diagrams" / "examples" / "msd.yaml"
    loud = subprocess.run([sys.executable, "-m", "cosim", "validate", str(msd)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert loud.returncode == 0, loud.stderr
    assert "building FMU msd from its C sources" in loud.stderr
    env["COSIM_CACHE_DIR"] = str(tmp_path / "cache2")
    quiet = subprocess.run([sys.executable, "-m", "cosim", "run", str(msd), "--quiet",
                            "--no-report", "--out", str(tmp_path / "run")], env=env,
                           capture_output=True, text=True, timeout=300)
    assert quiet.returncode == 0, quiet.stderr
    assert "building FMU" not in quiet.stderr


def test_a_notice_comes_only_when_the_work_is_slow():
    heard, said = [], threading.Event()

    class Ear(logging.Handler):
        def emit(self, record):
            heard.append(record.getMessage())
            said.set()

    ear = Ear()
    LOGGER.addHandler(ear)
    level = LOGGER.level
    LOGGER.setLevel(logging.INFO)
    try:
        with if_slow("quick", after_s=600.0):
            pass
        with if_slow("slow", after_s=0.01):
            assert said.wait(timeout=60)
    finally:
        LOGGER.removeHandler(ear)
        LOGGER.setLevel(level)
    assert heard == ["slow"]


@pytest.mark.slow
def test_a_built_wheel_runs_a_diagram_from_its_own_files(tmp_path):
    """The wheel carries the FMI core the FMUs are built on (package data), so an
    installed cosim (not the checkout) builds and runs a source FMU."""
    source = tmp_path / "source"   # pip builds in the tree: a copy, not the checkout
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".venv", ".git", "runs", "build", "*.egg-info", "__pycache__", "tests"))
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                            str(tmp_path / "wheel"), str(source)], capture_output=True,
                           text=True, timeout=600)
    assert built.returncode == 0, built.stderr[-2000:]
    wheel = next((tmp_path / "wheel").glob("cosim-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "cosim/fmu/common/fmi2_cosim.c" in names and "cosim/__main__.py" in names
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True, timeout=600)
    script = f"""
import cosim
from cosim.fmu.build import COMMON_DIR
assert cosim.__file__.startswith({str(target)!r}), cosim.__file__
assert COMMON_DIR.is_relative_to({str(target)!r}), COMMON_DIR
r = cosim.load({str(ROOT / "diagrams" / "examples" / "msd.yaml")!r}).run()
print(r.status, r.steps)
"""
    env = dict(os.environ, PYTHONPATH=str(target), COSIM_CACHE_DIR=str(tmp_path / "cache"))
    run = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.split() == ["ok", "10000"]
