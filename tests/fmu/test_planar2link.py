"""The planar2link FMU (2-link planar arm, FMI 2.0 CS + ME) and its robot parts.

Every physical check compares the FMU against an independent computation in
numpy from the same formulas (PAPER_NOTES item 2):

    M(q) qdd + C(q, qd) qd + tau_f(qd) = tau + J(q)^T F
    M = [[a + 2 b c2, d + b c2], [d + b c2, d]],  h = -b s2,
    C = [[h qd2, h (qd1 + qd2)], [-h qd1, 0]],
    tau_f,i = viscous_i qd_i + coulomb_i tanh(qd_i / v_eps).
"""

from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from ruamel.yaml import YAML

import cosim
from cosim.fmu.build import resolve_fmu

from ..conftest import ROOT

MASTER = {"a": 0.0889, "b": 0.0072, "d": 0.0113, "l1": 0.14, "l2": 0.14}
SLAVE = {"a": 3.74, "b": 0.2095, "d": 0.286, "l1": 0.38, "l2": 0.36}
ROBOTS = {"master": MASTER, "slave": SLAVE}
PARTS = ROOT / "diagrams" / "robots"
STATES = ["q_1", "q_2", "qd_1", "qd_2"]
OUTPUTS = STATES + ["p_x", "p_y", "v_x", "v_y", "E_kinetic", "E_dissipated", "E_actuator",
                    "E_tip", "der(qd_1)", "der(qd_2)"]
FRICTION = {"viscous_1": 0.002, "viscous_2": 0.001, "coulomb_1": 0.004, "coulomb_2": 0.002}


@pytest.fixture(scope="module")
def fmu() -> str:
    """The built FMU (in the session cache of conftest)."""
    return str(resolve_fmu(ROOT / "fmus" / "planar2link"))


def simulate(fmu, params, stop=1.0, h=1e-3, signals=None, **start):
    return fmpy.simulate_fmu(fmu, stop_time=stop, output_interval=h, output=OUTPUTS,
                             input=signals, start_values={**params, **start})


def signal(t, **columns):
    """An fmpy input array on the grid ``t`` (inputs not given are 0)."""
    names = ["tau_1", "tau_2", "F_x", "F_y"]
    assert set(columns) <= set(names)
    data = np.zeros(len(t), dtype=[("time", np.float64)] + [(k, np.float64) for k in names])
    data["time"] = t
    for k, v in columns.items():
        data[k] = v
    return data


# --------------------------------------------------- the model, in numpy

def mass(q2, p):
    c2 = np.cos(q2)
    m = np.empty(np.shape(q2) + (2, 2))
    m[..., 0, 0] = p["a"] + 2 * p["b"] * c2
    m[..., 0, 1] = m[..., 1, 0] = p["d"] + p["b"] * c2
    m[..., 1, 1] = p["d"]
    return m


def coriolis(q2, qd1, qd2, p):
    h = -p["b"] * np.sin(q2)
    c = np.empty(np.shape(q2) + (2, 2))
    c[..., 0, 0] = h * qd2
    c[..., 0, 1] = h * (qd1 + qd2)
    c[..., 1, 0] = -h * qd1
    c[..., 1, 1] = 0.0
    return c


def jacobian(q1, q2, p):
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    j = np.empty(np.shape(q1) + (2, 2))
    j[..., 0, 0] = -p["l1"] * s1 - p["l2"] * s12
    j[..., 0, 1] = -p["l2"] * s12
    j[..., 1, 0] = p["l1"] * c1 + p["l2"] * c12
    j[..., 1, 1] = p["l2"] * c12
    return j


def tip(q1, q2, p):
    return np.stack([p["l1"] * np.cos(q1) + p["l2"] * np.cos(q1 + q2),
                     p["l1"] * np.sin(q1) + p["l2"] * np.sin(q1 + q2)], axis=-1)


def friction(qd, f):
    eps = f.get("v_eps", 1e-3)
    return (np.array([f.get("viscous_1", 0.0), f.get("viscous_2", 0.0)]) * qd
            + np.array([f.get("coulomb_1", 0.0), f.get("coulomb_2", 0.0)]) * np.tanh(qd / eps))


def rate(x, h):
    """d/dt of samples ``x`` on a uniform grid: fourth-order central differences."""
    return (x[:-4] - 8 * x[1:-3] + 8 * x[3:-1] - x[4:]) / (12 * h)


def columns(r, *names):
    return np.stack([r[n] for n in names], axis=-1)


