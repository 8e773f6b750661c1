"""Time grids float64 cannot run, and stop times given with the run, are located errors."""

from __future__ import annotations


import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.diagram.time_grid import grid_problem
from cosim.errors import DiagramError

from ..conftest import ROOT

SINE = """
time: {{start: {start}, stop: {stop}, step: {step}}}
blocks:
  s: {{type: Sine}}
"""


def test_a_step_float64_cannot_resolve_is_refused_with_the_reason():
    with pytest.raises(DiagramError) as err:
        cosim.loads(SINE.format(start=1.0e15, stop=1.0e15 + 1.0, step=0.1))
    problem = err.value.problems[0]
    assert problem.path == ("time", "step")
    assert "0.125 s apart" in problem.message  # the spacing of doubles at 1e15


def test_every_grid_that_passes_has_evenly_spaced_distinct_times():
    # the check's promise, on grids either side of the threshold
    verdicts = []
    for start, step in ((0.0, 1e-4), (1e4, 1e-4), (1e9, 1e-3), (1e12, 0.5), (1e15, 0.1)):
        stop = start + 100 * step
        times = start + np.arange(101) * step
        spread = np.ptp(np.diff(times)) / step
        passed = grid_problem(start, stop, step) is None
        verdicts.append(passed)
        if passed:
            assert np.all(np.diff(times) > 0) and spread <= 1e-6, (start, step)
        else:
            assert spread > 1e-6, (start, step)  # refused grids are uneven
    # 0.5 s is a power of two: exact even at 1e12 s; 1 ms at 1e9 s and 0.1 s at 1e15 s are not
    assert verdicts == [True, True, False, True, False]


@pytest.mark.parametrize("stop, words", [
    ("nan", "is nan; it must be a finite number"),
    ("inf", "is inf; it must be a finite number"),
    ("-1", "is not after start time"),
    ("2e9", "more than 1e+09"),
])
def test_a_stop_time_given_with_the_run_is_checked_like_the_yaml(tmp_path, capsys, stop,
                                                                 words):
    path = tmp_path / "sine.yaml"
    path.write_text(SINE.format(start=0.0, stop=1.0, step=0.001))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--stop-time", stop, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert words in err and "time.stop" in err and f"{path}:" in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert cosim.load(path).run().status == "ok"


def test_times_are_computed_not_stored_per_step():
    """A plan of 5e8 steps holds no per-step array (it took 8 B per step): validating it
    allocates megabytes, and t_n is start + n h exactly as the small plan's array says."""
    import tracemalloc
    from cosim.engine.plan import Plan

    diagram = cosim.load(ROOT / "diagrams" / "examples" / "oscillator.yaml",
                         {"time.step": 1e-8, "record": {"signals": [], "every": 1000000}})
    tracemalloc.start()
    plan = Plan(diagram)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    try:
        assert plan.n_steps == 500_000_000
        assert peak < 50 * 2 ** 20                       # 4 GB before
        assert plan.time_at(plan.n_steps) == plan.start + plan.n_steps * 1e-8
    finally:
        plan.close()
    small = Plan(cosim.load(ROOT / "diagrams" / "examples" / "oscillator.yaml"))
    try:
        n = np.arange(small.n_steps + 1)
        assert np.array_equal(small.times, small.start + n * small.base_step)
        assert [small.time_at(int(k)) for k in n[:50]] == list(small.times[:50])
    finally:
        small.close()


@pytest.mark.parametrize("stop, overrides", [(0.5, {}), (10.0, {"time.stop": 1e-4})])
def test_a_step_longer_than_the_run_is_a_located_error(tmp_path, stop, overrides):
    """time.step 1 s over a 0.5 s run (or --stop-time shorter than one step) used to
    crash the grid check with a numpy error; it is a located diagram error."""
    path = tmp_path / "short.yaml"
    step = 1.0 if not overrides else 1e-3
    path.write_text(f"time: {{start: 0.0, stop: {stop}, step: {step}}}\n"
                    "blocks:\n  mass: {type: Mass}\n")
    with pytest.raises(cosim.DiagramError) as info:
        cosim.load(path, overrides).validate()
    (problem,) = info.value.problems
    assert "is longer than the run" in str(problem)
    if overrides:    # located at the override that made the run short
        assert problem.location.file == "--set time.stop=0.0001"
    else:
        assert problem.location.file == str(path) and problem.location.line == 1
