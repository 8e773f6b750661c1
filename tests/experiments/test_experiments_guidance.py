"""The guidance experiments of Lee & Li, Section VI-A: tool rendering (Figs. 4-5) and the
energetic passivity of PVFC (Fig. 6).

experiments/tool_rendering.yaml: the operator slides the teleoperator along the edge of
an elliptic potential field in the slave's plane, lets go, PVFC brings it onto the
path (distal joint at -90 deg) with no human force, then the hand presses the slave on
the wall. experiments/pvfc_energy.yaml: one run, two releases from the same pose, a
30 N push and then a 7 N push, each caught at the end of the path and carried back
with PVFC off; PVFC keeps the locked kinetic energy each push gave, so the path speeds
are in the ratio sqrt(E_30 / E_7).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim.teleop.guidance_measure import (
    Q2_PATH,
    RELEASE_7,
    RELEASE_30,
    GuidanceRun,
    off_path_deg,
    outside,
    path_speed,
    time_to_catch_pose,
)

from ..conftest import ROOT

TOOL = ROOT / "experiments" / "tool_rendering.yaml"
PVFC = ROOT / "experiments" / "pvfc_energy.yaml"


class Run(GuidanceRun):
    """A guidance experiment's run, with the diagram's PVFC events."""

    def __init__(self, path):
        diagram = cosim.load(path)
        self.pvfc_events = [(float(e["at"]), float(e["value"]))
                            for e in diagram.doc.data.get("events") or []
                            if e.get("block") == "controller" and e.get("parameter") == "pvfc_on"]
        result = diagram.run()
        assert result.ok, result.error
        super().__init__(result, diagram.doc.data["blocks"]["controller"]["parameters"])


@pytest.fixture(scope="module")
def tool():
    return Run(TOOL)


@pytest.fixture(scope="module")
def pvfc():
    return Run(PVFC)


# ------------------------------------------------------------------ tool rendering

RAIL = (1.0, 7.3)        # region A: the hand slides the tip along the barrier
GUIDED = (7.3, 10.5)     # released, PVFC on
CONTACT = (14.5, 15.5)   # static contact with the wall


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
    assert 5.0 < ratio < 6.5, ratio                           # rho L_m / L_s = 5.68 (the paper: 5.6)
    assert outside(tool)[contact].max() == 0.0                # the wall is inside the region
    assert tool.coordination_error_deg() < 0.5


def test_tool_rendering_audit_passes(tool):
    assert tool.result.audit()["summary"]["passed"]


# ------------------------------------------------------------------ PVFC energy


RELEASES = (RELEASE_30, RELEASE_7)
PVFC_ON_AGAIN = 8.5            # while the hand holds the start pose before the 7 N push


def on_path_speed(run, window):
    """path_speed, asserting the slave is on the path (distal joint within 1 deg)."""
    assert off_path_deg(run, window) < 1.0
    return path_speed(run, window)


def test_pvfc_both_releases_start_from_the_same_state(pvfc):
    """The return leaves the device at rest at the start pose before the 7 N push:
    measured 0.003 deg and 7e-4 rad/s (the 30 N push starts from the initial state)."""
    i30, i7 = pvfc.at(RELEASE_30.push), pvfc.at(RELEASE_7.push)
    for name in ("master", "slave"):
        q = np.c_[pvfc.result[f"{name}.q[0]"], pvfc.result[f"{name}.q[1]"]]
        qd = np.c_[pvfc.result[f"{name}.qd[0]"], pvfc.result[f"{name}.qd[1]"]]
        dq = np.degrees(np.abs(q[i7] - q[i30])).max()
        assert dq < 0.05, (name, dq)
        assert np.abs(qd[i30]).max() < 1e-4, (name, qd[i30])
        assert np.abs(qd[i7]).max() < 5e-3, (name, qd[i7])
    # Held (not pushed) just before each push.
    for release in RELEASES:
        assert pvfc.result["human.grip"][pvfc.at(release.push) - 1] == 1.0


def test_pvfc_both_pushes_follow_the_path(pvfc):
    for release in RELEASES:
        w = pvfc.window(*release.path)
        assert np.all(pvfc.F_hand[w] == 0.0)
        end = pvfc.at(release.path[1])
        for q in (pvfc.q1, pvfc.q2):
            assert abs(math.degrees(q[end, 1] - Q2_PATH)) < 1.0
        assert pvfc.field_cosine(end) > 0.99
    assert pvfc.coordination_error_deg() < 0.5


def test_pvfc_the_harder_push_is_faster_in_the_ratio_the_energies_predict(pvfc):
    e30, e7 = (pvfc.kinetic_locked(pvfc.at(r.push_end + 0.01)) for r in RELEASES)
    v30, v7 = (on_path_speed(pvfc, r.path) for r in RELEASES)
    assert v30 > v7 > 0.0
    predicted = math.sqrt(e30 / e7)
    assert abs(v30 / v7 / predicted - 1.0) < 0.05, (v30, v7, e30, e7, predicted)
    # The energy each push gave is kept along the path (PVFC is passive, lossless here).
    for release, e in zip(RELEASES, (e30, e7)):
        energies = [pvfc.kinetic_locked(pvfc.at(t)) for t in np.arange(*release.path, 0.1)]
        assert np.ptp(energies) < 0.01 * e


def test_pvfc_the_softer_push_takes_longer_to_finish_the_path(pvfc):
    t30, t7 = (time_to_catch_pose(pvfc, r) for r in RELEASES)
    assert t7 > t30 > 0.0, (t30, t7)       # measured 1.288 s and 5.626 s
    # Each catch is at the arrival, within a few controller periods after it.
    for release, t in zip(RELEASES, (t30, t7)):
        assert 0.0 <= release.catch - (release.push_end + t) < 0.01, (release.catch, t)
    # The times are nearly in the inverse ratio of the path speeds (the pushes' own
    # 50 ms differ).
    v30, v7 = (on_path_speed(pvfc, r.path) for r in RELEASES)
    assert abs((t7 / t30) / (v30 / v7) - 1.0) < 0.05, (t30, t7, v30, v7)


def test_pvfc_is_switched_off_for_the_returns_and_the_audit_passes(pvfc):
    assert pvfc.controller["pvfc_on"] == 1
    assert pvfc.pvfc_events == [(RELEASE_30.catch, 0.0), (PVFC_ON_AGAIN, 1.0),
                                (RELEASE_7.catch, 0.0)]
    for release, back in ((RELEASE_30, RELEASE_7.push), (RELEASE_7, pvfc.t[-1])):
        # Carried by the hand with PVFC off, back near the start pose.
        assert np.linalg.norm(pvfc.F_hand[pvfc.window(release.catch + 0.1, release.catch + 2.0)],
                              axis=1).max() > 1.0
        assert abs(math.degrees(pvfc.q2[pvfc.at(back), 0] - (-0.8))) < 10.0
    audit = pvfc.result.audit()
    assert audit["summary"]["passed"]           # the passivity checks (3) and (4)
    for group in ("teleoperator", "controller"):
        assert audit["groups"][group]["checks"]["passivity"]["margin_J"] > 0.0
    # Both plants balance (the control bonds' coupling, the 500 Hz torques held over the
    # plant steps, is a warning: experiments/README.md). The hand bond cannot be
    # judged: the active human declares no energy of its own, so under Gauss-Seidel
    # its side is only the sampled meter, and the audit says so instead of passing it.
    hand = audit["bonds"]["hand"]["checks"]["coupling"]
    assert hand["status"] == "unverified" and "human.hand" in hand["evidence"]["blind"]
    for block in ("master", "slave"):
        assert audit["blocks"][block]["checks"]["balance"]["passed"]
