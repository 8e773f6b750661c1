"""Tests of the msd (FMI 2 CS + ME) and msd3 (FMI 3 CS) FMUs and of cosim/fmu/common."""

from __future__ import annotations

import ctypes
import math
import os
import shutil
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

from cosim.fmu.build import resolve_fmu

REPO = Path(__file__).parents[2]
FMUS = REPO / "fmus"
M, K, C, X0 = 1.0, 100.0, 0.5, 0.1
OUTPUTS = ["x", "v", "a", "E_stored", "E_dissipated", "E_port", "n_steps", "moving"]


@pytest.fixture(autouse=True)
def cache() -> Path:
    """The session's cache (tests/conftest.py), never ~/.cache: the FMUs are built once
    for the whole session, not again for this module."""
    return Path(os.environ["COSIM_CACHE_DIR"])


@pytest.fixture
def msd(cache) -> str:
    return str(resolve_fmu(FMUS / "msd"))


@pytest.fixture
def msd3(cache) -> str:
    return str(resolve_fmu(FMUS / "msd3"))


def closed_form(t, m=M, k=K, c=C, x0=X0, v0=0.0):
    """Free response of the underdamped oscillator."""
    wn = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    assert zeta < 1.0
    wd = wn * math.sqrt(1.0 - zeta**2)
    return np.exp(-zeta * wn * t) * (x0 * np.cos(wd * t) + (v0 + zeta * wn * x0) / wd * np.sin(wd * t))


def simulate_cs(path, **kwargs):
    kwargs.setdefault("stop_time", 5.0)
    kwargs.setdefault("output_interval", 1e-3)
    kwargs.setdefault("output", OUTPUTS)
    return fmpy.simulate_fmu(path, start_values={"n_substeps": 10, **kwargs.pop("start_values", {})},
                             **kwargs)


# ---------------------------------------------------------------- physics

def test_cs_matches_closed_form(msd):
    r = simulate_cs(msd)
    assert len(r) == 5001 and r["time"][-1] == pytest.approx(5.0)
    assert np.max(np.abs(r["x"] - closed_form(r["time"]))) < 1e-8


def test_cs_energy_balance(msd):
    r = simulate_cs(msd)
    e0 = 0.5 * K * X0**2
    assert r["E_stored"][0] == pytest.approx(e0, rel=1e-15)
    assert r["E_dissipated"][-1] > 0.5 * e0  # most of the energy is gone after 5 s
    balance = r["E_stored"] + r["E_dissipated"] - r["E_port"]
    assert np.max(np.abs(balance - e0)) / e0 < 1e-9


def test_cs_port_energy_with_constant_force(msd):
    force = 5.0
    signal = np.array([(0.0, force), (5.0, force)], dtype=[("time", np.float64), ("F", np.float64)])
    r = simulate_cs(msd, input=signal, output_interval=2e-4)
    assert np.all(r["E_port"] == pytest.approx(force * (r["x"] - X0), abs=1e-12))
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (r["v"][1:] + r["v"][:-1]) * np.diff(r["time"]))])
    scale = np.max(np.abs(r["E_port"]))
    assert np.max(np.abs(r["E_port"] - force * trapezoid)) / scale < 1e-6
    balance = r["E_stored"] + r["E_dissipated"] - r["E_port"]
    assert np.max(np.abs(balance - 0.5 * K * X0**2)) < 1e-9
    # direct feedthrough: a reacts to F within the same communication point
    assert r["a"][0] == pytest.approx((force - K * X0) / M)


def test_model_exchange_matches_closed_form(msd):
    r = fmpy.simulate_fmu(msd, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-11,
                          stop_time=5.0, output_interval=1e-3, output=["x", "v"])
    assert np.max(np.abs(r["x"] - closed_form(r["time"]))) < 1e-5


@pytest.mark.slow
def test_model_exchange_euler(msd):
    # fmpy's Euler solver steps once per output interval
    r = fmpy.simulate_fmu(msd, fmi_type="ModelExchange", solver="Euler", step_size=1e-6,
                          stop_time=0.05, output_interval=1e-6, output=["x", "n_steps"])
    assert np.max(np.abs(r["x"] - closed_form(r["time"]))) < 1e-5
    assert r["n_steps"][-1] > 0  # after_substep runs from fmi2CompletedIntegratorStep


