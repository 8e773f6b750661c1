"""SSP in and out: an exported diagram runs again from its archive, bit for bit."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.errors import DiagramError
from cosim.export.ssp import export_ssp

from ..conftest import ROOT
from .arm_wall import arm_wall

MSD = ROOT / "fmus" / "msd"
CHAIN = f"""
description: two msd FMUs, A drives B through its force input
time: {{start: 0.0, stop: 1.0, step: 0.001}}
algorithm: jacobi
blocks:
  A: {{fmu: {MSD}, parameters: {{m: 1.0, k: 100, c: 0.5, x0: 0.1}}}}
  B: {{fmu: {MSD}, parameters: {{k: 50.0, c: 0.2}}}}
connections:
  - {{from: A.x, to: B.F, check_units: false, gain: 2.0}}
"""


@pytest.fixture
def chain(tmp_path) -> Path:
    path = tmp_path / "chain.yaml"
    path.write_text(CHAIN)
    return path


def same(a, b) -> bool:
    return a.columns == b.columns and all(np.array_equal(a[c], b[c]) for c in a.columns)


def test_an_exported_diagram_runs_the_same_bits_from_its_archive(chain, tmp_path):
    written = export_ssp(cosim.load(chain), tmp_path / "chain.ssp")
    assert written.components == ["A", "B"] and not written.left_out
    with zipfile.ZipFile(written.path) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/A.fmu",
                                         "resources/B.fmu"]
        ssd = zf.read("SystemStructure.ssd").decode()
    assert 'factor="2.0"' in ssd and '<ssc:Unit name="m/s">' in ssd
    assert '<ssv:Real value="100.0" />' in ssd          # the FMU's type, not YAML's int
    original, again = cosim.load(chain).run(), cosim.load(written.path).run()
    assert original.ok and again.ok and same(original, again)


def test_an_ssp_included_in_yaml_takes_native_blocks_and_ports(chain, tmp_path):
    export_ssp(cosim.load(chain), tmp_path / "chain.ssp")
    top = tmp_path / "top.yaml"
    top.write_text("""
include: chain.ssp
blocks:
  A:
    ports: {flange: {kind: LinearMechanicalPort, effort: F, flow: v, energy: E_port}}
  wall: {type: SpringDamper, parameters: {k: 200.0}}
bonds:
  - {between: [wall.flange, A.flange], name: wall_bond}
""")
    result = cosim.load(top).run()
    assert result.ok
    bond = result.audit()["bonds"]["wall_bond"]
    assert bond["sides"]["admittance"]["port"] == "A.flange"
    chain_only = cosim.load(chain).run()
    assert not np.array_equal(result["A.x"], chain_only["A.x"])   # the wall pushes A


def test_a_diagram_with_native_blocks_is_refused_unless_partial(chain, tmp_path):
    mixed = tmp_path / "mixed.yaml"
    mixed.write_text(CHAIN.replace("connections:", "  g: {type: Gain}\nconnections:")
                     + "  - {from: B.x, to: g.u, check_units: false}\n")
    with pytest.raises(DiagramError, match="block 'g' is a native Gain block") as err:
        export_ssp(cosim.load(mixed), tmp_path / "mixed.ssp")
    assert "--partial" in str(err.value)
    assert not (tmp_path / "mixed.ssp").exists()
    written = export_ssp(cosim.load(mixed), tmp_path / "mixed.ssp", partial=True)
    assert written.left_out == ["g (Gain: native blocks cannot travel in an SSP)"]
    assert written.dropped == ["B.x -> g.u"]
    assert cosim.load(written.path).run().ok


def test_the_cli_exports_and_runs_an_archive(chain, tmp_path, capsys):
    assert main(["export", str(chain), "--ssp", str(tmp_path / "c.ssp")]) == 0
    assert "2 FMU component(s) (A, B)" in capsys.readouterr().out
    assert main(["run", str(tmp_path / "c.ssp"), "--out", str(tmp_path / "run"),
                 "--no-report"]) == 0
    assert (tmp_path / "run" / "run.json").is_file()


SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="{version}" name="hand"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="s">
"""


def write_ssp(tmp_path: Path, body: str, version: str = "1.0", extra: dict | None = None):
    from cosim.fmu.build import resolve_fmu
    path = tmp_path / "hand.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_HEAD.format(version=version) + body)
        zf.write(resolve_fmu(MSD), "resources/msd.fmu")
        for name, text in (extra or {}).items():
            zf.writestr(name, text)
    return path