def kinetic(r, p):
    qd = columns(r, "qd_1", "qd_2")
    return 0.5 * np.einsum("ti,tij,tj->t", qd, mass(r["q_2"], p), qd)


def balance_error(r):
    """max |E_kinetic + E_dissipated - E_actuator - E_tip - E_kinetic(0)| / E_kinetic(0)."""
    total = r["E_kinetic"] + r["E_dissipated"] - r["E_actuator"] - r["E_tip"]
    return np.max(np.abs(total - r["E_kinetic"][0])) / r["E_kinetic"][0]


# ------------------------------------------------------- the FMU itself

def test_validates_and_simulates_with_fmpy(fmu):
    assert validate_fmu(fmu) == []
    r = fmpy.simulate_fmu(fmu)  # the default experiment: the master robot at rest
    assert r["time"][-1] == pytest.approx(5.0)
    assert np.all(r["q_1"] == 0.3) and np.all(r["q_2"] == 1.2) and np.all(r["E_kinetic"] == 0.0)
    md = read_model_description(fmu)
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "planar2link"


def test_start_values_match_the_model_description(fmu, tmp_path):
    md = read_model_description(fmu)
    inst = fmpy.instantiate_fmu(fmpy.extract(fmu, unzipdir=tmp_path), md)
    try:
        for v in md.modelVariables:
            if v.start is None:
                continue
            get = inst.getReal if v.type == "Real" else inst.getInteger
            assert get([v.valueReference])[0] == float(v.start), v.name
    finally:
        inst.freeInstance()
    starts = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert {k: starts[k] for k in MASTER} == MASTER  # the defaults are the master robot
    assert starts["v_eps"] == 1e-3 and starts["n_substeps"] == 10


def test_no_output_depends_directly_on_an_input(fmu):
    md = read_model_description(fmu)
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert inputs == {"tau_1", "tau_2", "F_x", "F_y"}
    outputs = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert set(outputs) == {"q_1", "q_2", "qd_1", "qd_2", "p_x", "p_y", "v_x", "v_y",
                            "E_kinetic", "E_dissipated", "E_actuator", "E_tip"}
    for name, deps in outputs.items():
        assert not deps & inputs, name
    assert outputs["E_kinetic"] == {"q_2", "qd_1", "qd_2"}
    derivatives = {u.variable.name: {d.name for d in u.dependencies} for u in md.derivatives}
    assert derivatives["der(qd_1)"] == inputs | set(STATES)
    assert derivatives["der(E_tip)"] == {"F_x", "F_y"} | set(STATES)
    assert [v.name for v in md.modelVariables if v.derivative is not None] == \
        ["der(q_1)", "der(q_2)", "der(qd_1)", "der(qd_2)", "der(E_dissipated)",
         "der(E_actuator)", "der(E_tip)"]


def test_parts_carry_the_paper_parameters():
    for name, params in ROBOTS.items():
        part = YAML(typ="safe").load(PARTS / f"lee_li_{name}.yaml")
        # One RK4 substep per step: the coupling error is the held inputs', not RK4's.
        assert part["parameters"] == {"n_substeps": 1, **params}
        assert part["energy"] == {"stored": "E_kinetic", "dissipated": "E_dissipated"}
        assert part["vectors"]["tau"] == ["tau_1", "tau_2"]
        assert part["vectors"]["v"] == ["v_x", "v_y"]
        assert part["ports"]["actuator"] == {"kind": "AngularMechanicalPort", "effort": "tau",
                                             "flow": "qd", "energy": "E_actuator"}
        assert part["ports"]["tip"]["flow"] == "v"


def test_model_exchange_matches_co_simulation(fmu):
    start = {**MASTER, "qd0_1": 1.5, "qd0_2": -2.0}
    cs = simulate(fmu, start)
    me = fmpy.simulate_fmu(fmu, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                           stop_time=1.0, output_interval=1e-3, output=STATES, start_values=start)
    for name in STATES:
        assert np.max(np.abs(me[name] - cs[name])) < 1e-6, name


# ------------------------------------------------------------- physics

@pytest.fixture(scope="module")
def free_runs(fmu):
    """Free arms (no input, no friction), 10 s, step 1e-3, 10 substeps."""
    return {name: simulate(fmu, p, stop=10.0, h=1e-3, qd0_1=1.5, qd0_2=-2.0, n_substeps=10)
            for name, p in ROBOTS.items()}


