"""The fixed-step loop: ordering, Gauss-Seidel vs Jacobi, multi-rate hold, events, faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim import Block, Parameter, Signal


def chain(algorithm: str, h: float = 0.1, n: int = 10, c: float = 2.0):
    d = cosim.loads(f"""
time: {{start: 0, stop: {n * h}, step: {h}}}
algorithm: {algorithm}
blocks:
  src: {{type: Constant, parameters: {{value: {c}}}}}
  a: {{type: Integrator}}
  b: {{type: Integrator}}
connections:
  - {{from: src.y, to: a.u}}
  - {{from: a.y, to: b.u}}
""")
    return d.run()


@pytest.mark.slow
def test_gauss_seidel_and_jacobi_differ_exactly_as_they_should_on_a_chain():
    h, c = 0.1, 2.0
    gs, jac = chain("gauss-seidel"), chain("jacobi")
    k = np.arange(11)
    # a integrates a constant: the same under both.
    np.testing.assert_allclose(gs["a.y"], c * h * k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jac["a.y"], c * h * k, rtol=0, atol=1e-12)
    # b integrates a: Gauss-Seidel uses a(t_{n+1}), Jacobi a(t_n).
    np.testing.assert_allclose(gs["b.y"], c * h * h * k * (k + 1) / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jac["b.y"], c * h * h * k * (k - 1) / 2, rtol=0, atol=1e-12)
    assert gs.order == ["src", "a", "b"]


@pytest.mark.slow
def test_multi_rate_block_holds_its_outputs_between_its_steps():
    d = cosim.loads("""
time: {start: 0, stop: 0.1, step: 0.001}
blocks:
  slow: {type: Sine, step: 0.01, parameters: {amplitude: 1.0, frequency: 3.0}}
  fast: {type: Integrator}
  sampler: {type: Integrator, step: 0.005}
connections:
  - {from: slow.y, to: fast.u}
  - {from: slow.y, to: sampler.u}
""")
    r = d.run()
    t = r.times
    held_at = np.floor(t / 0.01 + 1e-9) * 0.01
    np.testing.assert_allclose(r["slow.y"], np.sin(2 * math.pi * 3 * held_at), atol=1e-15)
    # The base-rate integrator sums the held value over every base step (Gauss-Seidel:
    # the slow output it sees over [t_n, t_n+1] is the one published at t_n).
    expected_fast = np.concatenate([[0.0], np.cumsum(np.sin(2 * math.pi * 3 * held_at[:-1]))
                                    * 0.001])
    np.testing.assert_allclose(r["fast.y"], expected_fast, atol=1e-14)
    # The 5 ms integrator samples its input at its own instants and holds it 5 ms.
    m = np.arange(0, 21)
    u_at = np.sin(2 * math.pi * 3 * np.floor(m * 0.005 / 0.01 + 1e-9) * 0.01)
    expected_slow = np.concatenate([[0.0], np.cumsum(u_at[:-1]) * 0.005])
    np.testing.assert_allclose(r["sampler.y"][::5], expected_slow, atol=1e-14)
    # ... and holds its output in between.
    assert np.all(r["sampler.y"][1:5] == r["sampler.y"][0])


@pytest.mark.slow
def test_blocks_coupled_through_distinct_ports_settle_in_one_step(msd_path):
    """msd.x -> gain -> msd.F -> msd.a is no algebraic loop, but needs two passes."""
    d = cosim.loads(f"""
time: {{start: 0, stop: 0.2, step: 0.001}}
blocks:
  plant: {{fmu: {msd_path}, parameters: {{k: 50.0, c: 0.3, x0: 0.2}}}}
  feedback: {{type: Gain, parameters: {{k: -30.0}}}}
connections:
  - {{from: plant.x, to: feedback.u, check_units: false}}
  - {{from: feedback.y, to: plant.F, check_units: false}}
""")
    r = d.run()
    x, v, a, F = (r[c] for c in ("plant.x", "plant.v", "plant.a", "plant.F"))
    np.testing.assert_allclose(F, -30.0 * x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a, (F - 50.0 * x - 0.3 * v) / 1.0, rtol=0, atol=1e-12)
    # Closed loop: a mass on a spring of 80 N/m; check the frequency against the closed form.
    wd = math.sqrt(80.0 - (0.3 / 2) ** 2)
    t = r.times
    exact = 0.2 * np.exp(-0.15 * t) * (np.cos(wd * t) + 0.15 / wd * np.sin(wd * t))
    assert np.max(np.abs(x - exact)) < 2e-3 * 0.2


@pytest.mark.slow
def test_timed_events_set_a_parameter_and_an_input(msd_path):
    d = cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  level: {{type: Constant, parameters: {{value: 1.0}}}}
  plant: {{fmu: {msd_path}, parameters: {{k: 0.0, c: 0.0, x0: 0.0}}}}
events:
  - {{at: 0.5, block: level, parameter: value, value: 3.0}}
  - {{at: 0.25, block: plant, input: F, value: 2.0}}
""")
    r = d.run()
    t = r.times
    assert np.all(r["level.y"][t < 0.5 - 1e-9] == 1.0)
    assert np.all(r["level.y"][t >= 0.5 - 1e-9] == 3.0)
    # A free unit mass pushed by 2 N from t = 0.25 s: x = (t - 0.25)^2.
    tau = np.clip(t - 0.25, 0, None)
    np.testing.assert_allclose(r["plant.x"], tau ** 2, atol=1e-12)


