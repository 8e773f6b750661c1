"""FMU blocks against fmpy.simulate_fmu, closed forms, and native blocks they are bonded to."""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest

import cosim
from cosim.fmu.build import resolve_fmu

from ..conftest import ROOT

OUTPUTS = ["x", "v", "E_stored", "E_dissipated", "E_port"]
PARAMS = {"m": 1.5, "k": 80.0, "c": 0.4, "x0": 0.1}


def single(path, step=1e-3, stop=5.0, algorithm="gauss-seidel", extra="", **more):
    params = ", ".join(f"{k}: {v}" for k, v in {**PARAMS, **more}.items())
    return cosim.loads(f"""
time: {{start: 0.0, stop: {stop}, step: {step}}}
algorithm: {algorithm}
blocks:
  plant: {{fmu: {path}, parameters: {{{params}}}{extra}}}
record: [{", ".join("plant." + o for o in OUTPUTS)}]
""").run()


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ["msd_path", "msd3_path"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_single_fmu_matches_fmpy_simulate_fmu(fixture, algorithm, request):
    path = request.getfixturevalue(fixture)
    ref = fmpy.simulate_fmu(str(resolve_fmu(path)), start_time=0.0, stop_time=5.0,
                            step_size=1e-3, output_interval=1e-3, output=OUTPUTS,
                            start_values=PARAMS)
    r = single(path, algorithm=algorithm)
    assert r.ok and r.data.shape[0] == len(ref) == 5001
    np.testing.assert_array_equal(r.times, ref["time"])
    for name in OUTPUTS:
        np.testing.assert_allclose(r[f"plant.{name}"], ref[name], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_model_exchange_integrated_by_the_block_matches_the_closed_form(msd_path):
    r = single(msd_path, step=1e-3, extra=", fmi_type: ModelExchange, substeps: 2")
    m, k, c, x0 = PARAMS["m"], PARAMS["k"], PARAMS["c"], PARAMS["x0"]
    zeta_w = c / (2 * m)
    wd = math.sqrt(k / m - zeta_w ** 2)
    t = r.times
    exact = x0 * np.exp(-zeta_w * t) * (np.cos(wd * t) + zeta_w / wd * np.sin(wd * t))
    assert np.max(np.abs(r["plant.x"] - exact)) < 1e-9
    # The model's own energy ledger closes: stored + dissipated stays at its start value.
    total = r["plant.E_stored"] + r["plant.E_dissipated"]
    assert np.max(np.abs(total - total[0])) < 1e-9 * total[0]


def test_model_exchange_with_rk4_equals_co_simulation_with_the_same_substeps(msd_path):
    cs = single(msd_path, n_substeps=4)
    me = single(msd_path, extra=", fmi_type: ModelExchange, substeps: 4")
    np.testing.assert_allclose(me["plant.x"], cs["plant.x"], rtol=0, atol=1e-13)


@pytest.mark.slow
def test_integer_and_boolean_variables_travel(msd_path, msd3_path):
    for path in (msd_path, msd3_path):
        r = cosim.loads(f"""
time: {{start: 0, stop: 0.5, step: 0.01}}
blocks:
  free: {{fmu: {path}, parameters: {{n_substeps: 3, x0: 0.1}}}}
  held: {{fmu: {path}, parameters: {{clamp_to_rest: true, x0: 0.1}}}}
record: [free.n_steps, free.moving, held.x, held.moving]
""").run()
        np.testing.assert_array_equal(r["free.n_steps"], np.arange(51))
        assert r["free.moving"][0] == 0 and np.all(r["free.moving"][5:] == 1)
        assert np.all(r["held.x"] == 0.1) and np.all(r["held.moving"] == 0)


@pytest.mark.slow
def test_two_instances_of_one_fmu_are_independent(msd_path):
    r = cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.001}}
blocks:
  soft: {{fmu: {msd_path}, parameters: {{k: 10.0}}}}
  stiff: {{fmu: {msd_path}, parameters: {{k: 1000.0}}}}
