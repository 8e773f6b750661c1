"""Model-exchange FMUs with events: located inside the step, against closed forms and fmpy.

The bouncing ball (fmus/bouncing_ball) falls from h0 = 1 m under g = 9.81 m/s^2
and bounces with e = 0.7: impacts at t1 = sqrt(2 h0 / g), then after flights of
2 e^k w1 / g (w1 = sqrt(2 g h0)), until a rebound slower than v_min = 0.1 m/s
leaves it resting. Between bounces the height is a parabola.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import DiagramError

from ..conftest import ROOT

BALL = ROOT / "fmus" / "bouncing_ball"
G, E, H0, V_MIN = 9.81, 0.7, 1.0, 0.1


def bounces() -> np.ndarray:
    """Closed-form impact times [s] until the ball rests."""
    w1 = math.sqrt(2 * G * H0)
    times = [math.sqrt(2 * H0 / G)]
    k = 1
    while E ** k * w1 >= V_MIN:
        times.append(times[-1] + 2 * E ** k * w1 / G)
        k += 1
    times.append(math.inf)  # the last impact leaves it resting
    return np.array(times)


def height(t: np.ndarray) -> np.ndarray:
    """Closed-form height [m] at times ``t``."""
    impacts = bounces()
    w1 = math.sqrt(2 * G * H0)
    out = np.empty_like(t)
    for i, tt in enumerate(t):
        if tt < impacts[0]:
            out[i] = H0 - 0.5 * G * tt * tt
            continue
        k = int(np.searchsorted(impacts, tt, side="right")) - 1
        w = w1 * E ** (k + 1)
        if w < V_MIN:
            out[i] = 0.0
        else:
            s = tt - impacts[k]
            out[i] = w * s - 0.5 * G * s * s
    return out


def ball(extra: str = "substeps: 1", step: float = 0.01, stop: float = 3.0,
         engine: str = "auto", parameters: str = "{}", fmu: Path = BALL):
    return cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {step}}}
engine: {engine}
blocks:
  ball:
    fmu: {fmu}
    fmi_type: ModelExchange
    parameters: {parameters}
    {extra}
""").run()


def bounce_times(r) -> np.ndarray:
    return np.unique(r["ball.t_bounce"])[1:]  # -1 before the first


@pytest.mark.slow
@pytest.mark.parametrize("extra", ["substeps: 1",
                                   "solver: rk45\n    tolerance: {relative: 1.0e-8}"])
def test_bounces_are_found_inside_the_step_as_the_closed_form_says(extra):
    r = ball(extra)
    exact = bounces()[:-1]
    found = bounce_times(r)
    assert found.size == exact.size == 11
    # end-of-step events were off by up to a step (0.01 s); located, to the bracket
    assert np.max(np.abs(found - exact)) < 1e-9
    # a parabola is exact for RK4: what remains is where the bounce was put
    assert np.max(np.abs(r["ball.h"] - height(r.times))) < 1e-9
    assert r["ball.resting"][-1] == 1.0
    stats = r.solver_stats["ball"]
    assert stats["events"] == 11 and stats["steps"] >= 300
    assert r.run_info()["model_exchange"]["ball"] == stats


def test_fmpy_cvode_agrees_with_our_rk4_at_one_substep():
    fmpy = pytest.importorskip("fmpy")
    from cosim.fmu.build import resolve_fmu
    ref = fmpy.simulate_fmu(str(resolve_fmu(BALL)), fmi_type="ModelExchange", solver="CVode",
                            relative_tolerance=1e-10, output_interval=0.01, stop_time=3.0,
                            output=["h", "t_bounce"])
    ours = ball("substeps: 1")
    theirs = np.unique(ref["t_bounce"])[1:]
    assert theirs.size == bounce_times(ours).size
    assert np.max(np.abs(theirs - bounce_times(ours))) < 1e-6    # the bound
    grid = np.round(ours.times, 10)
    last = [np.flatnonzero(np.isclose(ref["time"], t, rtol=0, atol=1e-10))[-1] for t in grid]
    assert np.max(np.abs(ref["h"][last] - ours["ball.h"])) < 1e-4


@pytest.mark.parametrize("extra", ["substeps: 3",
                                   "solver: rk45\n    tolerance: {relative: 1.0e-6}"])
def test_both_loops_give_the_same_bits_with_events(extra):
    compiled = ball(extra, engine="compiled", parameters="{drag: 0.3}")
    python = ball(extra, engine="python", parameters="{drag: 0.3}")
    assert compiled.engine == "compiled" and python.engine == "python"
    np.testing.assert_array_equal(compiled.data, python.data)
    assert compiled.solver_stats == python.solver_stats


def test_rk4_keeps_its_fourth_order_across_bounces():
    """With linear drag (1 /s) the flight is no parabola: against a run at 128 substeps of
    the 50 ms step, the error falls by about 2^4 per halving of the substep (measured
    15.4, 15.2, 15.4; end-of-step events gave order 1)."""
    drag = "{drag: 1.0}"
    reference = ball("substeps: 128", step=0.05, parameters=drag)["ball.h"]
    errors = [np.max(np.abs(ball(f"substeps: {m}", step=0.05, parameters=drag)["ball.h"]
                            - reference)) for m in (1, 2, 4, 8)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.7 < o < 4.3 for o in orders), (errors, orders)


