"""Human operators (IntentHuman, PassiveHand, RecordedForce) and the JointCoupling.

Each human is bonded to a small 2-D point mass defined here; the coupling joins
two 2-DOF inertias with AngularMechanicalPorts, also defined here. The hand
force, the minimum-jerk intent and the energy balances are recomputed in
numpy from the recorded signals.
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim import Block, Parameter, PowerPortDecl, Signal

from ..support import Mass2D  # noqa: F401  (registers type test.Mass2D)


class Inertia2(Block):
    """Two decoupled rotational inertias J_i qdd_i = tau_i, exact for a held torque."""

    type_name = "test.humans.Inertia2"
    parameters = (Parameter("J", (0.01, 0.02), "kg.m2"), Parameter("q0", (0.0, 0.0), "rad"),
                  Parameter("qd0", (0.0, 0.0), "rad/s"))
    inputs = (Signal("tau", 2, "N.m", default=0.0),)
    outputs = (Signal("qd", 2, "rad/s"), Signal("q", 2, "rad"), Signal("E_kinetic", 1, "J"))
    power_ports = (PowerPortDecl("flange", "AngularMechanicalPort", effort="tau", flow="qd"),)
    stored_energy = "E_kinetic"

    def num_states(self):
        return 4

    def initial_state(self):
        return np.concatenate([self.params["q0"], self.params["qd0"]]).astype(float)

    @staticmethod
    def output(t, u, x, p, y):
        y[0], y[1] = x[2], x[3]
        y[2], y[3] = x[0], x[1]
        y[4] = 0.5 * (p[0] * x[2] * x[2] + p[1] * x[3] * x[3])

    @staticmethod
    def update(t, h, u, x, p):
        for i in range(2):
            a = u[i] / p[i]
            x[i] += x[2 + i] * h + 0.5 * a * h * h
            x[2 + i] += a * h


cosim.register_block(Inertia2)


def vec(r, name):
    return np.column_stack([r[f"{name}[0]"], r[f"{name}[1]"]])


def impedance_port_energy(effort, flow, h):
    """Running sampled energy into an impedance port (the meter's rule):
    -flow_held . (effort_n + effort_n+1) / 2 h."""
    steps = -np.sum(flow[:-1] * (effort[:-1] + effort[1:]), axis=1) * h / 2
    return np.concatenate([[0.0], np.cumsum(steps)])


# ----------------------------------------------------------------- IntentHuman

K, B = 300.0, 10.0
WAYPOINTS = [(0.1, (0.0, 0.2)), (0.6, (0.1, 0.25)), (1.0, (0.05, 0.18))]
RELEASE = (1.2, 1.4)
PUSH = (1.5, 1.7, (2.0, -1.0))


def min_jerk(t):
    """Closed-form intent (position, velocity), independently of the block."""
    t = np.asarray(t)
    pos = np.empty((t.size, 2))
    vel = np.zeros((t.size, 2))
    pos[:] = WAYPOINTS[0][1]
    for (t0, p0), (t1, p1) in zip(WAYPOINTS, WAYPOINTS[1:]):
        p0, p1 = np.array(p0), np.array(p1)
        T = t1 - t0
        inside = (t > t0) & (t < t1)
        s = (t[inside] - t0) / T
        pos[inside] = p0 + np.outer(10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, p1 - p0)
        vel[inside] = np.outer((30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T, p1 - p0)
        pos[t >= t1] = p1
    return pos, vel


@pytest.fixture(scope="module")
def intent_run():
    wps = ", ".join(f"{{t: {t}, p: {list(p)}}}" for t, p in WAYPOINTS)
    return cosim.loads(f"""
time: {{start: 0, stop: 2.0, step: 0.001}}
blocks:
  tip: {{type: test.Mass2D, parameters: {{m: 0.8, p0: [0.02, 0.19]}}}}
  human:
    type: IntentHuman
    parameters:
      stiffness: {K}
      damping: {B}
      waypoints: [{wps}]
      phases:
        - {{from: {RELEASE[0]}, to: {RELEASE[1]}, mode: release}}
        - {{from: {PUSH[0]}, to: {PUSH[1]}, mode: hold, push: {list(PUSH[2])}}}
connections:
  - {{from: tip.p, to: human.p}}
bonds:
  - {{between: [tip.flange, human.hand]}}
""").run()


def test_intent_follows_minimum_jerk_through_the_waypoints(intent_run):
    r = intent_run
    assert r.status == "ok"
    pos, _ = min_jerk(r.times)
    np.testing.assert_allclose(vec(r, "human.p_intent"), pos, rtol=0, atol=1e-12)
    # It passes exactly through every waypoint at its time.
    for t_w, p_w in WAYPOINTS:
        n = int(round(t_w / 0.001))
        np.testing.assert_allclose(vec(r, "human.p_intent")[n], p_w, rtol=0, atol=1e-12)


def test_hand_force_is_the_arm_spring_damper_toward_the_intent(intent_run):
    r = intent_run
    t = r.times
    pos, vel = min_jerk(t)
    # The force at t_n acts on the tip's state at t_n (the tip's outputs).
    p, v = vec(r, "tip.p"), vec(r, "tip.v")
    grip = np.where((t >= RELEASE[0]) & (t < RELEASE[1]), 0.0, 1.0)
    push = np.where(((t >= PUSH[0]) & (t < PUSH[1]))[:, None], np.array(PUSH[2]), 0.0)
    expected = grip[:, None] * (K * (pos - p) + B * (vel - v)) + push
    np.testing.assert_allclose(vec(r, "human.F"), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["human.grip"], grip)


def test_intent_velocity_is_zero_at_the_waypoints(intent_run):
    """v_d recovered from the recorded force alone: v_d = v + (F - K (x_d - p)) / B."""
    r = intent_run
    p, v, F = vec(r, "tip.p"), vec(r, "tip.v"), vec(r, "human.F")
    v_d = v + (F - K * (vec(r, "human.p_intent") - p)) / B
    for t_w, _ in WAYPOINTS:
        n = int(round(t_w / 0.001))
        np.testing.assert_allclose(v_d[n], 0.0, atol=1e-9)
    # ... and it is not zero in between (the hand does move the intent).
    mid = int(round(0.35 / 0.001))
    assert np.linalg.norm(v_d[mid]) > 0.1


def test_release_gives_zero_force_and_push_adds_the_given_force(intent_run):
    r = intent_run
    t = r.times
    F = vec(r, "human.F")
    released = (t >= RELEASE[0]) & (t < RELEASE[1])
    assert released.sum() == 200
    assert np.all(F[released] == 0.0)
    # Just outside the release the hand holds again.
    assert np.linalg.norm(F[np.flatnonzero(released)[-1] + 1]) > 0
    pushing = (t >= PUSH[0]) & (t < PUSH[1])
    pos, vel = min_jerk(t)
    p, v = vec(r, "tip.p"), vec(r, "tip.v")
    arm = K * (pos - p) + B * (vel - v)
    np.testing.assert_allclose(F[pushing] - arm[pushing], np.tile(PUSH[2], (200, 1)),
                               rtol=0, atol=1e-12)


def test_a_held_device_follows_the_intent(intent_run):
    """Physically: the tip, pulled by the arm, ends near the last waypoint."""
    r = intent_run
    n = int(round(1.15 / 0.001))
    assert np.linalg.norm(vec(r, "tip.p")[n] - np.array(WAYPOINTS[-1][1])) < 5e-3


# ----------------------------------------------------------------- PassiveHand

HAND_START, HAND_REST = (0.0, 0.2), (0.03, 0.17)


def passive_run(h):
    return cosim.loads(f"""
time: {{start: 0, stop: 1.0, step: {h}}}
blocks:
  tip: {{type: test.Mass2D, parameters: {{m: 1.0, p0: {list(HAND_START)},
         v0: [0.2, -0.1]}}}}
  hand: {{type: PassiveHand, parameters: {{start: {list(HAND_START)},
          rest: {list(HAND_REST)}}}}}
bonds:
  - {{between: [tip.flange, hand.hand]}}
""").run()


@pytest.fixture(scope="module")
def passive_runs():
    return {h: passive_run(h) for h in (1e-3, 5e-4)}


def test_passive_hand_energy_balance_closes_to_order_h(passive_runs):
    errors = {}
    for h, r in passive_runs.items():
        assert r.status == "ok"
        into = impedance_port_energy(vec(r, "hand.F"), vec(r, "hand.v"), h)
        assert into[-1] == pytest.approx(r.port_energy["hand.hand"], rel=1e-9, abs=1e-12)
        stored, lost = r["hand.E_stored"], r["hand.E_dissipated"]
        balance = stored + lost - stored[0]
        errors[h] = np.max(np.abs(into - balance))
        assert np.all(np.diff(lost) >= 0.0)
        assert lost[-1] > 0.1 * (stored[0] + 0.5 * 1.0 * (0.2 ** 2 + 0.1 ** 2))
    scale = passive_runs[1e-3]["hand.E_dissipated"][-1]
    assert errors[1e-3] < 0.02 * scale
    assert 1.6 < errors[1e-3] / errors[5e-4] < 2.6


def test_passive_hand_never_gives_back_more_than_it_started_with(passive_runs):
    for h, r in passive_runs.items():
        into = impedance_port_energy(vec(r, "hand.F"), vec(r, "hand.v"), h)
        stored0 = r["hand.E_stored"][0]
        assert stored0 == pytest.approx(0.5 * 200.0 * (0.03 ** 2 + 0.03 ** 2), rel=1e-12)
        assert np.all(into >= -stored0)


def test_passive_hand_starts_at_its_start_and_settles_at_rest():
    r = passive_run(1e-3)
    x_h = vec(r, "hand.x_hand")
    # Before anything moves the hand is at its start, the grip unstretched.
    np.testing.assert_allclose(x_h[0], HAND_START, atol=0)
    # Finally at rest where the arm spring balances the grip holding the free tip:
    # the tip is free, so the hand settles at the rest point.
    assert np.linalg.norm(x_h[-1] - np.array(HAND_REST)) < 0.02


# ----------------------------------------------------------------- RecordedForce

TABLE = np.array([[0.0, 1.0, -2.0], [0.013, 3.0, -1.0], [0.05, -0.5, 0.0],
                  [0.1, 2.0, 4.0], [0.2, 0.0, 1.5]])


def write_recording(tmp_path, columns="time,F_x,F_y", scale=1.0, use_columns=None):
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    lines = [columns, *(",".join(repr(float(v)) for v in row) for row in TABLE)]
    (data / "force.csv").write_text("\n".join(lines) + "\n")
    extra = f"\n      columns: {use_columns}" if use_columns else ""
    path = tmp_path / "diagram.yaml"
    path.write_text(f"""
time: {{start: 0, stop: 0.3, step: 0.001}}
blocks:
  hand:
    type: RecordedForce
    parameters:
      file: data/force.csv
      scale: {scale}{extra}
""")
    return path


@pytest.mark.slow
def test_recorded_force_interpolates_like_numpy(tmp_path, monkeypatch):
    path = write_recording(tmp_path)
    monkeypatch.chdir("/")  # the CSV path is relative to the YAML file, not the cwd
    r = cosim.load(path).run()
    assert r.status == "ok"
    t = r.times
    np.testing.assert_array_equal(r["hand.F[0]"], np.interp(t, TABLE[:, 0], TABLE[:, 1]))
    np.testing.assert_array_equal(r["hand.F[1]"], np.interp(t, TABLE[:, 0], TABLE[:, 2]))
    assert r["hand.F[0]"][-1] == TABLE[-1, 1]  # last value held


def test_recorded_force_scale_applies(tmp_path):
    r = cosim.load(write_recording(tmp_path, scale=2.5)).run()
    t = r.times
    np.testing.assert_array_equal(r["hand.F[0]"],
                                  2.5 * np.interp(t, TABLE[:, 0], TABLE[:, 1]))
    np.testing.assert_array_equal(r["hand.F[1]"],
                                  2.5 * np.interp(t, TABLE[:, 0], TABLE[:, 2]))


def test_recorded_force_named_columns(tmp_path):
    path = write_recording(tmp_path, columns="t,fx,fy", use_columns="[t, fy, fx]")
    r = cosim.load(path).run()
    np.testing.assert_array_equal(r["hand.F[0]"], np.interp(r.times, TABLE[:, 0], TABLE[:, 2]))


def test_recorded_force_missing_column_is_a_diagram_error_naming_it(tmp_path):
    path = write_recording(tmp_path, use_columns="[time, F_x, F_z]")
    with pytest.raises(cosim.DiagramError, match="F_z"):
        cosim.load(path).plan()


# ----------------------------------------------------------------- JointCoupling

KC, BC = (4.0, 2.5), (0.05, 0.02)
# Initial energy: kinetic 0.02 / 2 + 0.03 * 0.25 / 2, coupling 4 * 0.09 / 2 + 2.5 * 0.09 / 2.
E0 = 0.5 * 0.02 * 1.0 + 0.5 * 0.03 * 0.25 + 0.5 * 4.0 * 0.3 ** 2 + 0.5 * 2.5 * 0.3 ** 2


def coupling_run(h, stop=1.0):
    return cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {h}}}
blocks:
  master: {{type: test.humans.Inertia2, parameters: {{J: [0.01, 0.02], q0: [0.3, -0.2],
            qd0: [0.0, 1.0]}}}}
  slave: {{type: test.humans.Inertia2, parameters: {{J: [0.03, 0.015], q0: [0.0, 0.1],
           qd0: [-0.5, 0.0]}}}}
  coupling: {{type: JointCoupling, parameters: {{stiffness: {list(KC)},
              damping: {list(BC)}}}}}
connections:
  - {{from: master.q, to: coupling.q_master}}
  - {{from: slave.q, to: coupling.q_slave}}
bonds:
  - {{between: [master.flange, coupling.master]}}
  - {{between: [slave.flange, coupling.slave]}}
""").run()