""").run()
    for name, k in (("soft", 10.0), ("stiff", 1000.0)):
        ref = fmpy.simulate_fmu(str(resolve_fmu(msd_path)), stop_time=1.0, step_size=1e-3,
                                output_interval=1e-3, output=["x"], start_values={"k": k})
        np.testing.assert_allclose(r[f"{name}.x"], ref["x"], rtol=0, atol=1e-12)


def test_fmu_mass_bonded_to_a_native_spring_damper_exchanges_energy_honestly():
    """The oscillator example: FMU mass (no own spring) against a native spring-damper."""
    r = cosim.load(ROOT / "diagrams/examples/oscillator.yaml").run()
    assert r.ok
    e_plant, e_coupling = r.port_energy["plant.flange"], r.port_energy["coupling.flange"]
    # Each side's meter matches the energy its block really took in: the FMU's own
    # integral of F v, the spring-damper's stored plus dissipated energy.
    assert abs(e_plant - r["plant.E_port"][-1]) < 1e-9 * abs(e_plant)
    stored_lost = r["coupling.E_spring"][-1] + r["coupling.E_damper"][-1]
    assert abs(e_coupling - stored_lost) < 1e-3 * stored_lost
    # Energy flowed from the moving mass into the coupling; sampling the bond under
    # Gauss-Seidel loses a little (0.05 % of what went through at this step).
    assert e_plant < 0 < e_coupling
    assert 0 < -(e_plant + e_coupling) < 1e-3 * e_coupling
    # Physics: mass 1 kg, k = 400 N/m, c = 0.8 N s/m, v0 = 0.5 m/s, x0 = 0.
    t = r.times
    zw, wd = 0.4, math.sqrt(400.0 - 0.16)
    exact = 0.5 / wd * np.exp(-zw * t) * np.sin(wd * t)
    assert np.max(np.abs(r["plant.x"] - exact)) < 0.01 * 0.5 / wd
    # Energy: kinetic + spring + damper losses stays at the initial 0.125 J to 0.1 %.
    total = r["plant.E_stored"] + r["coupling.E_spring"] + r["coupling.E_damper"]
    assert abs(total[-1] - 0.125) < 1.25e-4


@pytest.mark.slow
def test_jacobi_coupling_creates_energy_that_gauss_seidel_does_not():
    """A known property of explicit coupling, measured by the bond's two meters."""
    residual = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        r = cosim.load(ROOT / "diagrams/examples/oscillator.yaml",
                       {"time.step": 1e-3}).run(algorithm=algorithm)
        residual[algorithm] = r.port_energy["plant.flange"] + r.port_energy["coupling.flange"]
    assert residual["jacobi"] > 0.5 * 0.125        # created: over half the initial 0.125 J
    assert abs(residual["gauss-seidel"]) < 1e-3 * 0.125


def test_an_fmu_error_in_the_loop_is_located_and_quotes_the_fmu_log(msd_path):
    r = cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  plant: {{fmu: {msd_path}}}
events:
  - {{at: 0.3, block: plant, parameter: m, value: 0.0}}
""").run()
    assert r.status == "failed"
    assert r.error.block == "plant"
    assert r.error.time == pytest.approx(0.3)
    message = str(r.error)
    assert "fmi2DoStep returned Error" in message
    assert "is -nan at t = 0.30" in message.lower()   # the FMU's own log line
    assert r.data.shape[0] == 30 and np.all(np.isfinite(r.data))


def test_a_percent_sign_in_what_the_fmu_logs_stays_a_character(msd_path):
    """The FMU echoes a wrong GUID in its log; printf directives in it must not be read."""
    import dataclasses

    from fmpy import extract

    from cosim.errors import FmiCallError
    from cosim.fmu.description import read_interface
    from cosim.fmu.fmi2 import Fmi2CoSimulation

    path = resolve_fmu(msd_path)
    iface = dataclasses.replace(read_interface(path), guid="{%s%s%s%n-not-the-guid}")
    with pytest.raises(FmiCallError, match="fmi2Instantiate") as caught:
        Fmi2CoSimulation(iface, extract(str(path)), "plant")
    assert "%s%s%s%n-not-the-guid" in str(caught.value)
