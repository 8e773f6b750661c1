"""The teleoperation testbed without the controller: master + human, slave + wall, PD coupling.

It runs from the CLI, the human and the wall swap in one --set, and the energy
bookkeeping of every bond and block says what physics says it must.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.cli import main

from ..conftest import ROOT

DIAGRAM = ROOT / "diagrams" / "teleop" / "pd_contact.yaml"


@pytest.fixture(scope="module")
def run():
    return cosim.load(DIAGRAM).run()


def test_it_runs_from_the_cli(tmp_path, capsys):
    assert main(["run", str(DIAGRAM), "--out", str(tmp_path / "out")]) == 0
    df = pd.read_parquet(tmp_path / "out" / "timeseries.parquet")
    assert df["time"].iloc[-1] == pytest.approx(6.0)
    assert "energy into wall.contact" in capsys.readouterr().out


def test_the_slave_reaches_the_wall_and_the_wall_only_pushes(run):
    assert run.ok
    penetration, force_y = run["wall.penetration"], run["wall.F[1]"]
    assert penetration.max() > 0.0                 # contact happened
    assert np.all(force_y <= 0.0)                  # normal (0, -1): pushing means F_y <= 0
    assert np.all(force_y[penetration <= 0] == 0.0)
    assert force_y.min() < -1.0                    # and it pushed for real


def test_bonds_conserve_energy_to_the_sampling_residual(run):
    e = run.port_energy
    for a, b in (("human.hand", "master.tip"), ("wall.contact", "slave.tip"),
                 ("coupling.master", "master.actuator"), ("coupling.slave", "slave.actuator")):
        through = max(abs(e[a]), abs(e[b]))
        assert through > 0
        assert abs(e[a] + e[b]) < 0.02 * through, (a, b, e[a], e[b])


def test_every_block_balances_its_own_energy(run):
    """Energy in through the ports = change of storage + dissipation (FMUs: exactly)."""
    e = run.port_energy
    for robot in ("master", "slave"):
        stored = run[f"{robot}.E_kinetic"]
        lost = run[f"{robot}.E_dissipated"]
        exact_in = run[f"{robot}.E_actuator"][-1] + run[f"{robot}.E_tip"][-1]
        assert abs(exact_in - (stored[-1] - stored[0] + lost[-1])) < 1e-9 * max(abs(exact_in), 1e-3)
        sampled_in = e[f"{robot}.actuator"] + e[f"{robot}.tip"]
        assert abs(sampled_in - exact_in) < 0.02 * max(abs(exact_in), 1e-3)
    coupling_in = e["coupling.master"] + e["coupling.slave"]
    coupling_kept = run["coupling.E_stored"][-1] + run["coupling.E_dissipated"][-1]
    assert abs(coupling_in - coupling_kept) < 0.05 * coupling_kept
    wall_kept = run["wall.E_stored"][-1] + run["wall.E_dissipated"][-1]
    assert abs(e["wall.contact"] - wall_kept) < 0.05 * wall_kept


def test_passive_elements_never_give_back_more_than_they_took(run):
    assert np.all(np.diff(run["wall.E_dissipated"]) >= 0)
    assert np.all(np.diff(run["coupling.E_dissipated"]) >= 0)
    assert run.port_energy["wall.contact"] > 0 and run.port_energy["coupling.master"] > 0


def test_the_force_sensing_delay_switches_on_during_contact(run):
    t = run.times
    filtered, delayed = run["f2_filter.y[1]"], run["f2_delay.y[1]"]
    before = t < 3.0 - 1e-9
    np.testing.assert_array_equal(delayed[before], filtered[before])
    lag = 70  # 0.035 s / 0.0005 s
    after = np.flatnonzero(t >= 3.0 + 0.035 - 1e-9)
    np.testing.assert_array_equal(delayed[after], filtered[after - lag])


@pytest.mark.slow
@pytest.mark.parametrize("part, signal", [
    ("diagrams/humans/passive_hand.yaml", "human.x_hand[1]"),
    ("diagrams/humans/impedance_spring_damper.yaml", "human.F[1]"),
    ("diagrams/humans/recorded_push.yaml", "human.F[1]"),
])
def test_the_human_swaps_with_one_set(part, signal, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(DIAGRAM), "--out", str(out), "--stop-time", "1.0",
                 "--set", f"blocks.human.use={ROOT / part}"]) == 0
    assert signal in pd.read_parquet(out / "timeseries.parquet").columns


@pytest.mark.slow
def test_the_wall_swaps_with_one_set():
    d = cosim.load(DIAGRAM, {"blocks.wall.use": str(ROOT / "diagrams/environments/"
                                                   "wall_hunt_crossley.yaml")})
    r = d.run(stop_time=4.0)
    assert r.ok and r["wall.penetration"].max() > 0 and np.all(r["wall.F[1]"] <= 0)
    free = cosim.load(DIAGRAM, {"blocks.wall.use": str(ROOT / "diagrams/environments/"
                                                       "free_space.yaml")}).run(stop_time=4.0)
    assert free.ok and free.port_energy["wall.contact"] == 0.0