@pytest.fixture(scope="module")
def coupling_runs():
    return {h: coupling_run(h) for h in (1e-3, 5e-4)}


def test_coupling_torques_are_equal_and_opposite_and_follow_the_law(coupling_runs):
    r = coupling_runs[1e-3]
    assert r.status == "ok"
    tm, ts = vec(r, "coupling.tau_master"), vec(r, "coupling.tau_slave")
    np.testing.assert_array_equal(tm, -ts)
    # From the robots' outputs at t_n: tau_c = K (q1 - q2) + B (qd1 - qd2) on the slave.
    e = vec(r, "master.q") - vec(r, "slave.q")
    ed = vec(r, "master.qd") - vec(r, "slave.qd")
    np.testing.assert_allclose(ts, np.array(KC) * e + np.array(BC) * ed, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r["coupling.E_stored"], 0.5 * np.sum(np.array(KC) * e ** 2, 1),
                               rtol=1e-13, atol=1e-16)


def test_coupling_port_energies_equal_its_stored_plus_dissipated_to_order_h(coupling_runs):
    errors = {}
    for h, r in coupling_runs.items():
        into = (impedance_port_energy(vec(r, "coupling.tau_master"),
                                      vec(r, "coupling.qd_master"), h)
                + impedance_port_energy(vec(r, "coupling.tau_slave"),
                                        vec(r, "coupling.qd_slave"), h))
        assert into[-1] == pytest.approx(
            r.port_energy["coupling.master"] + r.port_energy["coupling.slave"], rel=1e-9)
        stored, lost = r["coupling.E_stored"], r["coupling.E_dissipated"]
        assert np.all(np.diff(lost) >= 0.0)
        assert lost[-1] > 0.01
        errors[h] = np.max(np.abs(into - (stored + lost - stored[0])))
    # 4.7 % of the initial 0.306 J at h = 1 ms (sampling the coupling creates it) ...
    assert errors[1e-3] < 0.1 * E0
    # ... and it is first order in h.
    assert 1.6 < errors[1e-3] / errors[5e-4] < 2.6


def test_coupling_conserves_momentum_and_energy_to_order_h(coupling_runs):
    r = coupling_runs[1e-3]
    Jm, Js = np.array([0.01, 0.02]), np.array([0.03, 0.015])
    momentum = vec(r, "master.qd") * Jm + vec(r, "slave.qd") * Js
    np.testing.assert_allclose(momentum, np.tile(momentum[0], (momentum.shape[0], 1)),
                               rtol=0, atol=1e-12)
    drift = {}
    for h, run in coupling_runs.items():
        total = (run["master.E_kinetic"] + run["slave.E_kinetic"] + run["coupling.E_stored"]
                 + run["coupling.E_dissipated"])
        assert total[0] == pytest.approx(E0, rel=1e-12)
        drift[h] = np.max(np.abs(total - E0))
        # The damper takes energy out of the motion: what is left decays.
        assert total[-1] - run["coupling.E_dissipated"][-1] < 0.5 * E0
    assert drift[1e-3] < 0.1 * E0
    assert 1.6 < drift[1e-3] / drift[5e-4] < 2.6