@pytest.mark.parametrize("robot", ["master", "slave"])
def test_free_arm_keeps_its_kinetic_energy(free_runs, robot):
    r, p = free_runs[robot], ROBOTS[robot]
    e = r["E_kinetic"]
    q0, qd0 = np.array([0.3, 1.2]), np.array([1.5, -2.0])
    assert e[0] == pytest.approx(0.5 * qd0 @ mass(q0[1], p) @ qd0, rel=1e-15)
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-9
    assert np.max(np.abs(kinetic(r, p) - e)) < 1e-14 * e[0]
    # q1 is cyclic (M does not depend on it): its momentum (M qd)_1 is conserved too.
    momentum = np.einsum("tj,tj->t", mass(r["q_2"], p)[:, 0, :], columns(r, "qd_1", "qd_2"))
    assert np.max(np.abs(momentum - momentum[0])) < 1e-9 * np.abs(momentum[0])
    assert np.ptp(r["q_2"]) > 1.0  # the elbow really moves: M(q) changes along the path
    assert np.all(r["E_dissipated"] == 0) and np.all(r["E_actuator"] == 0) \
        and np.all(r["E_tip"] == 0)


@pytest.mark.parametrize("robot", ["master", "slave"])
def test_mdot_minus_2c_is_skew_symmetric_along_the_trajectory(free_runs, robot):
    r, p = free_runs[robot], ROBOTS[robot]
    h = r["time"][1] - r["time"][0]
    m = mass(r["q_2"], p)
    mdot = rate(m, h)  # finite differences of M(q(t)), error O(h^4)
    c = coriolis(r["q_2"], r["qd_1"], r["qd_2"], p)[2:-2]
    n = mdot - 2 * c
    size = np.max(np.abs(n))
    assert size > 0.1 * p["b"]  # far from trivially zero
    assert np.max(np.abs(n + np.swapaxes(n, 1, 2))) < 1e-9 * size  # measured 1.5e-11 .. 3.5e-11
    # the check has teeth: without the Coriolis matrix, Mdot alone is symmetric, not skew
    assert np.max(np.abs(mdot + np.swapaxes(mdot, 1, 2))) > 0.5 * size


@pytest.mark.parametrize("robot", ["master", "slave"])
def test_acceleration_matches_numpy_solve_of_the_dynamics(fmu, robot):
    p = ROBOTS[robot]
    scale = p["a"] / MASTER["a"]  # similar accelerations for both arms
    tau, force = np.array([0.02, -0.01]) * scale, np.array([0.3, -0.2]) * scale
    f = {k: v * scale for k, v in FRICTION.items()} | {"v_eps": 0.05}
    h, stop = 1e-4, 1.0
    t = np.array([0.0, stop])
    r = simulate(fmu, {**p, **f}, stop=stop, h=h, n_substeps=1, qd0_1=0.8, qd0_2=-1.1,
                 signals=signal(t, tau_1=tau[0], tau_2=tau[1], F_x=force[0], F_y=force[1]))
    q, qd = columns(r, "q_1", "q_2"), columns(r, "qd_1", "qd_2")
    rhs = (tau + np.einsum("tji,j->ti", jacobian(q[:, 0], q[:, 1], p), force)
           - np.einsum("tij,tj->ti", coriolis(q[:, 1], qd[:, 0], qd[:, 1], p), qd)
           - friction(qd, f))
    qdd = np.linalg.solve(mass(q[:, 1], p), rhs[..., None])[..., 0]
    size = np.max(np.abs(qdd))
    # the FMU's own der(qd) against numpy: same formulas, rounding only
    assert np.max(np.abs(columns(r, "der(qd_1)", "der(qd_2)") - qdd)) < 1e-12 * size
    # finite differences of the integrated qd against numpy (error O(h^4); measured
    # 1.3e-12 master, 1.5e-9 slave where a joint reverses inside the Coulomb smoothing)
    assert np.max(np.abs(rate(qd, h) - qdd[2:-2])) < 1e-8 * size
    assert np.ptp(qd[:, 0]) > 0.1 and np.ptp(qd[:, 1]) > 0.1


