"""The paper's headline quantities on synthetic runs with known answers, and the schema's
``paper:`` section."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.errors import DiagramError
from cosim.teleop.paper_figures import KEYS, QUANTITIES, paper_figures, static_prediction
from cosim.teleop.paper_section import PAPER_SECTION

ROOT = Path(__file__).resolve().parents[2]
OSCILLATOR = ROOT / "diagrams" / "examples" / "oscillator.yaml"
DT = 1e-3
MASTER_MODEL = (0.0889, 0.0072, 0.0113, 0.14, 0.14)
SLAVE_MODEL = (3.74, 0.2095, 0.286, 0.38, 0.36)
PARAMETERS = {"rho": 15.0, "master_model": MASTER_MODEL, "slave_model": SLAVE_MODEL}


def synthetic(columns: dict | None = None, stop: float = 10.0) -> pd.DataFrame:
    """A steady contact from 1 s: slave tip force 50 N up at pose (0, pi/2), the human
    pushing 50 / 5.526 N, flywheels full, p = 1, qE = 0.1 deg; ``columns`` override."""
    t = np.round(np.arange(0.0, stop + DT / 2, DT), 9)
    touching = t >= 1.0
    data = {
        "time": t,
        "controller.qE[0]": np.full_like(t, math.radians(0.1)),
        "controller.qE[1]": np.full_like(t, -math.radians(0.05)),
        "controller.E_locked": np.full_like(t, 2.0),
        "controller.E_shape": np.full_like(t, 2.0),
        "controller.p": np.ones_like(t),
        "human.F[0]": np.zeros_like(t),
        "human.F[1]": np.where(touching, 50.0 / (15 * 0.14 / 0.38), 0.0),
        "wall.F[0]": np.zeros_like(t),
        "wall.F[1]": np.where(touching, -50.0, 0.0),
        "slave.q[0]": np.zeros_like(t),
        "slave.q[1]": np.full_like(t, math.pi / 2),
    }
    for name, make in (columns or {}).items():
        data[name] = make(t)
    return pd.DataFrame(data)


def test_every_quantity_is_documented_and_known_to_the_schema():
    assert KEYS == ("unstable_s", "locked_empty_s", "shape_empty_s", "p_off_s", "p_final_off_s",
                    "qE_max_deg",
                    "qE_final_deg", "force_ratio", "predicted_ratio", "discharged_J", "F_E_max_Nm")
    assert tuple(PAPER_SECTION["properties"]["claims"]["properties"]) == KEYS
    assert all(unit and len(definition) > 40 for _, unit, definition in QUANTITIES)


def test_a_steady_contact_is_stable_and_its_ratio_is_the_prediction():
    ours = paper_figures(synthetic(), parameters=PARAMETERS)
    assert ours["unstable_s"] == [] and ours["p_off_s"] == []
    assert ours["locked_empty_s"] is None and ours["shape_empty_s"] is None
    assert ours["basis"]["contact_start_s"] == 1.0
    assert ours["basis"]["contact_end_s"] == 10.0          # no grip recorded: end of run
    assert ours["basis"]["after_s"] == 2.0
    assert ours["qE_max_deg"] == pytest.approx([0.1, 0.05])
    assert ours["qE_final_deg"] == pytest.approx([0.1, 0.05])
    assert ours["force_ratio"] == pytest.approx(15 * 0.14 / 0.38)
    assert ours["predicted_ratio"] == pytest.approx(15 * 0.14 / 0.38)
    # the synthetic run has no controller inputs: only |F_E| cannot be computed
    assert ours["basis"]["unavailable"] == {
        "F_E_max_Nm": "the controller's inputs are not recorded",
        "discharged_J": "no energy inflow (the audit's tip port energies)"}


def test_an_oscillation_between_4_and_6_s_is_the_unstable_interval():
    def force(t):
        shake = np.where((t >= 4.0) & (t < 6.0), 10.0 * np.sin(2 * np.pi * 5.0 * t), 0.0)
        return np.where(t >= 1.0, -(50.0 + shake), 0.0)

    df = synthetic({"wall.F[1]": force})
    ours = paper_figures(df, parameters=PARAMETERS)
    (t0, t1), = ours["unstable_s"]
    window = 0.5
    assert abs(t0 - 4.0) <= window / 2 + 2 * DT and abs(t1 - 6.0) <= window / 2 + 2 * DT
    assert ours["basis"]["threshold_N"] == pytest.approx(5.0)    # 10 % of the 50 N median
    # the threshold's floor and fraction are parameters
    assert paper_figures(df, threshold_min_N=25.0)["unstable_s"] == []
    assert paper_figures(df, threshold_fraction=0.5)["unstable_s"] == []
    # a shorter window tracks the edges more closely
    (s0, s1), = paper_figures(df, window_s=0.1)["unstable_s"]
    assert abs(s0 - 4.0) <= 0.05 + 2 * DT and abs(s1 - 6.0) <= 0.05 + 2 * DT
    # the impact transient before `after` is not counted; from 4.5 s on, it is clipped
    (a, b), = paper_figures(df, after=4.5)["unstable_s"]
    assert a == pytest.approx(4.5) and abs(b - 6.0) <= window / 2 + 2 * DT


def test_two_bursts_closer_than_the_window_merge():
    def force(t):
        burst = ((t >= 4.0) & (t < 4.4)) | ((t >= 4.6) & (t < 5.0))
        return np.where(t >= 1.0, -(50.0 + np.where(burst, 8 * np.sin(60 * t), 0.0)), 0.0)

    assert len(paper_figures(synthetic({"wall.F[1]": force}))["unstable_s"]) == 1
    assert len(paper_figures(synthetic({"wall.F[1]": force}), window_s=0.05)["unstable_s"]) == 2


def test_a_flywheel_empties_when_it_first_holds_less_than_a_millijoule():
    # E_locked = 2 - 0.5 t J: below 1e-3 J from t = (2 - 1e-3) / 0.5 = 3.998 s
    draining = {"controller.E_locked": lambda t: np.maximum(2 - 0.5 * t, 0.0)}
    ours = paper_figures(synthetic(draining))
    assert 3.998 <= ours["locked_empty_s"] <= 3.998 + 1.5 * DT
    assert ours["shape_empty_s"] is None
    shape = {"controller.E_shape": lambda t: np.where(t >= 7.25, 0.0, 1.0)}
    assert paper_figures(synthetic(shape))["shape_empty_s"] == pytest.approx(7.25)
    assert paper_figures(synthetic(shape), empty_J=2.0)["shape_empty_s"] == 0.0


def test_p_off_on_a_known_interval():
    p = lambda t: np.where((t >= 5.0) & (t < 7.0), 0.0, 1.0)              # noqa: E731
    ours = paper_figures(synthetic({"controller.p": p}))
    (a, b), = ours["p_off_s"]
    assert a == pytest.approx(5.0) and b == pytest.approx(7.0 - DT)
    two = lambda t: np.where(((t >= 2) & (t < 3)) | (t >= 8), 0.2, 1.0)   # noqa: E731
    assert paper_figures(synthetic({"controller.p": two}))["p_off_s"] == [
        pytest.approx([2.0, 3.0 - DT]), pytest.approx([8.0, 10.0])]


def test_qE_after_the_impact_and_at_the_end_of_the_contact():
    def qE(t):
        base = np.where(t < 9.0, math.radians(0.3), math.radians(0.2))
        return np.where((t > 1.2) & (t < 1.3), math.radians(5.0), base)   # impact transient

    df = synthetic({"controller.qE[0]": qE,
                    "human.grip": lambda t: np.where(t >= 9.5, 0.0, 1.0)})
    ours = paper_figures(df, parameters=PARAMETERS)
    assert ours["basis"]["contact_end_s"] == 9.5
    assert ours["basis"]["contact_end_from"] == "human.grip < 0.5"
    assert ours["basis"]["final_window_s"] == [9.0, 9.5]
    assert ours["qE_max_deg"][0] == pytest.approx(0.3)
    assert ours["qE_final_deg"][0] == pytest.approx(0.2)
    assert paper_figures(df, after=1.0)["qE_max_deg"][0] == pytest.approx(5.0)
    # contact_end given: the final window ends there
    assert paper_figures(df, contact_end=8.0)["qE_final_deg"][0] == pytest.approx(0.3)


def test_static_prediction_against_the_hand_computed_value():
    # At q = (0, pi/2): J(l1, l2) = [[-l2, -l2], [l1, 0]]. With f1 = (0, 1):
    # rho J1^T f1 = (rho l1m, 0); J2^T f2 = -(rho l1m, 0) needs f2 = (0, -rho l1m / l1s).
    q = (0.0, math.pi / 2)
    assert static_prediction(q, (0.0, 1.0), 15.0, (0.14, 0.14), (0.38, 0.36)) == \
        pytest.approx(15 * 0.14 / 0.38)
    # With f1 = (1, 0): rho J1^T f1 = -rho l2m (1, 1); f2 = (-rho l2m / l2s, 0).
    assert static_prediction(q, (2.0, 0.0), 15.0, (0.14, 0.14), (0.38, 0.36)) == \
        pytest.approx(15 * 0.14 / 0.36)


def test_forces_and_links_found_through_the_run():
    df = synthetic().rename(columns={"human.F[0]": "hand.F[0]", "human.F[1]": "hand.F[1]",
                                     "wall.F[0]": "env.F[0]", "wall.F[1]": "env.F[1]",
                                     "slave.q[0]": "arm2.q[0]", "slave.q[1]": "arm2.q[1]"})
    port = lambda name, kind, sign, held, moving: {                     # noqa: E731
        "name": name, "block": name.split(".")[0], "kind": kind, "sign": sign,
        "held": held, "moving": moving}
    run = {
        "bonds": {"h": ["hand.hand", "arm1.tip"], "e": ["env.contact", "arm2.tip"],
                  "m": ["ctl.master", "arm1.actuator"], "s": ["ctl.slave", "arm2.actuator"]},
        "audit_spec": {"ports": [
            port("hand.hand", "LinearMechanicalPort", -1.0, [], ["hand.F[0]", "hand.F[1]"]),
            port("arm1.tip", "LinearMechanicalPort", 1.0, ["arm1.F[0]", "arm1.F[1]"], []),
            port("env.contact", "LinearMechanicalPort", -1.0, [], ["env.F[0]", "env.F[1]"]),
            port("arm2.tip", "LinearMechanicalPort", 1.0, ["arm2.F[0]", "arm2.F[1]"], []),
            port("arm1.actuator", "AngularMechanicalPort", 1.0, [], []),
            port("arm2.actuator", "AngularMechanicalPort", 1.0, [], [])],
            "groups": [{"name": "g", "weights": {"arm1.tip": 15.0}}]},
    }
    df = df.rename(columns=lambda c: c.replace("controller.", "ctl."))
    ours = paper_figures(df, "ctl", run=run,
                         robots={"master": {"l1": 0.14, "l2": 0.14},
                                 "slave": {"l1": 0.38, "l2": 0.36}})
    b = ours["basis"]
    assert b["master_force"] == ["hand.F[0]", "hand.F[1]"]
    assert b["slave_force"] == ["env.F[0]", "env.F[1]"] and b["slave_q"][0] == "arm2.q[0]"
    assert (b["rho"], b["rho_from"], b["links_from"]) == (15.0, "group weight",
                                                          "robot parameters")
    assert ours["predicted_ratio"] == pytest.approx(15 * 0.14 / 0.38)
    assert ours["force_ratio"] == pytest.approx(15 * 0.14 / 0.38)


def test_what_cannot_be_computed_says_why():
    df = synthetic().drop(columns=["controller.p", "human.F[0]", "human.F[1]"])
    ours = paper_figures(df)
    why = ours["basis"]["unavailable"]
    assert ours["p_off_s"] is None and "controller.p" in why["p_off_s"]
    assert ours["force_ratio"] is None and "human.F[0]" in why["force_ratio"]
    free = synthetic({"wall.F[1]": lambda t: np.zeros_like(t)})
    ours = paper_figures(free)
    assert ours["unstable_s"] is None and "no contact" in ours["basis"]["unavailable"][
        "unstable_s"]
    assert ours["locked_empty_s"] is None and "locked_empty_s" not in ours["basis"][
        "unavailable"]
    no_model = paper_figures(synthetic())          # no rho, no links
    assert no_model["force_ratio"] is not None and no_model["predicted_ratio"] is None
    assert "rho unknown" in no_model["basis"]["unavailable"]["predicted_ratio"]


# ---------------------------------------------------------------------------- schema

def _diagram(paper: str) -> str:
    return f"include: {OSCILLATOR}\n{paper}\n"


def test_the_schema_accepts_a_paper_section():
    diagram = cosim.loads(_diagram("""paper:
  figure: Fig. 7
  contact_end: 9.5
  after: 2.5
  threshold_min_N: 3
  claims:
    unstable_s: "3.5-6.5 s"
    locked_empty_s: 6.5
    p_off_s: never
    qE_max_deg: [0.2, 0.5]
    shape_empty_s: null
    force_ratio: 6.4
    predicted_ratio: 5.6
    qE_final_deg: 0.5
