"""The Lee & Li controller (LeeLiController) in closed loop with the paper's arms.

Diagram-level checks of Sections IV-V: guidance by PVFC (Proposition 4),
exponential coordination and static contact (Theorem 1 item 2, Section VI),
the target dynamics with inertia scaling eta (12), (50), controller passivity in
sampled data with the flywheel ledgers (Theorem 1 item 1) under accurate and
wrong models, delayed and biased force sensing -- and its failure with the
literal explicit-Euler flywheels and without the passive implementation --,
the 500 Hz sampling, and every ablation switch.

The controller's supply S(t) is the sum of its recorded supply rate s_c over the
base steps; kappa_c(t) is its recorded storage, which at a controller sample
shows the storage *before* that sample's action is paid for.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

import cosim
from cosim.errors import EventTimingWarning
from cosim.teleop import flywheel
from cosim.teleop import kinematics
from cosim.teleop.controller import N_TANK, LeeLiController, control_law

#: Elements of the controller's outputs, in order.
N_OUTPUTS = sum(s.size for s in LeeLiController("c", {}, 0.002).output_signals)
from cosim.teleop.pvfc import normalised_field

from ..conftest import ROOT

CONTACT = ROOT / "diagrams" / "teleop" / "lee_li_contact.yaml"
ROBOTS = ROOT / "diagrams" / "robots"
RHO = 15.0
MASTER = (0.0889, 0.0072, 0.0113)          # a, b, d [kg m^2]
SLAVE = (3.74, 0.2095, 0.286)
MASTER_LINKS = (0.14, 0.14)                # [m]
SLAVE_LINKS = (0.38, 0.36)
H = 0.0005                                 # base step [s]
RATIO = 4                                  # controller at 500 Hz, plants at 2 kHz
Q0 = (0.3, 1.2)                            # the paper's start pose [rad]


# ------------------------------------------------------------------------ helpers


def write_diagram(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc, indent=1))   # JSON is YAML
    return path


def free_diagram(path: Path, controller: dict, master_q0=Q0, slave_q0=Q0, qd0=(0.0, 0.0),
                 stop=3.0, events=(), human_csv: Path | None = None) -> Path:
    """Master and slave with free tips (no human, no environment), bonded to the
    controller; optionally a constant force played on the master's tip."""
    def robot(part, q0):
        return {"use": str(ROBOTS / part),
                "parameters": {"q0_1": q0[0], "q0_2": q0[1], "qd0_1": qd0[0], "qd0_2": qd0[1]}}
    doc = {
        "description": "Lee & Li controller, free tips",
        "time": {"start": 0.0, "stop": stop, "step": H},
        "blocks": {
            "master": robot("lee_li_master.yaml", master_q0),
            "slave": robot("lee_li_slave.yaml", slave_q0),
            "controller": {"type": "LeeLiController", "step": H * RATIO,
                           "parameters": controller},
        },
        "bonds": [{"between": ["controller.master", "master.actuator"]},
                  {"between": ["controller.slave", "slave.actuator"]}],
        "connections": [{"from": "master.q", "to": "controller.q_master"},
                        {"from": "slave.q", "to": "controller.q_slave"}],
        "events": list(events),
    }
    if human_csv is not None:
        doc["blocks"]["human"] = {"type": "RecordedForce", "parameters": {"file": str(human_csv)}}
        doc["bonds"].append({"between": ["human.hand", "master.tip"]})
        # measured exactly: the force sensor is ideal here
        doc["connections"].append({"from": "human.F", "to": "controller.f_master",
                                   "check_units": False})
    return write_diagram(path, doc)


def contact_copy(path: Path, bias: float | None = None, limit: float = 0.0) -> Path:
    """lee_li_contact.yaml written elsewhere (absolute part paths), with a Measurement
    (bias, saturation) between the delayed slave force and the controller."""
    doc = YAML(typ="safe").load(CONTACT.read_text())
    for block in doc["blocks"].values():
        if "use" in block:
            block["use"] = str((CONTACT.parent / block["use"]).resolve())
    if bias is not None:
        doc["blocks"]["f2_sensor"] = {"type": "Measurement",
                                      "parameters": {"channels": 2, "bias": bias,
                                                     "limit": limit}}
        doc["connections"] = [c for c in doc["connections"] if c["to"] != "controller.f_slave"]
        doc["connections"] += [{"from": "sensing_delay.y[2:4]", "to": "f2_sensor.u"},
                               {"from": "f2_sensor.y", "to": "controller.f_slave",
                                "check_units": False}]
    return write_diagram(path, doc)