def test_ssp_2_with_an_ssv_file_and_the_step_given_by_the_user(tmp_path):
    path = write_ssp(tmp_path, """    <ssd:Elements>
      <ssd:Component name="A" source="resources/msd.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/a.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
""", version="2.0", extra={"resources/a.ssv": """<?xml version="1.0"?>
<ssv:ParameterSet version="2.0" name="a"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="x0"><ssv:Real value="0.25"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""})
    with pytest.raises(DiagramError, match="hand.ssp!SystemStructure.ssd:15:.*time.*step"):
        cosim.load(path)                                   # SSP has no step
    result = cosim.load(path, {"time.step": 0.001}).run()
    assert result.ok and result["A.x"][0] == 0.25


def test_what_cosim_cannot_run_is_located_in_the_ssd(tmp_path):
    path = write_ssp(tmp_path, """    <ssd:Connectors>
      <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
    </ssd:Connectors>
    <ssd:Elements>
      <ssd:Component name="A" source="resources/msd.fmu"/>
      <ssd:System name="inner"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startConnector="u" endElement="A" endConnector="F"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
""")
    with pytest.raises(DiagramError) as err:
        cosim.load(path)
    text = str(err.value)
    for line, what in ((7, "connectors of the system itself"), (12, "a nested system"),
                       (15, "a connection with a connector of the system")):
        assert f"SystemStructure.ssd:{line}:" in text and what in text, (line, text)


def test_osp_files_read_back_with_their_bond_and_give_the_same_bits(tmp_path):
    """cosim's OSP-IS export of the arm swung into the wall, read as a diagram: the
    tip's variable groups are power ports again and their group connection a bond."""
    from cosim.export.osp import export_osp
    text = arm_wall(0.4)
    (tmp_path / "arm.yaml").write_text(text)
    original = cosim.load(tmp_path / "arm.yaml")
    export_osp(original, tmp_path / "osp")
    structure = tmp_path / "osp" / "OspSystemStructure.xml"
    with pytest.raises(DiagramError, match="time.stop="):
        cosim.load(structure)                             # OSP-IS has no stop time
    again = cosim.load(structure, {"time.stop": 0.4})
    assert [b.ports for b in again.bonds] == [("wall.contact", "slave.tip")]
    a, b = original.run(), again.run()
    assert b.algorithm == "jacobi-plain"
    for mine, theirs in (("slave.p[1]", "slave.p_y"), ("wall.F[1]", "wall.F_y")):
        assert np.array_equal(a[mine], b[theirs])


def test_an_osp_export_never_writes_outside_its_folder(tmp_path):
    """OSP-IS names the FMU file after its modelName: one that is a path is refused,
    located at the block's fmu, and nothing is written anywhere."""
    from cosim.export.osp import export_osp
    source = tmp_path / "src" / "msd"
    shutil.copytree(ROOT / "fmus" / "msd", source)
    description = source / "modelDescription.xml"
    description.write_text(description.read_text().replace('modelName="msd"',
                                                           'modelName="../../../X"', 1))
    diagram = cosim.loads(f"""
time: {{start: 0, stop: 0.01, step: 0.001}}
blocks:
  plant: {{fmu: {source}}}
""")
    out = tmp_path / "a" / "b" / "c" / "osp"
    with pytest.raises(cosim.DiagramError) as info:
        export_osp(diagram, out)
    (problem,) = info.value.problems
    assert problem.path == ("blocks", "plant", "fmu") and "not a plain file name" in str(problem)
    assert not (tmp_path / "X.fmu").exists() and not (tmp_path / "a" / "X.fmu").exists()
    assert not list(tmp_path.rglob("X*"))


def test_two_components_or_simulators_of_one_name_are_an_error_not_a_drop(tmp_path):
    path = write_ssp(tmp_path, """    <ssd:Elements>
      <ssd:Component name="A" source="resources/msd.fmu"/>
      <ssd:Component name="A" source="resources/msd.fmu"/>
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
""")
    with pytest.raises(DiagramError, match=r"SystemStructure.ssd:9:.*a second component "
                                           r"named 'A' \(the first is at line 8\)"):
        cosim.load(path, {"time.step": 0.001, "time.stop": 0.1})
    from cosim.export.osp import export_osp
    (tmp_path / "arm.yaml").write_text(arm_wall(0.4))
    export_osp(cosim.load(tmp_path / "arm.yaml"), tmp_path / "osp")
    structure = tmp_path / "osp" / "OspSystemStructure.xml"
    text = structure.read_text()
    first = text.index("<Simulator ")
    simulator = text[first:text.index("</Simulator>", first) + len("</Simulator>")]
    structure.write_text(text.replace(simulator, simulator + "\n" + simulator, 1))
    with pytest.raises(DiagramError, match="a second simulator named"):
        cosim.load(structure, {"time.stop": 0.4})