"""))
    assert diagram.doc.data["paper"]["claims"]["force_ratio"] == 6.4
    cosim.loads(_diagram("paper: {claims: {unstable_s: [[3.5, 6.5], [7, 8]]}}"))


@pytest.mark.parametrize("paper, message, hint", [
    ("paper: {claims: {qe_max_deg: 0.5}}", "unknown key 'qe_max_deg'", "qE_max_deg"),
    ("paper: {claims: {force_ration: 6.4}}", "unknown key 'force_ration'", "force_ratio"),
    ("paper: {figur: Fig. 7}", "unknown key 'figur'", "figure"),
    ("paper: {claims: {unstable_s: {from: 3.5}}}", "claim unstable_s", "[lo, hi]"),
    ("paper: {after: soon}", "expected", None),
])
def test_the_schema_locates_a_bad_paper_section(paper, message, hint):
    with pytest.raises(DiagramError) as caught:
        cosim.loads(_diagram(paper))
    text = str(caught.value)
    assert "<string>:" in text and "paper" in text and message in text
    if hint:
        assert hint in text


def test_the_discharged_energy_is_the_lowest_inflow_and_needs_the_inflow():
    df = synthetic()
    t = np.asarray(df["time"])
    inflow = -2.0 * np.sin(np.pi * t / t[-1])      # gives 2 J away, then takes it back
    ours = paper_figures(df, parameters=PARAMETERS, inflow=inflow)
    assert ours["discharged_J"] == pytest.approx(2.0, rel=1e-3)
    assert paper_figures(df, parameters=PARAMETERS, inflow=np.abs(inflow))["discharged_J"] == 0.0
    alone = paper_figures(df, parameters=PARAMETERS)
    assert alone["discharged_J"] is None and "inflow" in alone["basis"]["unavailable"]["discharged_J"]