@pytest.fixture(scope="module")
def sine_run(fmu):
    """Master with viscous and Coulomb friction, driven by sinusoidal torques (fmpy input)."""
    h, stop = 1e-4, 3.0
    t = np.arange(round(stop / h) + 1) * h
    tau = np.stack([0.03 * np.sin(2 * np.pi * 0.7 * t), 0.015 * np.cos(2 * np.pi * 1.3 * t)], -1)
    r = simulate(fmu, {**MASTER, **FRICTION}, stop=stop, h=h, n_substeps=2, qd0_1=0.5, qd0_2=-0.3,
                 signals=signal(t, tau_1=tau[:, 0], tau_2=tau[:, 1]))
    assert np.array_equal(r["time"], t)
    return r, tau


def test_actuator_energy_is_the_integral_of_tau_dot_qd(sine_run):
    r, tau = sine_run
    t, qd = r["time"], columns(r, "qd_1", "qd_2")
    # fmpy sets the inputs at each communication point and the FMU holds them over the
    # step, so the energy in is sum_k tau(t_k) . (trapezoid of qd over [t_k, t_k+1]).
    held = np.einsum("ti,ti->t", tau[:-1], 0.5 * (qd[1:] + qd[:-1]) * np.diff(t)[:, None])
    trapezoid = np.concatenate([[0.0], np.cumsum(held)])
    scale = np.max(np.abs(r["E_actuator"]))
    assert scale > 1e-3
    assert np.max(np.abs(r["E_actuator"] - trapezoid)) < 1e-6 * scale
    # a plain trapezoid of the sampled tau(t) . qd(t) misses the hold by O(h)
    power = np.einsum("ti,ti->t", tau, qd)
    plain = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    assert np.max(np.abs(r["E_actuator"] - plain)) < 1e-3 * scale


def test_energy_balance_with_friction_and_sinusoidal_torque(sine_run):
    r, _ = sine_run
    assert r["E_dissipated"][-1] > 0.1 * r["E_kinetic"][0]  # friction really takes energy
    assert balance_error(r) < 1e-9


def test_friction_only_dissipates(sine_run, fmu):
    r, _ = sine_run
    assert np.all(np.diff(r["E_dissipated"]) >= 0.0)
    # a free arm with friction coasts down; what it loses is what friction took
    free = simulate(fmu, {**MASTER, **FRICTION, "v_eps": 1e-3}, stop=3.0, qd0_1=1.5, qd0_2=-2.0)
    e, lost = free["E_kinetic"], free["E_dissipated"]
    assert np.all(np.diff(lost) >= 0.0)
    assert e[-1] < 0.75 * e[0]
    assert np.max(np.abs(e + lost - e[0])) < 1e-9 * e[0]


@pytest.mark.parametrize("robot", ["master", "slave"])
def test_tip_force_energy(fmu, robot):
    p = ROBOTS[robot]
    force = np.array([0.5, 0.0]) * p["a"] / MASTER["a"]
    h, stop = 1e-4, 2.0
    r = simulate(fmu, {**p, **FRICTION}, stop=stop, h=h, n_substeps=2, qd0_1=0.5, qd0_2=-0.3,
                 signals=signal(np.array([0.0, stop]), F_x=force[0], F_y=force[1]))
    e_tip = r["E_tip"]
    scale = np.max(np.abs(e_tip))
    assert scale > 0.1 * r["E_kinetic"][0]
    # a constant force does work F . (p(t) - p(0))
    p_tip = columns(r, "p_x", "p_y")
    assert np.max(np.abs(e_tip - (p_tip - p_tip[0]) @ force)) < 1e-12 * scale
    v = columns(r, "v_x", "v_y") @ force
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(r["time"]))])
    assert np.max(np.abs(e_tip - trapezoid)) < 1e-6 * scale
    assert np.all(r["E_actuator"] == 0.0)
    assert balance_error(r) < 1e-9


def test_tip_kinematics(sine_run):
    r, _ = sine_run
    q1, q2 = r["q_1"], r["q_2"]
    assert np.max(np.abs(columns(r, "p_x", "p_y") - tip(q1, q2, MASTER))) < 1e-12
    v = np.einsum("tij,tj->ti", jacobian(q1, q2, MASTER), columns(r, "qd_1", "qd_2"))
    assert np.max(np.abs(columns(r, "v_x", "v_y") - v)) < 1e-12
    # J = dp/dq: the tip velocity is the time derivative of the tip position
    h = r["time"][1] - r["time"][0]
    assert np.max(np.abs(rate(columns(r, "p_x", "p_y"), h) - v[2:-2])) < 1e-6 * np.max(np.abs(v))


# ------------------------------------------------ parameters that are wrong

