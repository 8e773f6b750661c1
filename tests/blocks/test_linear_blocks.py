"""LTI, LowPass and LtiImpedance against python-control and closed forms.

Every block is driven through a diagram (``cosim.loads(...).run()``) and its
recorded output is compared with an independent computation: python-control's
own discretisation and simulation of the same continuous system, or the
continuous closed form where ZOH is exact.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import cosim

from ..support import Mass2D  # noqa: F401  (registers type test.Mass2D)


def lowpass_step(cutoff: float, h: float = 1e-3, stop: float = 0.05, method: str = "zoh"):
    return cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {h}}}
blocks:
  s: {{type: Step, parameters: {{initial: 0.0, final: 1.0, time: 0.0}}}}
  f: {{type: LowPass, parameters: {{cutoff: {cutoff}, method: {method}}}}}
connections:
  - {{from: s.y, to: f.u}}
""").run()


# ----------------------------------------------------------------- LowPass


@pytest.mark.slow
@pytest.mark.parametrize("cutoff", [120.0, 50.0])
def test_lowpass_step_equals_python_control_zoh_and_the_continuous_closed_form(cutoff):
    h = 1e-3
    r = lowpass_step(cutoff, h)
    assert r.status == "ok"
    t, y = r.times, r["f.y"]
    tau = 1.0 / (2 * math.pi * cutoff)
    g = control.tf([1.0], [tau, 1.0])
    gd = control.sample_system(g, h, method="zoh")
    _, ys = control.step_response(gd, T=t)
    np.testing.assert_allclose(y, np.squeeze(ys), rtol=0, atol=1e-12)
    _, yf = control.forced_response(gd, T=t, U=np.ones_like(t))
    np.testing.assert_allclose(y, np.squeeze(yf), rtol=0, atol=1e-12)
    # ZOH is exact for a step: the samples lie on the continuous response.
    np.testing.assert_allclose(y, 1.0 - np.exp(-t / tau), rtol=0, atol=1e-12)
    # A first-order low-pass has no direct feedthrough under ZOH.
    assert y[0] == 0.0


def test_lowpass_tustin_differs_from_zoh_and_matches_python_control_tustin():
    h, cutoff = 1e-3, 120.0
    zoh = lowpass_step(cutoff, h, method="zoh")
    tus = lowpass_step(cutoff, h, method="tustin")
    t = tus.times
    tau = 1.0 / (2 * math.pi * cutoff)
    gd = control.sample_system(control.tf([1.0], [tau, 1.0]), h, method="tustin")
    _, yt = control.forced_response(gd, T=t, U=np.ones_like(t))
    np.testing.assert_allclose(tus["f.y"], np.squeeze(yt), rtol=0, atol=1e-12)
    # Tustin has a direct term (y[0] = h / (2 tau + h) for a unit step) and is not exact.
    assert tus["f.y"][0] == pytest.approx(h / (2 * tau + h), rel=1e-12)
    assert np.max(np.abs(tus["f.y"] - zoh["f.y"])) > 1e-2
    # Both settle at the DC gain 1.
    assert tus["f.y"][-1] == pytest.approx(1.0, abs=1e-6)
    assert zoh["f.y"][-1] == pytest.approx(1.0, abs=1e-6)


# ----------------------------------------------------------------- LTI


A = [[0.0, 1.0], [-400.0, -8.0]]
B = [[0.0], [1.0]]
C = [[300.0, 2.0]]


def two_channel_lti(D: float, stop: float = 0.2, h: float = 1e-3,
                    algorithm: str = "gauss-seidel"):
    return cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {h}}}
algorithm: {algorithm}
blocks:
  u0: {{type: Sine, parameters: {{amplitude: 1.0, frequency: 3.0}}}}
  u1: {{type: Sine, parameters: {{amplitude: 0.5, frequency: 11.0, phase: 0.4}}}}
  g:
    type: LTI
    parameters:
      system: {{A: {A}, B: {B}, C: {C}, D: [[{D}]]}}
      channels: 2
connections:
  - {{from: u0.y, to: "g.u[0]"}}
  - {{from: u1.y, to: "g.u[1]"}}
""")


def _inputs(t):
    return np.vstack([np.sin(2 * math.pi * 3.0 * t), 0.5 * np.sin(2 * math.pi * 11.0 * t + 0.4)])


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("D", [0.0, 0.7])
def test_two_channel_state_space_matches_python_control_forced_response(D, algorithm):
    """A discrete-time block samples its input at t_n under either algorithm."""
    h = 1e-3
    r = two_channel_lti(D, h=h, algorithm=algorithm).run()
    t = r.times
    u = _inputs(t)
    sysd = control.sample_system(control.ss(A, B, C, [[D]]), h, method="zoh")
    for ch in range(2):
        _, y = control.forced_response(sysd, T=t, U=u[ch])
        np.testing.assert_allclose(r[f"g.y[{ch}]"], np.squeeze(y), rtol=0, atol=1e-12)
    # Channels are independent copies: channel 1 ignores input 0 and vice versa.
    assert np.max(np.abs(r["g.y[0]"] - r["g.y[1]"])) > 1e-2


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_lowpass_delayed_step_is_exact(algorithm):
    h, cutoff, t_step = 1e-3, 50.0, 0.01
    r = cosim.loads(f"""