def vec(result, name):
    return np.column_stack([result[f"{name}[0]"], result[f"{name}[1]"]])


def supplies(result):
    """(s_c, S_through, S_before): the supply rate, and the controller's energy
    delivered through the end of each base step / before it [J]."""
    s = np.asarray(result["controller.s_c"])
    through = np.cumsum(s) * H
    return s, through, through - s * H


def locked_inertia(q1, q2, master=MASTER, slave=SLAVE):
    return RHO * kinematics.inertia(q1, *master) + kinematics.inertia(q2, *slave)


def paper_field(q1, q2, E_V):
    """The controller's default field (rate 1 rad/s, distal joint to -pi/2, gain 2/s)."""
    return normalised_field(q1, q2, 0.5, locked_inertia, 1.0, -math.pi / 2, 2.0, E_V)


def cosines(result, E_V):
    q1, q2, vL = vec(result, "master.q"), vec(result, "slave.q"), vec(result, "controller.v_L")
    V = np.array([paper_field(a, b, E_V) for a, b in zip(q1, q2)])
    return np.einsum("ij,ij->i", V, vL) / np.linalg.norm(V, axis=1) / np.linalg.norm(vL, axis=1)


def at(result, t):
    return int(np.searchsorted(result.times, t - 1e-9))


# ------------------------------------------------- one sample: the ledger, exactly


def test_one_sample_of_the_ledger_pays_for_its_supply():
    """For random measured states, forces, flywheel levels, and a wrong model, the
    storage a sample leaves is at most the storage before it minus the energy the
    sample's torques supply at the sampled velocities, and every tank stays >= 0."""
    rng = np.random.default_rng(20)
    blocks = [LeeLiController("c", {"flywheel": "ledger"}, 0.002),
              LeeLiController("c", {"flywheel": "ledger",
                                    "master_model": (0.0889 * 1.2, 0.0072 * 1.2, 0.0113 * 1.2,
                                                     0.14, 0.14),
                                    "slave_model": (3.74 * 0.8, 0.2095 * 0.8, 0.286 * 0.8,
                                                    0.38, 0.36),
                                    "slave_region_stiffness": 2000.0,
                                    "slave_region": (0.39, 0.47, 0.03, 0.03),
                                    "pvfc_on": 1, "sigma": 3.0}, 0.002)]
    worst, funded = 0.0, 0
    for block in blocks:
        p = block.parameter_vector()
        for _ in range(3000):
            q1 = np.array(Q0) + rng.normal(0.0, 0.3, 2)
            q2 = q1 + rng.normal(0.0, 0.03, 2)
            u = np.concatenate([q1, rng.normal(0.0, 1.0, 2), q2, rng.normal(0.0, 1.0, 2),
                                rng.normal(0.0, 5.0, 2), rng.normal(0.0, 50.0, 2)])
            tanks = np.zeros(N_TANK)
            tanks[:3] = rng.exponential(0.05, 3) * rng.integers(0, 2, 3)  # often empty
            tanks[3:5] = np.sqrt(2.0 * tanks[:2])
            tanks[5:] = 1.0                         # started: E_P is not re-initialised
            y, new = np.zeros(N_OUTPUTS), np.zeros(N_TANK)
            control_law(u, tanks, p, 0.002, y, new)
            supplied = y[9] * 0.002
            assert np.all(new[:3] >= -1e-15)        # empty up to rounding
            assert y[7] == pytest.approx(tanks[:3].sum(), abs=1e-15)
            gap = new[:3].sum() - tanks[:3].sum() + supplied
            worst = max(worst, gap / max(abs(supplied), 1e-6))
            funded += supplied > 1e-6
    assert funded > 500         # the controller did supply energy in many samples
    assert worst <= 1e-9


