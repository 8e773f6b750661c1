"""Shared fixtures: the repository root and a private FMU cache for the whole session.

Hypothesis keeps its example database and caches in a temporary folder, not in
``.hypothesis/`` of the checkout.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis.configuration import set_hypothesis_home_dir

ROOT = Path(__file__).resolve().parents[1]

#: A diagram whose run lasts minutes on the Python loop (1e8 steps, recorded every
#: 1000th): for the tests that stop, kill or time out a run while it goes.
LONG_RUN = """
time: {start: 0, stop: 100000, step: 0.001}
engine: python
record: {every: 1000}
blocks:
  src: {type: Sine}
"""


def _numba_cache() -> None:
    """numba's cache of the session, chosen before cosim (and with it numba) is imported.

    numba reads its cache folder once, when it is imported, so the session fixture
    below would come too late and the tests would fill ``~/.cache/cosim/numba``
    with every session's loops. The process that starts the session (the xdist
    controller, or pytest alone) makes the folder and removes it at exit; xdist
    workers inherit it through the environment, so they share it.
    ``COSIM_TEST_CACHE_DIR`` keeps it across sessions (see :func:`_session_cache`).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    kept = os.environ.get("COSIM_TEST_CACHE_DIR")
    if kept:
        os.environ["NUMBA_CACHE_DIR"] = str(Path(kept).expanduser().resolve() / "numba")
        return
    folder = tempfile.mkdtemp(prefix="cosim-test-numba-")
    os.environ["NUMBA_CACHE_DIR"] = folder
    atexit.register(shutil.rmtree, folder, ignore_errors=True)


_numba_cache()

from cosim import scratch  # noqa: E402 - after numba's cache folder is chosen

# A folder of this process, removed at exit (and by a later run if this one is killed).
set_hypothesis_home_dir(str(scratch.folder("hypothesis")))


def _session_cache(tmp_path_factory) -> Path:
    """One cache folder for the whole test session, shared by all pytest-xdist workers.

    Under xdist each worker's base temp is ``pytest-N/popen-gwK``; their common
    parent ``pytest-N`` belongs to this session alone. Built FMUs (locked,
    atomic) and generated loops (atomic) are written so that parallel processes
    can share them, so each FMU is built and each loop structure compiled once
    per session instead of once per worker: the compiled loops alone are a few
    seconds each and dominate the suite.

    ``COSIM_TEST_CACHE_DIR=/some/folder`` (outside the checkout) keeps that cache
    from one session to the next instead: every key of it (FMU sources and
    compiler, loop source and the whole cosim package, versions) changes when
    what it caches would, and the tests of a cold cache make private ones. The
    default stays a cold cache per session, as a fresh clone in CI has.
    """
    kept = os.environ.get("COSIM_TEST_CACHE_DIR")
    if kept:  # opt-in: a cache that outlives the session
        path = Path(kept).expanduser().resolve()
        if path.is_relative_to(ROOT):
            raise pytest.UsageError(f"COSIM_TEST_CACHE_DIR={kept} is inside the checkout")
        path.mkdir(parents=True, exist_ok=True)
        return path
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    path = base / "cosim-cache"
    path.mkdir(exist_ok=True)
    return path


@pytest.fixture(scope="session", autouse=True)
def _private_fmu_cache(tmp_path_factory):
    """Build FMUs and compile loops into a session cache so tests never touch ~/.cache."""
    old = os.environ.get("COSIM_CACHE_DIR")
    os.environ["COSIM_CACHE_DIR"] = str(_session_cache(tmp_path_factory))
    yield
    if old is None:
        os.environ.pop("COSIM_CACHE_DIR", None)
    else:
        os.environ["COSIM_CACHE_DIR"] = old


@pytest.fixture
def msd_path() -> Path:
    """The mass-spring-damper source FMU (FMI 2.0 CS + ME)."""
    return ROOT / "fmus" / "msd"


@pytest.fixture(scope="session")
def bare_msd_path(tmp_path_factory) -> Path:
    """The msd source FMU without its energy annotation: an FMU that declares nothing
    of its energy unless the YAML does."""
    from tests.support import without_energy_annotation
    return without_energy_annotation(ROOT / "fmus" / "msd", tmp_path_factory.mktemp("bare"))


@pytest.fixture
def msd3_path() -> Path:
    """The same model as an FMI 3.0 co-simulation source FMU."""
    return ROOT / "fmus" / "msd3"
