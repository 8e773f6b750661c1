"""The guidance experiments of Lee & Li, Section VI-A: tool rendering (Figs. 4-5) and the
energetic passivity of PVFC (Fig. 6).

experiments/tool_rendering.yaml: the operator slides the teleoperator along the edge of
an elliptic potential field in the slave's plane, lets go, PVFC brings it onto the
path (distal joint at -90 deg) with no human force, then the hand presses the slave on
the wall. experiments/pvfc_energy.yaml: two releases from the same pose, with a 30 N
push (the file) and a 7 N push (PUSH_7N below, the overrides the file documents); PVFC
keeps the locked kinetic energy each push gave, so the path speeds are in the ratio
sqrt(E_30 / E_7).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim import kinematics
from cosim.teleop.pvfc import normalised_field

from .conftest import ROOT

TOOL = ROOT / "experiments" / "tool_rendering.yaml"
PVFC = ROOT / "experiments" / "pvfc_energy.yaml"

RHO = 15.0
MASTER = (0.0889, 0.0072, 0.0113)      # a, b, d [kg m^2], PAPER_NOTES item 2
SLAVE = (3.74, 0.2095, 0.286)
L_SLAVE = (0.38, 0.36)                 # [m]
Q2_PATH = -math.pi / 2                 # the paper's path: distal joint at -90 deg relative

# The 7 N release: the 30 N push scaled by 7/30, the catch moved to when that slower
# path reaches the same catch pose (as in the header of pvfc_energy.yaml).
START, CATCH = [-0.00289, -0.19797], [0.19723, -0.01725]
PUSH_7N = {
    "blocks.human.parameters.phases": [
        {"from": 0.5, "to": 0.55, "mode": "release", "push": [5.4759, 4.3605]},
        {"from": 0.55, "to": 6.19, "mode": "release"}],
    "blocks.human.parameters.waypoints": [
        {"t": 0.5, "p": START}, {"t": 6.19, "p": CATCH}, {"t": 6.69, "p": CATCH},
        {"t": 8.69, "p": [0.14, -0.14]}, {"t": 10.69, "p": START}],
    "events.0.at": 6.19,
    "time.stop": 11.19,
}


def locked_inertia(q1, q2):
    """M_L = rho M1 + M2 [kg m^2] (17), from the plants' inertia parameters."""
    return RHO * kinematics.inertia(q1, *MASTER) + kinematics.inertia(q2, *SLAVE)


class Run:
    """One experiment run with the arrays the checks need."""

    def __init__(self, path, overrides=None):
        diagram = cosim.load(path, overrides or {})
        self.controller = diagram.doc.data["blocks"]["controller"]["parameters"]
        self.pvfc_events = [(float(e["at"]), float(e["value"]))
                            for e in diagram.doc.data.get("events") or []
                            if e.get("block") == "controller" and e.get("parameter") == "pvfc_on"]
        self.result = diagram.run()
        r = self.result
        assert r.ok, r.error
        self.t = r.times
        self.q1 = np.c_[r["master.q[0]"], r["master.q[1]"]]
        self.q2 = np.c_[r["slave.q[0]"], r["slave.q[1]"]]
        self.qd2 = np.c_[r["slave.qd[0]"], r["slave.qd[1]"]]
        self.v_L = np.c_[r["controller.v_L[0]"], r["controller.v_L[1]"]]
        self.p2 = np.c_[r["slave.p[0]"], r["slave.p[1]"]]
        self.F_hand = np.c_[r["human.F[0]"], r["human.F[1]"]]

    def at(self, t):
        return int(np.searchsorted(self.t, t - 1e-9))

    def window(self, t0, t1):
        return (self.t >= t0 - 1e-9) & (self.t <= t1 + 1e-9)

    def kinetic_locked(self, i):
        """1/2 v_L^T M_L v_L [J] at row i."""
        v = self.v_L[i]
        return 0.5 * v @ locked_inertia(self.q1[i], self.q2[i]) @ v

    def field_cosine(self, i):
        """Cosine between v_L and the normalised field V_L (42) at row i."""
        c = self.controller
        V = normalised_field(self.q1[i], self.q2[i], c.get("field_blend", 0.5), locked_inertia,
                             c.get("field_rate", 1.0), c.get("field_q2", Q2_PATH),
                             c.get("field_gain", 2.0), c.get("E_V", 0.5))
        return float(V @ self.v_L[i] / (np.linalg.norm(V) * np.linalg.norm(self.v_L[i])))

    def coordination_error_deg(self):
        return float(np.degrees(np.abs(self.q1 - self.q2)).max())


@pytest.fixture(scope="module")
def tool():
    return Run(TOOL)


@pytest.fixture(scope="module")
def push30():
    return Run(PVFC)


@pytest.fixture(scope="module")
def push7():
    return Run(PVFC, PUSH_7N)


# ------------------------------------------------------------------ tool rendering

RAIL = (1.0, 7.3)        # region A: the hand slides the tip along the barrier
GUIDED = (7.3, 10.5)     # released, PVFC on
CONTACT = (14.5, 15.5)   # static contact with the wall


def outside(run):
    """Distance the slave tip is outside the allowed ellipse [m] (the barrier's s)."""
    cx, cy, a, b = run.controller["slave_region"]
    r = np.hypot((run.p2[:, 0] - cx) / a, (run.p2[:, 1] - cy) / b)
    return np.maximum(r - 1.0, 0.0) * 0.5 * (a + b)