time: {{start: 0, stop: 0.06, step: {h}}}
algorithm: {algorithm}
blocks:
  s: {{type: Step, parameters: {{time: {t_step}}}}}
  f: {{type: LowPass, parameters: {{cutoff: {cutoff}}}}}
connections:
  - {{from: s.y, to: f.u}}
""").run()
    t = r.times
    tau = 1.0 / (2 * math.pi * cutoff)
    expected = np.where(t >= t_step - 1e-12, 1.0 - np.exp(-(t - t_step) / tau), 0.0)
    np.testing.assert_allclose(r["f.y"], expected, rtol=0, atol=1e-12)


def _output_feedthrough(diagram, block: str):
    plan = diagram.plan()
    try:
        b = next(b for b in plan.blocks if b.name == block)
        return b.output_signals[0].feedthrough
    finally:
        plan.close()


def test_direct_feedthrough_exactly_when_D_is_nonzero():
    assert _output_feedthrough(two_channel_lti(0.7), "g") != ()
    assert "u" in _output_feedthrough(two_channel_lti(0.7), "g")
    assert _output_feedthrough(two_channel_lti(0.0), "g") == ()


def lti_loop(D, algorithm="gauss-seidel"):
    return cosim.loads(f"""
time: {{start: 0, stop: 0.01, step: 0.001}}
algorithm: {algorithm}
blocks:
  s: {{type: Step}}
  add: {{type: Add}}
  g: {{type: LTI, parameters: {{system: {{A: [[-1.0]], B: [[1.0]], C: [[1.0]], D: [[{D}]]}}}}}}
  k: {{type: Gain, parameters: {{k: -2.0}}}}
connections:
  - {{from: s.y, to: add.a}}
  - {{from: k.y, to: add.b}}
  - {{from: add.y, to: g.u}}
  - {{from: g.y, to: k.u}}
""")


@pytest.mark.slow
def test_lti_with_d_zero_breaks_a_loop_and_with_d_nonzero_closes_an_algebraic_one():
    assert lti_loop(0.0).run().status == "ok"
    with pytest.raises(cosim.DiagramError, match="algebraic loop"):
        lti_loop(0.5).plan()


LOOP_BUG = (
    "engine (cosim/engine/loop.py, run_plan): the LTI (no feedthrough) is ordered before "
    "the Add that feeds it, gathers Add's output of t_n-1 in the output pass and, under "
    "Jacobi or as a discrete_time block under Gauss-Seidel, steps with it: "
    "x_1 = 0 instead of Bd, the loop lags one step")


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_lti_in_a_feedback_loop_is_the_closed_loop_difference_equation(algorithm):
    r = lti_loop(0.0, algorithm).run()
    h = 1e-3
    ad, bd = math.exp(-h), 1.0 - math.exp(-h)   # ZOH of 1/(s + 1)
    x = [0.0]
    for _ in range(r.times.size - 1):            # u_n = 1 - 2 y_n, y_n = x_n
        x.append(ad * x[-1] + bd * (1.0 - 2.0 * x[-1]))
    np.testing.assert_allclose(r["g.y"], x, rtol=0, atol=1e-15)


def test_discrete_system_with_its_own_dt_runs_and_a_different_dt_is_refused():
    text = """
time: {{start: 0, stop: 0.02, step: 0.001}}
blocks:
  s: {{type: Step}}
  g: {{type: LTI, {step}parameters: {{system: {{num: [0.2], den: [1.0, -0.8], dt: 0.002}}}}}}
connections:
  - {{from: s.y, to: g.u}}
"""
    with pytest.raises(cosim.DiagramError, match="dt"):
        cosim.loads(text.format(step="")).plan()
    r = cosim.loads(text.format(step="step: 0.002, ")).run()
    assert r.status == "ok"
    # y_n = 0.2 (1 + 0.8 + ... + 0.8^(n-1)) = 1 - 0.8^n at the block's own 2 ms steps.
    n = np.arange(r.times.size) // 2
    np.testing.assert_allclose(r["g.y"], 1.0 - 0.8 ** n, rtol=0, atol=1e-12)


def test_lti_needs_a_system_definition():
    with pytest.raises(cosim.DiagramError, match="system"):
        cosim.loads("""
time: {start: 0, stop: 0.01, step: 0.001}
blocks:
  g: {type: LTI, parameters: {system: {num: [1.0]}}}