def test_one_period_of_the_delivered_ledger_pays_for_what_the_plants_received():
    """flywheel: delivered. Two samples T apart, the joints moving in between with any
    acceleration within accel_bound: the second sample's storage is the first's minus
    exactly rho T1 . dq1 + T2 . dq2 of the torques the first committed (less what it
    dissipated), and no tank goes below zero, however empty it was."""
    rng = np.random.default_rng(27)
    T = 0.002
    blocks = [LeeLiController("c", {}, T),
              LeeLiController("c", {"master_model": (0.0889 * 1.2, 0.0072 * 1.2, 0.0113 * 1.2,
                                                     0.14, 0.14),
                                    "slave_model": (3.74 * 0.8, 0.2095 * 0.8, 0.286 * 0.8,
                                                    0.38, 0.36),
                                    "slave_region_stiffness": 2000.0,
                                    "slave_region": (0.39, 0.47, 0.03, 0.03),
                                    "pvfc_on": 1, "sigma": 3.0}, T)]
    worst, funded, scaled = 0.0, 0, 0
    for block in blocks:
        p = block.parameter_vector()
        bound = np.repeat(block.params["accel_bound"], 2)   # master joints, slave joints
        for _ in range(2000):
            q1 = np.array(Q0) + rng.normal(0.0, 0.3, 2)
            q2 = q1 + rng.normal(0.0, 0.03, 2)
            qd = rng.normal(0.0, 1.0, 4)
            u0 = np.concatenate([q1, qd[:2], q2, qd[2:], rng.normal(0.0, 5.0, 2),
                                 rng.normal(0.0, 50.0, 2)])
            tanks = np.zeros(N_TANK)
            tanks[:3] = rng.exponential(0.05, 3) * rng.integers(0, 2, 3)  # often empty
            tanks[3:5] = np.sqrt(2.0 * tanks[:2])
            tanks[5] = 1.0                           # started: E_P is not re-initialised
            tanks[6:10] = np.concatenate([q1, q2])   # no earlier period to settle
            y0, after = np.zeros(N_OUTPUTS), np.zeros(N_TANK)
            control_law(u0, tanks, p, T, y0, after)
            accel = rng.uniform(-1.0, 1.0, 4) * bound
            dq = qd * T + 0.5 * accel * T * T          # the joints over the period
            u1 = u0.copy()
            u1[[0, 1, 4, 5]] += dq
            u1[[2, 3, 6, 7]] += accel * T
            y1, _ = np.zeros(N_OUTPUTS), np.zeros(N_TANK)
            control_law(u1, after, p, T, y1, np.zeros(N_TANK))
            rho = block.params["rho"]
            received = rho * y0[0:2] @ dq[:2] + y0[2:4] @ dq[2:]
            assert np.all(y1[4:7] >= -1e-13)          # never overdrawn
            assert y1[21] <= 1e-13
            paid = y0[7] - y1[7] - (y1[20] - y0[20])   # storage spent, less dissipated
            worst = max(worst, abs(paid - received) / max(abs(received), 1e-9))
            funded += received > 1e-6
            scaled += y0[13] < 1.0
    assert funded > 500 and scaled > 50   # it supplied energy, and rationed it
    assert worst <= 1e-9


# ------------------------------------------------------------ guidance (PVFC)


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [3.0, 5.0])
def test_pvfc_turns_v_L_onto_the_normalised_field_without_supplying_energy(tmp_path, sigma):
    E_V = 0.5
    r = cosim.load(free_diagram(tmp_path / "pvfc.yaml",
                                {"pvfc_on": 1, "sigma": sigma, "E_V": E_V},
                                qd0=(0.5, -0.3), stop=3.0)).run()
    assert r.ok, r.error
    c = cosines(r, E_V)
    assert c[0] < 0.7                                  # it starts well off the field
    assert c[at(r, 1.0)] > 0.999 and c[-1] > 0.99999
    assert np.all(np.diff(c[at(r, 0.5):]) > -1e-4)     # and keeps turning toward it
    # Proposition 4 item 2: v_L -> beta V_L, beta = sqrt(kappa_L / E_V)
    q1, q2 = vec(r, "master.q")[-1], vec(r, "slave.q")[-1]
    vL = vec(r, "controller.v_L")[-1]
    beta = math.sqrt(0.5 * vL @ locked_inertia(q1, q2) @ vL / E_V)
    V = paper_field(q1, q2, E_V)
    assert np.linalg.norm(vL - beta * V) < 5e-3 * np.linalg.norm(beta * V)
    # Proposition 4 item 1: with qE ~ 0 the whole supply (PVFC + coordination) is ~0
    assert np.abs(vec(r, "controller.qE")).max() < 1e-5
    _, through, _ = supplies(r)
    gross = H * np.sum(RHO * np.abs(vec(r, "controller.tau_master") * vec(r, "master.qd")).sum(1)
                       + np.abs(vec(r, "controller.tau_slave") * vec(r, "slave.qd")).sum(1))
    assert gross > 0.5                                 # the torques did real work both ways
    assert np.abs(through).max() < 1e-8 * gross


