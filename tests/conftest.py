"""Shared fixtures: the repository root and a private FMU cache for the whole session.

Hypothesis keeps its example database and caches in a temporary folder, not in
``.hypothesis/`` of the checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis.configuration import set_hypothesis_home_dir

from cosim import scratch

ROOT = Path(__file__).resolve().parents[1]

# A folder of this process, removed at exit (and by a later run if this one is killed).
set_hypothesis_home_dir(str(scratch.folder("hypothesis")))


@pytest.fixture(scope="session", autouse=True)
def _private_fmu_cache(tmp_path_factory):
    """Build FMUs into a session cache so tests never touch ~/.cache."""
    old = os.environ.get("COSIM_CACHE_DIR")
    os.environ["COSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("fmu-cache"))
    yield
    if old is None:
        os.environ.pop("COSIM_CACHE_DIR", None)
    else:
        os.environ["COSIM_CACHE_DIR"] = old


@pytest.fixture
def msd_path() -> Path:
    """The mass-spring-damper source FMU (FMI 2.0 CS + ME)."""
    return ROOT / "fmus" / "msd"


@pytest.fixture
def msd3_path() -> Path:
    """The same model as an FMI 3.0 co-simulation source FMU."""
    return ROOT / "fmus" / "msd3"