def test_fmi3_is_bit_identical_to_fmi2(msd, msd3):
    r2 = simulate_cs(msd)
    r3 = simulate_cs(msd3)
    for name in OUTPUTS:
        assert np.array_equal(r2[name], r3[name]), name


@pytest.mark.parametrize("which", ["msd", "msd3"])
def test_integer_and_boolean_outputs(which, request):
    r = simulate_cs(request.getfixturevalue(which), stop_time=1.0)
    assert np.array_equal(r["n_steps"], np.arange(len(r)))
    assert np.array_equal(r["moving"], np.abs(r["v"]) > 1e-3)
    assert not r["moving"][0] and r["moving"].any()


@pytest.mark.parametrize("which", ["msd", "msd3"])
def test_clamp_to_rest(which, request):
    r = simulate_cs(request.getfixturevalue(which), stop_time=1.0, start_values={"clamp_to_rest": True})
    assert np.all(r["x"] == X0) and np.all(r["v"] == 0.0)
    assert np.all(r["E_port"] == 0.0) and np.all(r["E_dissipated"] == 0.0)
    assert not r["moving"].any()


def test_n_substeps_changes_the_integration(msd):
    coarse = simulate_cs(msd, stop_time=1.0, output_interval=1e-2, start_values={"n_substeps": 1})
    fine = simulate_cs(msd, stop_time=1.0, output_interval=1e-2, start_values={"n_substeps": 20})
    exact = closed_form(fine["time"])
    assert np.max(np.abs(fine["x"] - exact)) < 1e-4 * np.max(np.abs(coarse["x"] - exact))


# ------------------------------------------------------ model description

@pytest.mark.parametrize("which", ["msd", "msd3"])
def test_feedthrough_in_model_structure(which, request):
    md = read_model_description(request.getfixturevalue(which))
    outputs = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert "F" in outputs["a"]
    for name in ["x", "v", "E_stored", "E_dissipated", "E_port", "moving", "n_steps"]:
        assert "F" not in outputs[name], name
    derivatives = {u.variable.name: {d.name for d in u.dependencies} for u in md.derivatives}
    assert derivatives["der(v)"] == {"F", "x", "v"}
    assert derivatives["der(x)"] == {"v"}


@pytest.mark.parametrize("which", ["msd", "msd3"])
def test_value_references_and_units_agree(which, request, msd):
    md = read_model_description(request.getfixturevalue(which))
    md2 = read_model_description(msd)
    ref = {v.name: (v.valueReference, v.causality, v.unit) for v in md2.modelVariables}
    assert {v.name: (v.valueReference, v.causality, v.unit) for v in md.modelVariables} == ref
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["k"] == "N/m" and units["E_port"] == "J" and units["a"] == "m/s2"


# ------------------------------------------------ FMI calls and messages

def instantiate2(path, messages, kind=FMU2Slave):
    md = read_model_description(path)
    unzipdir = fmpy.extract(path)
    fmu = kind(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="msd", instanceName="m1")

    def logger(env, name, status, category, message):
        messages.append(message.decode())

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    fmu.instantiate(callbacks=callbacks)
    fmu._keep = (callbacks, unzipdir)
    return md, fmu


def instantiate3(path, messages):
    md = read_model_description(path)
    unzipdir = fmpy.extract(path)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="msd3", instanceName="m1")
    fmu.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    fmu._keep = unzipdir
    return md, fmu


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(fmu._keep[1] if isinstance(fmu._keep, tuple) else fmu._keep, ignore_errors=True)