def test_pvfc_switches_on_with_a_timed_event(tmp_path):
    r = cosim.load(free_diagram(tmp_path / "pvfc.yaml", {"pvfc_on": 0, "sigma": 3.0},
                                qd0=(0.5, -0.3), stop=3.0,
                                events=[{"at": 1.0, "block": "controller",
                                         "parameter": "pvfc_on", "value": 1}])).run()
    assert r.ok, r.error
    c = cosines(r, 0.5)
    assert c[: at(r, 1.0)].max() < 0.85                # free motion: not on the field
    assert c[-1] > 0.9999                              # two seconds of PVFC: on it


# ------------------------------------------------------------------ coordination


def test_coordination_error_converges_exponentially(tmp_path):
    r = cosim.load(free_diagram(tmp_path / "coord.yaml", {"E_shape0": 20.0, "E_locked0": 2.0},
                                master_q0=(0.35, 1.25), stop=2.5)).run()
    assert r.ok, r.error
    qE = np.linalg.norm(vec(r, "controller.qE"), axis=1)
    assert qE[0] == pytest.approx(0.05 * math.sqrt(2), rel=1e-12)
    assert r["controller.p"].min() == 1.0 and r["controller.c_coordination"].min() == 1.0
    # envelope over 0.25 s windows, then a log-linear fit
    edges = np.arange(0.25, 2.51, 0.25)
    envelope = np.array([qE[(r.times > a - 0.25) & (r.times <= a)].max() for a in edges])
    assert envelope[edges <= 2.0 + 1e-9][-1] < qE[0] / 100.0     # > 100x within 2 s
    slope, intercept = np.polyfit(edges[1:], np.log(envelope[1:]), 1)
    assert slope < -2.5                                         # [1/s]
    fit = np.polyval([slope, intercept], edges[1:])
    assert np.abs(np.log(envelope[1:]) - fit).max() < 0.8       # exponential, not stalled


@pytest.fixture(scope="module")
def static_contact():
    """lee_li_contact.yaml as it is, up to the release at 4 s."""
    r = cosim.load(CONTACT).run(stop_time=4.0)
    assert r.ok, r.error
    return r


def test_static_contact_keeps_coordination_and_scales_force(static_contact):
    r = static_contact
    hold = (r.times >= 2.5) & (r.times < 4.0)
    assert np.all(r["wall.penetration"][hold] > 0)              # in contact all along
    qE = np.degrees(np.abs(vec(r, "controller.qE")[hold]))
    assert qE.max(axis=0).max() < 0.2                           # < 0.2 deg on both joints
    # static coordinated equilibrium: F_L = rho J1^T f1 + J2^T f2 = 0, q1 = q2
    f1, f2 = vec(r, "human.F")[hold], vec(r, "wall.F")[hold]
    q1, q2 = vec(r, "master.q")[hold], vec(r, "slave.q")[hold]
    assert np.linalg.norm(f2, axis=1).min() > 20.0              # a hard push
    measured = np.linalg.norm(f2, axis=1) / np.linalg.norm(f1, axis=1)
    predicted = []
    for a, b, force in zip(q1, q2, f2):
        f1_pred = -np.linalg.solve(kinematics.jacobian(a, *MASTER_LINKS).T,
                                   kinematics.jacobian(b, *SLAVE_LINKS).T @ force) / RHO
        predicted.append(np.linalg.norm(force) / np.linalg.norm(f1_pred))
    predicted = np.array(predicted)
    assert np.all(np.abs(measured / predicted - 1.0) < 0.03)
    assert 3.0 < predicted.mean() < 10.0          # the paper's scaling is about 6


