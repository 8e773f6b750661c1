"""A recording that does not fit in memory is a plain error before the loop starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ..conftest import ROOT


@pytest.mark.slow
def test_a_billion_step_recording_under_a_memory_limit_says_so(tmp_path):
    script = ("import resource, sys; "
              "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30)); "
              "from cosim.cli import main; sys.exit(main(sys.argv[1:]))")
    out = tmp_path / "run"
    child = subprocess.run([sys.executable, "-c", script, "run",
                            str(ROOT / "diagrams" / "examples" / "msd.yaml"),
                            "--set", "time.step=1e-8", "--out", str(out), "--no-report"],
                           capture_output=True, text=True, timeout=600)
    assert child.returncode == 2, child.stderr[-2000:]
    assert "does not fit in this machine's memory" in child.stderr
    assert "internal error" not in child.stderr and not out.exists()
