"""A cache that cannot be written costs the caching, never the run."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from ..conftest import ROOT

MSD = ROOT / "diagrams" / "examples" / "msd.yaml"
QUARTER_CAR = ROOT / "diagrams" / "examples" / "quarter_car.yaml"


@pytest.mark.slow
@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_a_read_only_cache_folder_runs_every_diagram_with_a_notice(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    _run(cache, tmp_path)


@pytest.mark.slow
def test_a_cache_path_that_is_a_file_runs_every_diagram_with_a_notice(tmp_path):
    """Also as root: nothing can make a folder under a file."""
    cache = tmp_path / "cache"
    cache.write_text("not a folder\n")
    _run(cache, tmp_path)
    assert cache.read_text() == "not a folder\n"


def _run(cache, tmp_path):
    env = dict(os.environ, COSIM_CACHE_DIR=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    for diagram in (MSD, QUARTER_CAR):      # an FMU built from its sources; native blocks
        out = tmp_path / diagram.stem
        child = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(diagram), "--out",
                                  str(out), "--no-report", "--stop-time", "0.2"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env=env)
        _, stderr = child.communicate(timeout=900)
        assert child.returncode == 0, stderr[-3000:]
        assert (out / "run.json").is_file()
        assert f"the cache folder {cache}" in stderr and "cannot be written" in stderr
        # the stand-in folders went with the process
        assert not list(Path(tempfile.gettempdir()).glob(f"cosim-cache-*-{child.pid}-*"))