def test_controller_runs_at_its_own_rate(static_contact):
    tau = vec(static_contact, "controller.tau_master")
    changes = np.flatnonzero(np.any(np.diff(tau, axis=0) != 0.0, axis=1)) + 1
    assert changes.size > 0.5 * len(tau) / RATIO                 # it does act, every sample
    assert np.all(changes % RATIO == 0)                          # and only at its samples
    n = (len(tau) - 1) // RATIO * RATIO
    blocks = tau[:n].reshape(-1, RATIO, 2)
    assert np.all(blocks == blocks[:, :1, :])                    # constant over 4 steps


# ------------------------------------------------------------- target dynamics


@pytest.fixture(scope="module")
def push_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("push") / "push.csv"
    path.write_text("time,F_x,F_y\n0.0,0.5,2.0\n100.0,0.5,2.0\n")
    return path


@pytest.mark.slow
@pytest.mark.parametrize("eta, scaling", [(0.6, 1), (0.3, 1), (0.6, 0)])
def test_apparent_inertia_is_eta_M_L(tmp_path, push_csv, eta, scaling):
    """A constant force on the master from rest: the coordinated pair accelerates as
    (eta M_L)^-1 F_L (12), or M_L^-1 F_L with the inertia scaling switched off."""
    r = cosim.load(free_diagram(tmp_path / "push.yaml",
                                {"eta": eta, "E_locked0": 2.0, "E_shape0": 2.0,
                                 "inertia_scaling_on": scaling},
                                stop=0.05, human_csv=push_csv)).run()
    assert r.ok, r.error
    q = np.array(Q0)
    M_L = locked_inertia(q, q)
    F_L = RHO * kinematics.jacobian(q, *MASTER_LINKS).T @ np.array([0.5, 2.0])
    target = np.linalg.solve((eta if scaling else 1.0) * M_L, F_L)
    natural = np.linalg.solve(M_L, F_L)
    i = at(r, 0.02)
    for robot in ("master", "slave"):
        accel = (vec(r, f"{robot}.qd")[i] - vec(r, f"{robot}.qd")[0]) / r.times[i]
        assert np.linalg.norm(accel - target) < 0.02 * np.linalg.norm(target), robot
        if scaling:
            assert np.linalg.norm(accel - natural) > 0.3 * np.linalg.norm(natural), robot


# ------------------------------------------------ Theorem 1 item 1, sampled data

DELAYED = 2.5           # the force-sensing delay switches on in contact [s]


def theorem_overrides(delay=None, **controller):
    overrides = {"blocks.wall.parameters.damping": 0.0,
                 "blocks.human.parameters.phases": [{"from": 6.0, "to": 1.0e9,
                                                     "mode": "release"}],
                 "time.stop": 8.0}
    if delay is not None:
        # the slave's force sensing only (channels 2-3 of the testbed's sensing delay line)
        overrides["events"] = [{"at": DELAYED, "block": "sensing_delay", "parameter": "delay",
                                "value": [0.0, 0.0, delay, delay]}]
    for key, value in controller.items():
        overrides[f"blocks.controller.parameters.{key}"] = value
    return overrides


WRONG_MODEL = {"master_model": [0.0889 * 1.2, 0.0072 * 1.2, 0.0113 * 1.2, 0.14, 0.14],
               "slave_model": [3.74 * 0.8, 0.2095 * 0.8, 0.286 * 0.8, 0.38, 0.36]}
CASES = {
    "accurate": {},
    "model-error": dict(WRONG_MODEL),
    "delay-35ms": {"delay": 0.035},
    "delay-350ms": {"delay": 0.35},
    "sensor-bias": {"bias": 5.0},
    "euler-delay-35ms": {"delay": 0.035, "flywheel": "euler"},
    "no-passive-delay-35ms": {"delay": 0.035, "passive_on": 0},
}