@pytest.mark.parametrize("bad, says", [
    ({"b": 0.03}, "not positive definite"),          # a d - d^2 - b^2 < 0
    ({"b": -0.03}, "not positive definite"),
    ({"d": 0.0}, "need a > 0, d > 0"),
    ({"a": 0.01}, "a d - d^2 - b^2 = "),
    ({"l2": 0.0}, "link lengths"),
    ({"viscous_1": -0.1}, "viscous_1 (vr 6) must be finite and >= 0"),
    ({"coulomb_2": -0.1}, "coulomb_2 (vr 9)"),
    ({"v_eps": 0.0}, "v_eps (vr 10) must be finite and > 0"),
])
def test_bad_parameters_fail_at_initialization_and_the_log_says_why(fmu, bad, says):
    messages = []

    def logger(env, name, status, category, message):
        messages.append(message.decode())

    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(fmu, stop_time=0.1, start_values={**MASTER, **bad}, logger=logger)
    assert any(says in m and m.startswith("planar2link:") for m in messages), messages
    assert any("initialization of planar2link failed" in m for m in messages), messages


def test_the_log_gives_the_numbers(fmu):
    messages = []
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(fmu, start_values={**MASTER, "b": 0.03},
                          logger=lambda env, name, status, cat, msg: messages.append(msg.decode()))
    assert "got a = 0.0889, b = 0.03, d = 0.0113 kg.m2" in messages[0]
    assert f"a d - d^2 - b^2 = {0.0889 * 0.0113 - 0.0113**2 - 0.03**2:g}" in messages[0]


# --------------------------------------------------- diagrams with the parts

def test_master_and_slave_in_one_diagram_keep_their_own_energy(fmu):
    r = cosim.loads(f"""
time: {{start: 0.0, stop: 5.0, step: 0.001}}
blocks:
  master:
    use: {PARTS / "lee_li_master.yaml"}
    parameters: {{qd0_1: 1.5, qd0_2: -2.0}}
  slave:
    use: {PARTS / "lee_li_slave.yaml"}
    parameters: {{q0_1: -0.4, q0_2: 0.9, qd0_1: -0.5, qd0_2: 1.0}}
""").run()
    assert r.ok
    starts = {"master": ([0.3, 1.2], [1.5, -2.0]), "slave": ([-0.4, 0.9], [-0.5, 1.0])}
    for name, p in ROBOTS.items():
        q0, qd0 = map(np.array, starts[name])
        e = r[f"{name}.E_kinetic"]
        assert e[0] == pytest.approx(0.5 * qd0 @ mass(q0[1], p) @ qd0, rel=1e-15)
        assert np.max(np.abs(e - e[0])) < 1e-9 * e[0]
        # two instances of one FMU do not share state: each equals its own solo run
        solo = simulate(fmu, p, stop=5.0, q0_1=q0[0], q0_2=q0[1], qd0_1=qd0[0], qd0_2=qd0[1],
                        n_substeps=1)
        for var, column in (("q_1", "q[0]"), ("q_2", "q[1]"), ("qd_1", "qd[0]"),
                            ("qd_2", "qd[1]"), ("E_kinetic", "E_kinetic")):
            np.testing.assert_array_equal(r[f"{name}.{column}"], solo[var])
        assert r.port_energy[f"{name}.actuator"] == 0.0 and r.port_energy[f"{name}.tip"] == 0.0
    assert r["master.E_kinetic"][0] != r["slave.E_kinetic"][0]


@pytest.mark.slow
def test_a_sine_block_drives_the_master_through_a_connection():
    r = cosim.loads(f"""
time: {{start: 0.0, stop: 3.0, step: 0.0002}}
blocks:
  arm:
    use: {PARTS / "lee_li_master.yaml"}
    parameters: {{qd0_1: 0.5, viscous_1: 0.002, coulomb_2: 0.002, n_substeps: 2}}
  drive: {{type: Sine, parameters: {{amplitude: 0.03, frequency: 0.7}}}}
connections:
  - {{from: drive.y, to: "arm.tau[0]"}}
""").run()
    assert r.ok
    exact = r["arm.E_actuator"]
    assert np.max(np.abs(exact)) > 1e-3
    # the meter's held-input trapezoid is the integral of tau . qd the FMU really saw
    assert abs(r.port_energy["arm.actuator"] - exact[-1]) < 1e-6 * np.max(np.abs(exact))
    assert balance_error({k: r[f"arm.{k}"] for k in
                          ("E_kinetic", "E_dissipated", "E_actuator", "E_tip")}) < 1e-9
