"""Our SSP export runs in the peers: ecos and libcosim give cosim's trajectories.

Both peers step every FMU with the inputs of the last communication point
(Jacobi), so the diagram says ``algorithm: jacobi``; the FMUs have no direct
feedthrough, where cosim's ``jacobi`` (which settles feedthrough at each point, as
OMSimulator does) and the peers' plain Jacobi agree. The peers are the ``peers``
extra (``pip install libcosimpy ecospy``; ecospy needs ``apt-get install
libtbb12``); a missing one skips its test and says what to install.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import cosim
from cosim.export.ssp import export_ssp

from ..conftest import ROOT
from .arm_wall import arm_wall

sys.path.insert(0, str(ROOT / "experiments" / "benchmarks"))
import peers  # noqa: E402

MSD = ROOT / "fmus" / "msd"
STEP, N = 0.001, 1000
CHAIN = f"""
time: {{start: 0.0, stop: {STEP * N}, step: {STEP}}}
algorithm: jacobi
blocks:
  A: {{fmu: {MSD}, parameters: {{m: 1.0, k: 100.0, c: 0.5, x0: 0.1, v0: 0.0}}}}
  B: {{fmu: {MSD}, parameters: {{m: 1.0, k: 50.0, c: 0.2, x0: 0.0, v0: 0.0}}}}
connections:
  - {{from: A.x, to: B.F, check_units: false, gain: 2.0}}
"""
OUTPUTS = ("A.x", "A.v", "B.x", "B.v")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp")
    (folder / "chain.yaml").write_text(CHAIN)
    diagram = cosim.load(folder / "chain.yaml")
    written = export_ssp(diagram, folder / "chain.ssp")
    ours = diagram.run()
    assert ours.ok
    return written.path, ours


def compare(run, ours) -> None:
    assert run.outputs["time"].size == N + 1
    for name in OUTPUTS:
        np.testing.assert_allclose(run.outputs[name], ours[name], rtol=0, atol=1e-12,
                                   err_msg=name)


@pytest.mark.parametrize("runner, needs", [
    (peers.run_ssp_ecos, "pip install ecospy, and apt-get install libtbb12"),
    (peers.run_ssp_libcosim, "pip install libcosimpy")])
def test_an_exported_ssp_runs_in_the_peer_as_in_cosim(exported, runner, needs):
    path, ours = exported
    try:
        run = runner(path, STEP, N, OUTPUTS)
    except ImportError as exc:
        pytest.skip(f"peer not installed ({needs}): {exc}")
    compare(run, ours)


def test_the_osp_files_make_libcosim_run_our_bond_as_a_power_bond(tmp_path):
    """The arm swung into the wall: the tip bond becomes a VariableGroupConnection of
    two LinearMechanicalPorts; the wall's force has direct feedthrough, so the peer's
    plain Jacobi is matched by algorithm: jacobi-plain (cosim's jacobi would settle the
    force on the new tip velocity at each point and differ)."""
    from cosim.export.osp import export_osp
    (tmp_path / "arm_wall.yaml").write_text(arm_wall(1.0))
    diagram = cosim.load(tmp_path / "arm_wall.yaml")
    export_osp(diagram, tmp_path / "osp")
    structure = (tmp_path / "osp" / "OspSystemStructure.xml").read_text()
    assert "<VariableGroupConnection>" in structure
    assert (tmp_path / "osp" / "wall_OspModelDescription.xml").is_file()
    ours = diagram.run()
    assert ours.ok and ours["wall.penetration"].max() > 1e-3        # in contact
    names = ("slave.p_x", "slave.p_y", "wall.F_y", "slave.v_y")
    try:
        run = peers.run_osp_libcosim(tmp_path / "osp", 0.0005, 2000, names)
    except ImportError as exc:
        pytest.skip(f"peer not installed (pip install libcosimpy): {exc}")
    for name, column in zip(names, ("slave.p[0]", "slave.p[1]", "wall.F[1]", "slave.v[1]")):
        scale = max(1.0, float(np.max(np.abs(ours[column]))))   # 236 N of wall force
        np.testing.assert_allclose(run.outputs[name], ours[column], rtol=0,
                                   atol=1e-12 * scale, err_msg=name)
    settled = cosim.load(tmp_path / "arm_wall.yaml", {"algorithm": "jacobi"}).run()
    assert np.max(np.abs(settled["wall.F[1]"] - ours["wall.F[1]"])) > 1e-3
