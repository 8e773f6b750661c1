"""Sweep points run on their worker's previous plan give the rows and series of fresh plans.

A worker keeps the plan of its last point; the next point of the same structure
renews it (native blocks rebuilt, FMU instances reset with fmi2Reset, compiled
loop kept). The reference is the same sweep with ``reuse=False``: every point
planned anew, every FMU loaded and instantiated from scratch.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("distributed")

from cosim.errors import DiagramError
from cosim.sweep import run_sweep
from cosim.sweep import run as sweep_run

from ..conftest import ROOT

OSCILLATOR = ROOT / "diagrams" / "examples" / "oscillator.yaml"
SHORT = {"time.stop": 0.5}


@pytest.mark.slow
def test_renewed_points_give_the_rows_and_series_of_fresh_points(tmp_path: Path):
    # The FMU's own parameter (v0, a start value) and the native spring's k both vary;
    # k = 300 twice, so a worker meets a point it already ran.
    grid = {"blocks.coupling.parameters.k": [300.0, 400.0, 300.0],
            "blocks.plant.parameters.v0": [0.5, 1.0]}
    runs = {}
    for reuse in (True, False):
        out = tmp_path / ("reused" if reuse else "fresh")
        runs[reuse] = run_sweep(OSCILLATOR, grid, overrides=SHORT, workers=2, out=out,
                                keep_series=True, progress=False, reuse=reuse), out
    (reused, out_r), (fresh, out_f) = runs[True], runs[False]
    assert (reused["status"] == "ok").all() and (fresh["status"] == "ok").all()
    assert set(fresh["plan"]) == {"new"}
    # 6 points on 2 workers: at most 2 plans made, the other points renewed.
    assert (reused["plan"] == "renewed").sum() >= 4
    same = [c for c in reused.columns if c not in ("wall_time_s", "plan")]
    pd.testing.assert_frame_equal(reused[same], fresh[same])
    for i in range(len(reused)):
        a = pd.read_parquet(out_r / "series" / f"run_{i}.parquet").to_numpy()
        b = pd.read_parquet(out_f / "series" / f"run_{i}.parquet").to_numpy()
        assert np.array_equal(a, b), f"point {i}"
    # The runs differ where their parameters do (the sweep is not one run six times).
    first = pd.read_parquet(out_r / "series" / "run_0.parquet")
    other = pd.read_parquet(out_r / "series" / "run_1.parquet")
    assert not np.array_equal(first["plant.v"].to_numpy(), other["plant.v"].to_numpy())


def test_a_bad_value_among_good_points_is_found_on_the_client(monkeypatch):
    """The client checks point after point on one renewed plan: a value refused by the
    block is still reported, located and naming its point, before any cluster starts."""
    started = []
    monkeypatch.setattr(sweep_run, "_connect", lambda *a: started.append(a))
    grid = {"blocks.coupling.parameters.k": [300.0, "stiff", 500.0, [1.0, 2.0]]}
    with pytest.raises(DiagramError) as info:
        run_sweep(OSCILLATOR, grid, overrides=SHORT)
    text = str(info.value)
    assert len(info.value.problems) == 2, text
    assert "sweep point 1" in text and "sweep point 3" in text and "sweep point 2" not in text
    assert all(p.path[:4] == ("blocks", "coupling", "parameters", "k")
               for p in info.value.problems), text
    assert not started