def test_tool_rendering_the_potential_field_is_felt_and_holds_the_tip(tool):
    s = outside(tool)
    kappa = tool.result["controller.kappa_c1"]
    rail = tool.window(*RAIL)
    assert s[:tool.at(0.5)].max() == 0.0 and kappa[:tool.at(0.5)].max() < 1e-9
    # The tip rides the edge: pressed outside all along the rail, by a bounded amount.
    assert 0.005 < s[rail].min() and s[rail].max() < 0.02, (s[rail].min(), s[rail].max())
    assert s.max() < 0.03                                     # never more than a few cm
    # The hand feels it: it pushes against the barrier with a few newtons.
    assert np.linalg.norm(tool.F_hand[rail], axis=1).mean() > 2.0
    # kappa_c1 (52) holds the barrier's energy k s^2 / 2 while the tip is outside.
    k = tool.controller["slave_region_stiffness"]
    assert kappa[rail].max() > 0.1
    pressed = rail & (s > 0.006)
    assert np.all(kappa[pressed] > 0.9 * 0.5 * k * s[pressed] ** 2)
    # And it is empty again once the barrier has let the tip go.
    assert kappa[tool.window(8.5, 10.5)].max() < 1e-6


def test_tool_rendering_pvfc_brings_the_released_teleoperator_onto_the_path(tool):
    assert tool.controller.get("pvfc_on", 0) == 0                   # off on the rail
    assert tool.pvfc_events == [(GUIDED[0], 1.0), (GUIDED[1], 0.0)]  # on while released
    guided = tool.window(GUIDED[0] + 0.01, GUIDED[1] - 0.01)
    assert np.all(tool.F_hand[guided] == 0.0)                 # no human force
    assert tool.field_cosine(tool.at(GUIDED[0] + 0.2)) < 0.8  # the release digresses
    end = tool.at(GUIDED[1] - 0.01)
    for q in (tool.q1, tool.q2):
        assert abs(math.degrees(q[end, 1] - Q2_PATH)) < 2.0, math.degrees(q[end, 1])
    assert tool.field_cosine(end) > 0.99
    # The proximal joint turns counter-clockwise, as the field asks.
    assert tool.v_L[end, 0] > 0.2
    # PVFC supplies no energy: the locked kinetic energy stays what the release gave.
    energies = [tool.kinetic_locked(tool.at(t)) for t in np.arange(8.0, 10.45, 0.1)]
    assert np.ptp(energies) < 0.01 * np.mean(energies)


def test_tool_rendering_static_contact_and_coordination(tool):
    contact = tool.window(*CONTACT)
    wall = -tool.result["wall.F[1]"][contact]                 # normal (0, -1)
    hand = np.linalg.norm(tool.F_hand[contact], axis=1)
    assert wall.min() > 30.0
    ratio = wall.mean() / hand.mean()
    assert 5.0 < ratio < 6.5, ratio                           # rho L_s / L_m = 5.6 in the paper
    assert outside(tool)[contact].max() == 0.0                # the wall is inside the region
    assert tool.coordination_error_deg() < 0.5


def test_tool_rendering_audit_passes(tool):
    assert tool.result.audit()["summary"]["passed"]


# ------------------------------------------------------------------ PVFC energy

PUSH_END = 0.55
PATH_30 = (0.8, 1.8)      # on the path, before the catch at 1.84 s
PATH_7 = (1.0, 6.1)       # before the catch at 6.19 s


def path_speed(run, window):
    """Mean proximal joint rate of the slave on the path [rad/s]."""
    w = run.window(*window)
    assert np.all(np.abs(np.degrees(run.q2[w, 1] - Q2_PATH)) < 1.0)   # on the path
    return float(run.qd2[w, 0].mean())


def test_pvfc_both_pushes_follow_the_path(push30, push7):
    for run, window in ((push30, PATH_30), (push7, PATH_7)):
        w = run.window(*window)
        assert np.all(run.F_hand[w] == 0.0)
        end = run.at(window[1])
        for q in (run.q1, run.q2):
            assert abs(math.degrees(q[end, 1] - Q2_PATH)) < 1.0
        assert run.field_cosine(end) > 0.99
        assert run.coordination_error_deg() < 0.5


def test_pvfc_the_harder_push_is_faster_in_the_ratio_the_energies_predict(push30, push7):
    e30, e7 = (run.kinetic_locked(run.at(PUSH_END + 0.01)) for run in (push30, push7))
    v30, v7 = path_speed(push30, PATH_30), path_speed(push7, PATH_7)
    assert v30 > v7 > 0.0
    predicted = math.sqrt(e30 / e7)
    assert abs(v30 / v7 / predicted - 1.0) < 0.05, (v30, v7, e30, e7, predicted)
    # The energy each push gave is kept along the path (PVFC is passive, lossless here).
    for run, window, e in ((push30, PATH_30, e30), (push7, PATH_7, e7)):
        energies = [run.kinetic_locked(run.at(t)) for t in np.arange(*window, 0.1)]
        assert np.ptp(energies) < 0.01 * e


def test_pvfc_is_switched_off_for_the_return_and_the_audit_passes(push30, push7):
    for run, catch in ((push30, 1.84), (push7, 6.19)):
        assert run.controller["pvfc_on"] == 1 and run.pvfc_events == [(catch, 0.0)]
        # Back near the start pose at the end, carried by the hand with PVFC off.
        assert abs(math.degrees(run.q2[-1, 0] - (-0.8))) < 10.0
        assert np.linalg.norm(run.F_hand[run.window(catch + 0.1, catch + 2.0)], axis=1).max() > 1.0
        assert run.result.audit()["summary"]["passed"]
