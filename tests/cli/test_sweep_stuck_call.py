"""A sweep point stuck in a call that never returns (an FMU's step in an endless C loop)
is a timeout row: its worker process ends itself past the timeout, a new one takes the
next points, and the sweep finishes with every other row."""

from __future__ import annotations

import shutil

import pytest

pytest.importorskip("distributed")

from cosim.sweep import run_sweep
from cosim.sweep.worker import STUCK_S

from ..support import SPIN_C, shared_library

EXPERIMENT = """
time: {{start: 0, stop: 1, step: 0.01}}
engine: python
blocks:
  call: {{type: "tests.support:ForeignCall", parameters: {{library: {library}}}}}
sweep:
  grid:
    blocks.call.parameters.stuck_at: [100.0, 0.5, 100.0]
"""


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_a_point_stuck_in_a_foreign_call_is_a_timeout_row_and_the_sweep_finishes(tmp_path):
    library = shared_library(tmp_path, "spin", SPIN_C)
    experiment = tmp_path / "stuck.yaml"
    experiment.write_text(EXPERIMENT.format(library=library))
    frame = run_sweep(experiment, timeout_s=2.0, workers=2, out=tmp_path / "out",
                      progress=False)
    status = frame.set_index("blocks.call.parameters.stuck_at", append=True)["status"]
    assert status.loc[(0, 100.0)] == "ok" and status.loc[(2, 100.0)] == "ok"
    stuck = status.loc[(1, 0.5)]
    assert stuck.startswith("timeout: a block's call never returned")
    assert f"each was ended {STUCK_S:g} s past the timeout" in stuck
    assert frame.loc[1, "tries"] >= 1