@pytest.fixture(scope="module")
def theorem_runs(tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            case = dict(CASES[name])
            bias = case.pop("bias", None)
            path = CONTACT if bias is None else contact_copy(
                tmp_path_factory.mktemp("bias") / "lee_li_bias.yaml", bias=bias, limit=60.0)
            r = cosim.load(path, theorem_overrides(**case)).run()
            assert r.ok, r.error
            cache[name] = r
        return cache[name]
    return get


@pytest.mark.slow
@pytest.mark.parametrize("case", ["accurate", "model-error", "delay-35ms", "delay-350ms",
                                  "sensor-bias"])
def test_controller_never_supplies_more_than_it_stored(theorem_runs, case):
    r = theorem_runs(case)
    s, through, before = supplies(r)
    kappa = np.asarray(r["controller.kappa_c"])
    kappa0 = kappa[0]
    assert kappa0 == pytest.approx(4.0)                      # E_locked0 + E_shape0, qE(0) = 0
    # What the plants received from the controller, by their own integrals of the
    # held torques (FMU states): (64) at every base step.
    physical = RHO * np.asarray(r["master.E_actuator"]) + np.asarray(r["slave.E_actuator"])
    assert np.all(physical <= kappa0 + 1e-9)
    # At every controller sample the storage has paid exactly that (flywheel:
    # delivered), less the damping energy it dissipated rather than recaptured.
    samples = np.arange(0, len(s), RATIO)
    paid = kappa0 - kappa - np.asarray(r["controller.D_controller"])
    np.testing.assert_allclose(paid[samples], physical[samples], rtol=0, atol=1e-9)
    assert np.all(np.diff(np.asarray(r["controller.D_controller"])) >= 0.0)
    for tank in ("E_locked", "E_shape", "E_coordination"):
        # never overdrawn beyond the round-off the ledger grants (cosim.teleop.flywheel)
        assert r[f"controller.{tank}"].min() >= -flywheel.ROUND_OFF_J, tank
    assert r["controller.overdraft"].max() <= flywheel.ROUND_OFF_J
    # the sampled supply (what flywheel: ledger would have charged) differs from what
    # the plants received only by the zero-order hold's residual
    assert abs(physical[-1] - through[-1]) < 0.1 * kappa0


def test_the_cases_stress_the_ledger(theorem_runs):
    """The delayed contact goes unstable and spends flywheel energy; the wrong model
    and the biased sensor make the feedforward act on wrong forces."""
    accurate = theorem_runs("accurate")
    for case in ("delay-35ms", "delay-350ms"):
        r = theorem_runs(case)
        late = r.times > DELAYED + 0.5
        assert np.abs(r["wall.penetration"][late]).max() > 0.01, case   # tip leaves the wall
        assert r["controller.E_locked"].min() < 1e-3, case
        assert supplies(r)[1].max() > 3 * supplies(accurate)[1].max(), case
    for case in ("model-error", "sensor-bias"):
        r = theorem_runs(case)
        assert np.abs(vec(r, "controller.tau_slave") - vec(accurate, "controller.tau_slave")
                      ).max() > 1.0, case


def test_literal_euler_flywheels_violate_passivity(theorem_runs):
    r = theorem_runs("euler-delay-35ms")
    _, through, _ = supplies(r)
    kappa0 = r["controller.kappa_c"][0]
    assert kappa0 == pytest.approx(4.0)
    assert through.max() > kappa0 + 1.0                      # measured: ~14.8 J vs 4 J
    # the locked flywheel ends up holding more than it was ever given
    assert r["controller.E_locked"].max() > 2.0 * r["controller.E_locked"][0]


def test_without_the_passive_implementation_the_flywheels_go_negative(theorem_runs):
    r = theorem_runs("no-passive-delay-35ms")
    _, through, _ = supplies(r)
    assert r["controller.E_locked"].min() < -1.0             # measured: about -93 J
    assert through.max() > r["controller.kappa_c"][0]        # and passivity is lost


def test_delayed_contact_drains_the_locked_flywheel_then_settles(theorem_runs):
    r = theorem_runs("delay-35ms")
    E_L, t = np.asarray(r["controller.E_locked"]), r.times
    assert E_L[at(r, DELAYED)] > 1.5                         # full before the delay
    assert E_L[(t > DELAYED) & (t < 4.0)].min() < 1e-6       # empty within 1.5 s
    # once it is empty the contact is stable again (paper Figs. 7-8)
    settled = (t >= 5.5) & (t < 6.0)
    force = r["wall.F[1]"][settled]
    assert np.all(r["wall.penetration"][settled] > 0)
    assert np.ptp(force) < 0.05 * np.abs(force).mean()


# -------------------------------------------------------------------- ablations


def test_feedforward_off_leaves_a_large_coordination_error_in_contact(static_contact):
    off = cosim.load(CONTACT, {"blocks.controller.parameters.feedforward_on": 0}
                     ).run(stop_time=4.0)
    assert off.ok, off.error
    hold = (off.times >= 2.5) & (off.times < 4.0)
    on_error = np.abs(vec(static_contact, "controller.qE")[hold]).max()
    off_error = np.abs(vec(off, "controller.qE")[hold]).max()
    assert off_error > 100 * on_error and math.degrees(off_error) > 1.0


def test_inertia_scaling_off_leaves_the_locked_flywheel_untouched(static_contact):
    off = cosim.load(CONTACT, {"blocks.controller.parameters.inertia_scaling_on": 0}
                     ).run(stop_time=4.0)
    assert off.ok, off.error
    assert np.all(off["controller.E_locked"] == 2.0)
    assert np.ptp(static_contact["controller.E_locked"]) > 1e-3     # on: it is used


@pytest.mark.parametrize("on", [1, 0])
def test_potential_field_keeps_the_slave_tip_near_its_region(tmp_path, on):
    p0 = kinematics.forward(np.array(Q0), *SLAVE_LINKS)
    radius = 0.02
    r = cosim.load(free_diagram(
        tmp_path / "potential.yaml",
        {"potential_on": on, "slave_region": [float(p0[0]), float(p0[1]), radius, radius],
         "slave_region_stiffness": 3000.0, "E_locked0": 5.0, "E_shape0": 5.0},
        qd0=(0.5, 0.0), stop=2.0)).run()
    assert r.ok, r.error
    distance = np.linalg.norm(vec(r, "slave.p") - p0, axis=1)
    if on:
        assert distance.max() < radius + 0.03                # held near the edge
        assert r["controller.kappa_c1"].max() > 0.1           # the barrier stored energy
        assert distance[-1] < distance.max()                  # and pushed back
    else:
        assert distance.max() > 0.3                           # the tip just leaves
        assert r["controller.kappa_c1"].max() < 1e-9


# ------------------------------------------------------------------ events between samples


def test_an_event_between_samples_keeps_the_grid_and_the_ledger(tmp_path):
    with pytest.warns(EventTimingWarning, match="takes effect at 0.102 s"):
        r = cosim.load(free_diagram(tmp_path / "event.yaml", {"E_shape0": 20.0},
                                    master_q0=(0.35, 1.25), stop=0.5,
                                    events=[{"at": 0.1005, "block": "controller",
                                             "parameter": "Kp", "value": [600.0, 300.0]}])).run()
    assert r.ok, r.error
    s, _, before = supplies(r)
    kappa = np.asarray(r["controller.kappa_c"])
    samples = np.arange(0, len(s), RATIO)
    tau = vec(r, "controller.tau_master")
    changes = np.flatnonzero(np.any(np.diff(tau, axis=0) != 0.0, axis=1)) + 1
    assert np.all(changes % RATIO == 0)
    assert np.all(before[samples] + kappa[samples] <= kappa[0] + 1e-9)


def test_validate_refuses_an_event_on_a_parameter_the_controller_cannot_change():
    """Tunability has one owner, the packed layout: an event on D_max (laid out, not
    tunable) is a located error of validate, not a failed run at the event; on eta
    (tunable) it plans."""
    from cosim.teleop.controller import LAYOUT
    declared = {p.name: p.tunable for p in LeeLiController.parameters}
    for field in LAYOUT.fields:
        if field.name in declared:
            assert declared[field.name] == field.tunable, field.name
    experiment = Path(__file__).resolve().parents[2] / "experiments" / "contact_delay_35ms.yaml"
    event = {"at": 1.0, "block": "controller", "value": 1.0}
    with pytest.raises(cosim.DiagramError, match="parameter 'D_max' of 'controller' "
                                                 "cannot change during a run"):
        cosim.load(experiment, {"events": [{**event, "parameter": "D_max"}]}).validate()
    cosim.load(experiment, {"events": [{**event, "parameter": "eta"}]}).validate()