def test_the_adaptive_solver_meets_its_tolerance_and_reports_its_work():
    """Communication every 0.1 s: the solver chooses its own steps inside."""
    drag = "{drag: 1.0}"
    reference = ball("substeps: 128", step=0.1, parameters=drag)
    loose = ball("solver: rk45\n    tolerance: {relative: 1.0e-5, absolute: 1.0e-7}",
                 step=0.1, parameters=drag)
    tight = ball("solver: rk45\n    tolerance: {relative: 1.0e-9, absolute: 1.0e-11}",
                 step=0.1, parameters=drag)
    for r, bound in ((loose, 1e-3), (tight, 1e-7)):
        assert np.max(np.abs(r["ball.h"] - reference["ball.h"])) < bound
        assert np.max(np.abs(bounce_times(r) - bounce_times(reference))) < bound
    assert tight.solver_stats["ball"]["steps"] > loose.solver_stats["ball"]["steps"]
    assert loose.solver_stats["ball"]["events"] == reference.solver_stats["ball"]["events"]


def test_a_time_event_is_taken_at_its_time_not_at_the_next_step():
    """A kick of +2 m/s at t = 0.2037 s, between two communication points: the impact
    follows from the closed form of the kicked parabola."""
    tk, vk = 0.2037, 2.0
    r = ball("substeps: 1", stop=1.0, parameters=f"{{t_kick: {tk}, v_kick: {vk}}}")
    hk, vk1 = H0 - 0.5 * G * tk ** 2, -G * tk + vk
    impact = tk + (vk1 + math.sqrt(vk1 ** 2 + 2 * G * hk)) / G
    assert bounce_times(r)[0] == pytest.approx(impact, abs=1e-9)
    assert r.solver_stats["ball"]["events"] == 2   # the kick, the impact


@pytest.mark.parametrize("t_kick", [0.0175, 0.0176, 0.0025 * 7])
def test_a_time_event_on_a_substep_boundary_is_not_lost(t_kick):
    """Four substeps of a 10 ms step end at t + k 2.5 ms; a kick on (or one rounding step
    beside) such a boundary happens, at its time, in both loops."""
    runs = [ball("substeps: 4", stop=0.2, engine=engine,
                 parameters=f"{{t_kick: {t_kick}, v_kick: 5.0}}")
            for engine in ("python", "compiled")]
    for r in runs:
        assert r["ball.kicked"][-1] == 1.0
        # after the kick: v = -g t + 5 exactly (a parabola is exact for RK4)
        late = r.times > t_kick + 1e-9
        np.testing.assert_allclose(r["ball.v"][late], -G * r.times[late] + 5.0, atol=1e-9)
    np.testing.assert_array_equal(runs[0].data, runs[1].data)


def test_solver_settings_are_checked_with_their_place(msd_path):
    with pytest.raises(DiagramError) as err:
        cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  plant: {{fmu: {msd_path}, solver: rk45}}
""").plan()
    text = str(err.value)
    assert "plant" in text and "ModelExchange" in text
    with pytest.raises(DiagramError) as err:
        cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  ball: {{fmu: {BALL}, fmi_type: ModelExchange, tolerance: {{relative: 1.0e-6}}}}
""").plan()
    assert "rk45" in str(err.value)
    with pytest.raises(DiagramError) as err:
        cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  ball: {{fmu: {BALL}, fmi_type: ModelExchange, solver: cvode}}
""").plan()
    assert "solver" in str(err.value) and "rk45" in str(err.value)


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_zeno_ball_stops_at_its_accumulation_time_with_a_located_message(engine):
    """e = 0.5 and v_min = 0 (the model allows it): the bounces accumulate at
    t_Z = sqrt(2 h0 / g) (1 + e) / (1 - e) = 1.3546 s. The integrator stops there with
    a message, in both loops, instead of taking events forever."""
    r = ball(stop=3.0, engine=engine, parameters="{e: 0.5, v_min: 0.0}")
    t_zeno = math.sqrt(2 * 1.0 / G) * 1.5 / 0.5
    assert r.status == "failed"
    assert "chattering: more than 1000 events within one step" in str(r.error)
    assert r.error.block == "ball" and abs(r.error.time - t_zeno) <= 0.01
    assert r.times[-1] == pytest.approx(r.error.time - 0.01)   # what came before is kept


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_an_event_iteration_that_never_converges_stops_with_a_located_message(engine,
                                                                              tmp_path):
    """The ball, changed to ask for another event iteration at every bounce
    (COSIM_ITERATE: fmi2NewDiscreteStates says newDiscreteStatesNeeded forever): the
    integrator stops after 1000 iterations at the first impact, sqrt(2 h0 / g)."""
    source = tmp_path / "ball"
    shutil.copytree(BALL, source)
    model = source / "sources" / "bouncing_ball_model.c"
    text = model.read_text()
    head = "static int event(cosim_vars *v, int *states_changed)\n{\n"
    assert text.count(head) == 1
    model.write_text(text.replace(head, head + "    if (v->r[R_TIME] > 0.0) {\n"
                                               "        *states_changed = COSIM_ITERATE;\n"
                                               "        return 0;\n    }\n"))
    r = ball(stop=1.0, engine=engine, fmu=source)
    assert r.status == "failed"
    assert "the event iteration does not converge (fmi2NewDiscreteStates asked for another " \
        "iteration 1000 times)" in str(r.error)
    assert "returned Error" not in str(r.error)      # no FMI call failed
    impact = math.sqrt(2 * H0 / G)
    assert r.error.block == "ball" and abs(r.error.time - impact) <= 0.01
    assert r.times[-1] < impact                      # what came before is kept