def test_an_event_on_a_fixed_fmu_parameter_is_refused_before_the_run(msd_path):
    with pytest.raises(cosim.DiagramError, match="x0.*cannot change during a run"):
        cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  plant: {{fmu: {msd_path}}}
events:
  - {{at: 0.5, block: plant, parameter: x0, value: 3.0}}
""").plan()


@pytest.mark.slow
def test_same_diagram_twice_gives_bit_identical_results(msd_path):
    text = f"""
time: {{start: 0, stop: 2, step: 0.001}}
blocks:
  plant: {{fmu: {msd_path}, parameters: {{x0: 0.0}}}}
  push: {{type: Sine, parameters: {{amplitude: 3.0, frequency: 1.7}}}}
connections:
  - {{from: push.y, to: plant.F, check_units: false}}
"""
    for algorithm in ("gauss-seidel", "jacobi"):
        first = cosim.loads(text).run(algorithm=algorithm)
        second = cosim.loads(text).run(algorithm=algorithm)
        assert first.data.tobytes() == second.data.tobytes()


class Exploding(Block):
    """Output 1/(t0 - t): finite until t0, then the division breaks."""

    type_name = "test.Exploding"
    parameters = (Parameter("t0", 0.5, "s"), Parameter("mode", 0, kind="int"))
    outputs = (Signal("y"),)

    @staticmethod
    def output(t, u, x, p, y):
        if t >= p[0]:
            if p[1] == 1:
                raise RuntimeError("the model broke")
            y[0] = float("nan")
        else:
            y[0] = 1.0 / (p[0] + 1.0 - t)

    @staticmethod
    def update(t, h, u, x, p):
        pass


cosim.register_block(Exploding)


@pytest.mark.parametrize("mode, reason", [(0, "not finite"), (1, "the model broke")])
def test_a_fault_stops_the_run_cleanly_and_keeps_what_was_recorded(mode, reason):
    d = cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  bad: {{type: test.Exploding, parameters: {{t0: 0.5, mode: {mode}}}}}
  sum: {{type: Integrator}}
connections:
  - {{from: bad.y, to: sum.u}}
""")
    r = d.run()
    assert r.status == "failed"
    assert r.error.block == "bad"
    assert r.error.time == pytest.approx(0.5)
    assert reason in str(r.error)
    # Sample 0.49 s holds the inputs applied over [0.49, 0.5] s, which under
    # Gauss-Seidel already carry the fault: complete, finite samples end at 0.48 s.
    assert r.data.shape[0] == 49
    assert np.all(np.isfinite(r.data))
    assert r.times[-1] == pytest.approx(0.48)


def test_block_type_given_as_an_import_path():
    d = cosim.loads("""
time: {start: 0, stop: 0.3, step: 0.1}
blocks:
  e: {type: "cosim.blocks.sources:Sine", parameters: {frequency: 2.0}}
""")
    r = d.run()
    np.testing.assert_allclose(r["e.y"], np.sin(4 * np.pi * r.times), atol=1e-15)


def test_an_event_between_samples_says_when_it_takes_effect():
    """An event at 0.4 ms on a 1 ms grid acts at 1 ms: a located warning says so (and the
    spring's stiffness does change at that sample, not before)."""
    import warnings
    from cosim.errors import EventTimingWarning
    text = """
time: {start: 0.0, stop: 0.01, step: 0.001}
blocks:
  mass: {type: Mass, parameters: {v0: 1.0}}
  spring: {type: SpringDamper, parameters: {k: 100.0}}
bonds:
  - {between: [mass.flange, spring.flange]}
events:
  - {at: 0.0004, block: spring, parameter: k, value: 200.0}
  - {at: 0.002, block: spring, parameter: k, value: 300.0}
"""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = cosim.loads(text).run(engine="python")
    timing = [w for w in caught if issubclass(w.category, EventTimingWarning)]
    assert len(timing) == 1                      # the event on the grid says nothing
    message = str(timing[0].message)
    assert "0.0004 s" in message and "takes effect at 0.001 s" in message
    assert ":9:" in message                      # the event's line in the YAML
    works = [e["time_s"] for e in result.audit()["events"]]
    assert works == [pytest.approx(0.001), pytest.approx(0.002)]