def test_start_values_match_model_description(msd, msd3):
    for path, make in [(msd, instantiate2), (msd3, instantiate3)]:
        md, fmu = make(path, [])
        for v in md.modelVariables:
            if v.start is None:
                continue
            if v.type in ("Real", "Float64"):
                got = fmu.getReal([v.valueReference])[0] if md.fmiVersion == "2.0" else \
                    fmu.getFloat64([v.valueReference])[0]
                assert got == float(v.start), v.name
            elif v.type in ("Integer", "Int32"):
                got = fmu.getInteger([v.valueReference])[0] if md.fmiVersion == "2.0" else \
                    fmu.getInt32([v.valueReference])[0]
                assert got == int(v.start), v.name
            else:
                assert bool(fmu.getBoolean([v.valueReference])[0]) == (v.start in ("true", True)), v.name
        fmu.freeInstance()


def test_fmi2_bad_value_reference_is_named(msd):
    messages = []
    _, fmu = instantiate2(msd, messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.getReal([7, 42])
    assert "42" in messages[-1] and "Real" in messages[-1]
    with pytest.raises(FMICallException):
        fmu.setInteger([7], [1])
    assert "7 is not the value reference of a Integer" in messages[-1]
    with pytest.raises(FMICallException):
        fmu.setReal([0], [1.0])
    assert "time" in messages[-1]
    close(fmu)


def test_fmi3_bad_value_reference_is_named(msd3):
    messages = []
    _, fmu = instantiate3(msd3, messages)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.getFloat64([999])
    assert "999" in messages[-1]
    with pytest.raises(FMICallException):
        fmu.getFloat32([1])
    assert "Float32" in messages[-1]
    close(fmu)


def test_nan_is_reported_with_the_time(msd):
    messages = []
    _, fmu = instantiate2(msd, messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    fmu.setReal([2], [float("nan")])  # k is tunable
    with pytest.raises(FMICallException):
        fmu.doStep(0.01, 0.01)
    assert "nan" in messages[-1] and "t = 0.01" in messages[-1]
    close(fmu)


def test_invalid_parameters_are_rejected(msd):
    messages = []
    _, fmu = instantiate2(msd, messages)
    fmu.setInteger([100], [0])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert "n_substeps" in messages[-1]
    fmu.reset()
    fmu.setReal([1], [0.0])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert any("mass m" in m for m in messages)
    fmu.freeInstance()


def run_steps(fmu, getter, t0, n, h=1e-3):
    values = []
    for j in range(n):
        fmu.doStep(t0 + j * h, h)
        values.append(getter([7, 8, 12]))
    return np.array(values)


@pytest.mark.parametrize("which", ["msd", "msd3"])
def test_fmu_state_save_restore_and_serialize(which, request):
    path = request.getfixturevalue(which)
    if which == "msd":
        _, fmu = instantiate2(path, [])
        fmu.setupExperiment(startTime=0.0)
        get = fmu.getReal
        get_state, set_state, free_state = fmu.getFMUstate, fmu.setFMUstate, fmu.freeFMUstate
        serialize, deserialize = fmu.serializeFMUstate, fmu.deSerializeFMUstate
        fmu.enterInitializationMode()
    else:
        _, fmu = instantiate3(path, [])
        get = fmu.getFloat64
        get_state, set_state, free_state = fmu.getFMUState, fmu.setFMUState, fmu.freeFMUState
        serialize, deserialize = fmu.serializeFMUState, fmu.deserializeFMUState
        fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    run_steps(fmu, get, 0.0, 100)
    state = get_state()
    blob = serialize(state)
    first = run_steps(fmu, get, 0.1, 50)
    set_state(state)
    assert np.array_equal(run_steps(fmu, get, 0.1, 50), first)
    restored = deserialize(blob)
    set_state(restored)
    assert np.array_equal(run_steps(fmu, get, 0.1, 50), first)
    free_state(state)
    free_state(restored)
    close(fmu)


def test_unsupported_functions_fail_cleanly(msd):
    messages = []
    _, fmu = instantiate2(msd, messages)
    lib = ctypes.CDLL(str(Path(fmu.unzipDirectory) / "binaries" / "linux64" / "msd.so"))
    lib.fmi2CancelStep.argtypes = [ctypes.c_void_p]
    assert lib.fmi2CancelStep(fmu.component) == 3  # fmi2Error
    assert "fmi2CancelStep is not supported" in messages[-1]
    fmu.freeInstance()