""").plan()


# ----------------------------------------------------------------- LtiImpedance




def impedance_run(h: float, m=0.5, k=200.0, b=2.0, v0=(0.3, -0.2), stop=1.0):
    return cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {h}}}
blocks:
  mass: {{type: test.Mass2D, parameters: {{m: {m}, v0: {list(v0)}}}}}
  hand: {{type: LtiImpedance, parameters: {{system: {{num: [{b}, {k}], den: [1.0, 0.0]}}}}}}
bonds:
  - {{between: [mass.flange, hand.hand]}}
""").run()


def test_spring_damper_impedance_on_a_mass_is_the_damped_oscillator_to_order_h():
    m, k, b, v0 = 0.5, 200.0, 2.0, np.array([0.3, -0.2])
    zeta_w = b / (2 * m)
    wd = math.sqrt(k / m - zeta_w ** 2)

    def exact(t):
        # x(0) = 0, v(0) = v0: x = v0/wd e^{-zeta w t} sin(wd t).
        env = np.exp(-zeta_w * t)
        x = np.outer(env * np.sin(wd * t) / wd, v0)
        v = np.outer(env * (np.cos(wd * t) - zeta_w / wd * np.sin(wd * t)), v0)
        return x, v

    errors = []
    for h in (1e-3, 5e-4):
        r = impedance_run(h, m, k, b, tuple(float(c) for c in v0))
        assert r.status == "ok"
        x, v = exact(r.times)
        px = np.column_stack([r["mass.p[0]"], r["mass.p[1]"]])
        vx = np.column_stack([r["mass.v[0]"], r["mass.v[1]"]])
        err = max(np.max(np.abs(px - x)) / np.max(np.abs(x)),
                  np.max(np.abs(vx - v)) / np.max(np.abs(v)))
        errors.append(err)
        # The force on the mass is the impedance's: F = -(k x + b v) (per axis).
        F = np.column_stack([r["hand.F[0]"], r["hand.F[1]"]])
        assert np.max(np.abs(F + k * x + b * v)) < 0.05 * np.max(np.abs(F))
    assert errors[0] < 0.1
    # First order in h: halving the step halves the error (between 1.6x and 2.6x).
    assert 1.6 < errors[0] / errors[1] < 2.6


def test_spring_damper_impedance_is_passive():
    r = impedance_run(1e-3)
    h = r.base_step
    v = np.column_stack([r["hand.v[0]"], r["hand.v[1]"]])
    F = np.column_stack([r["hand.F[0]"], r["hand.F[1]"]])
    # The meter's rule for an impedance port: -v_held . (F_n + F_n+1) / 2 h.
    steps = -np.sum(v[:-1] * (F[:-1] + F[1:]), axis=1) * h / 2
    running = np.concatenate([[0.0], np.cumsum(steps)])
    assert running[-1] == pytest.approx(r.port_energy["hand.hand"], rel=1e-9, abs=1e-12)
    # It starts with nothing stored: the energy taken in never goes negative (beyond
    # the O(h) of sampling), and over the run it absorbs most of the initial 0.5 m v0^2.
    e0 = 0.5 * 0.5 * (0.3 ** 2 + 0.2 ** 2)
    assert np.min(running) >= -1e-3 * e0
    assert running[-1] > 0.5 * e0


def test_spring_damper_impedance_bond_creates_little_energy_under_gauss_seidel():
    r = impedance_run(1e-3)
    e0 = 0.5 * 0.5 * (0.3 ** 2 + 0.2 ** 2)
    # The mass lost what the impedance took in, up to the sampling of the bond.
    residual = r.port_energy["mass.flange"] + r.port_energy["hand.hand"]
    assert abs(residual) < 1e-2 * e0


@pytest.mark.slow  # two fresh processes, one imports python-control: 3.1-3.4 s
def test_a_known_filter_needs_no_python_control_and_keeps_its_bits(tmp_path):
    """The discretisation is cached by what it depends on: a second process gets the same
    float64 matrices without importing python-control (a second of every run)."""
    import json as _json
    import os
    import subprocess
    import sys
    code = """
import json, sys
from cosim.blocks.lti import LowPass
f = LowPass("f", {"cutoff": 120.0, "channels": 2}, 0.0005)
print(json.dumps({"control": "control" in sys.modules,
                  "m": [f.A.tolist(), f.B.tolist(), f.C.tolist(), f.D.tolist()]}))
"""
    env = dict(os.environ, COSIM_CACHE_DIR=str(tmp_path))
    runs = [_json.loads(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                       capture_output=True, text=True).stdout)
            for _ in range(2)]
    assert runs[0]["control"] and not runs[1]["control"]
    assert runs[0]["m"] == runs[1]["m"]                 # floats through repr: every bit
    assert list((tmp_path / "lti").glob("*.npz"))
