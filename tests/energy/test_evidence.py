"""Every verdict carries its evidence: passed, failed, or unverified where it is blind.

The three cases of a pass that could not have seen a failure: a swapped part
whose energy the audit cannot see (1), a timed event's work booked as energy the
coupling created (2), a group with nothing crossing its boundary (3); and the
energy declarations an FMU carries in its own model description.
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

import cosim
from cosim.cli import main
from tests.conftest import ROOT
from tests.support import without_energy_annotation

WALL_FMU_PART = ROOT / "diagrams" / "environments" / "wall_fmu.yaml"
NATIVE_WALL_PART = ROOT / "diagrams" / "environments" / "wall_kelvin_voigt.yaml"


# ------------------------------------------------------------------ 1. a swapped part

def arm_into_wall(wall: str) -> str:
    """The slave arm FMU swung into a wall under Gauss-Seidel: 0.3 s at 0.5 ms."""
    return f"""
time: {{start: 0.0, stop: 0.3, step: 0.0005}}
blocks:
  slave:
    use: {ROOT / "diagrams" / "robots" / "lee_li_slave.yaml"}
    parameters: {{q0_1: 0.3, q0_2: 1.2, qd0_1: 0.8, qd0_2: 0.0}}
  wall: {wall}
bonds:
  - {{between: [wall.contact, slave.tip], name: contact}}
connections:
  - {{from: slave.p, to: wall.p}}
"""


@pytest.fixture(scope="module")
def bare_wall(tmp_path_factory):
    """The wall FMU without its energy annotation."""
    return without_energy_annotation(ROOT / "fmus" / "wall", tmp_path_factory.mktemp("wall"))


def contact(wall: str, overrides=None, with_result=False):
    """The contact bond's audit entry (and the run, ``with_result``)."""
    result = cosim.loads(arm_into_wall(wall), overrides=overrides).run(engine="python")
    assert result.status == "ok", result.error
    assert np.max(result["wall.penetration"]) > 1e-4   # the arm hits the wall
    bond = result.audit()["bonds"]["contact"]
    return (bond, result) if with_result else bond


@pytest.fixture(scope="module")
def native_contact():
    return contact(f"{{use: {NATIVE_WALL_PART}}}", with_result=True)


def test_the_native_wall_reveals_the_energy_its_held_force_creates(native_contact):
    bond, result = native_contact
    check = bond["checks"]["coupling"]
    assert check["evidence"]["impedance"] == {"port": "wall.contact", "view": "balance"}
    assert check["evidence"]["admittance"] == {"port": "slave.tip", "view": "exact"}
    assert check["evidence"]["blind"] is None
    # The force held half a step late is a negative damping k h / 2: it creates
    # (k h / 2) integral v_n^2 dt over the contact (the wall's normal is -y; its
    # damping and the entry and exit samples make the rest).
    h, k = 0.0005, 3.3e4
    inside = result["wall.penetration"] > 0
    closed_form = k * h / 2 * float(np.sum(result["slave.v[1]"][inside] ** 2)) * h
    assert check["created_J"] == pytest.approx(closed_form, rel=0.15)
    assert check["created_J"] > 0.01 * bond["net_J"]
    assert check["status"] == "failed" and not check["passed"]


@pytest.mark.parametrize("how", ["annotation", "yaml stored and dissipated"])
def test_the_swapped_wall_fmu_gives_the_native_verdict(native_contact, bare_wall, how):
    """The FMU's energy comes from its own model description, or, for an FMU without
    one, from a YAML part that declares stored and dissipated energy (a one-port that
    says where all its energy goes is a passive one-port)."""
    if how == "annotation":
        swapped = contact(f"{{use: {WALL_FMU_PART}}}")
    else:
        swapped = contact(f"{{use: {WALL_FMU_PART}, fmu: {bare_wall}}}")
    assert swapped["sides"]["impedance"]["view"] == "balance"
    mine, native = swapped["checks"]["coupling"], native_contact[0]["checks"]["coupling"]
    assert mine["status"] == native["status"] == "failed"
    assert mine["created_J"] == pytest.approx(native["created_J"], rel=1e-9)


def test_a_wall_fmu_the_audit_cannot_see_into_is_unverified_not_passed(bare_wall):
    """Without energy metadata the wall is metered: under Gauss-Seidel the two sampled
    meters agree by summation by parts and the figure is the arm's trapezoid error,
    a few microjoules, whatever the hold created. That is no pass."""
    bond = contact(f"{{fmu: {bare_wall}, vectors: {{p: [p_x, p_y], v: [v_x, v_y], "
                   "F: [F_x, F_y]}, ports: {contact: {kind: LinearMechanicalPort, "
                   "effort: F, flow: v}}}")
    check = bond["checks"]["coupling"]
    assert bond["sides"]["impedance"]["view"] == "meter"
    assert abs(check["created_J"]) < 1e-3 * bond["net_J"]   # blind: nearly nothing
    assert check["status"] == "unverified" and not check["passed"]
    assert "wall.contact" in check["evidence"]["blind"]
    assert "passive one-port" in check["evidence"]["blind"]      # the cure


def test_a_metered_side_is_unverified_under_jacobi_too(bare_wall):
    """Under Jacobi the sampled meters do not telescope, but a metered side's figure is
    still no measurement of what the block received: no verdict."""
    bond = contact(f"{{fmu: {bare_wall}, vectors: {{p: [p_x, p_y], v: [v_x, v_y], "
                   "F: [F_x, F_y]}, ports: {contact: {kind: LinearMechanicalPort, "
                   "effort: F, flow: v}}}", overrides={"algorithm": "jacobi"})
    check = bond["checks"]["coupling"]
    assert check["evidence"]["algorithm"] == "jacobi"
    assert check["status"] == "unverified" and "wrong even in sign" in check["evidence"]["blind"]


# ------------------------------------------------------------------ 2. an event's work

K_BEFORE, K_AFTER, T_EVENT = 400.0, 700.0, 2.5


def spring_with_event(msd_path, event: bool):
    """The msd FMU (a pure mass) bonded to a native spring-damper whose k an event
    raises at 2.5 s."""
    events = (f"events:\n  - {{at: {T_EVENT}, block: spring, parameter: k, "
              f"value: {K_AFTER}}}\n") if event else ""
    text = f"""
time: {{start: 0.0, stop: 5.0, step: 0.0005}}
blocks:
  plant:
    fmu: {msd_path}
    parameters: {{m: 1.0, k: 0.0, c: 0.0, x0: 0.0, v0: 0.5}}
    ports: {{flange: {{kind: LinearMechanicalPort, effort: F, flow: v}}}}
  spring:
    type: SpringDamper
    parameters: {{k: {K_BEFORE}, c: 0.2}}
bonds:
  - {{between: [plant.flange, spring.flange], name: b}}
audit:
  groups:
    spring: {{blocks: [spring]}}
{events}"""
    result = cosim.loads(text).run(engine="python")
    assert result.status == "ok", result.error
    return result


def test_a_parameter_event_does_work_on_its_block_not_through_the_bond(msd_path):
    with_event, without = (spring_with_event(msd_path, e) for e in (True, False))
    audit = with_event.audit()
    # The spring's elongation, integrated here from the velocity it held over each
    # step, and the closed form of the work: (k_after - k_before) s^2 / 2.
    v_held, h = with_event["spring.v"], 0.0005
    row = int(np.flatnonzero(np.isclose(with_event.times, T_EVENT))[0])
    s = float(np.sum(v_held[:row]) * h)
    work = 0.5 * (K_AFTER - K_BEFORE) * s * s
    (event,) = audit["events"]
    assert event["event"] == "spring.k" and event["time_s"] == pytest.approx(T_EVENT)
    assert event["work_J"] == pytest.approx(work, rel=1e-9)
    assert event["stored_after_J"] - event["stored_before_J"] == pytest.approx(work, rel=1e-12)
    block = audit["blocks"]["spring"]
    assert block["event_work_J"] == pytest.approx(work, rel=1e-12)
    assert block["checks"]["balance"]["status"] == "passed"
    assert block["checks"]["balance"]["evidence"]["events"] == ["spring.k"]
    # The bond's created energy is the coupling's alone: of the size it has without the
    # event, not the event's work. Booked the old way (the spring's storage change
    # taken as what its port delivered) it would be larger by exactly that work.
    created = audit["bonds"]["b"]["residual_J"]
    baseline = without.audit()["bonds"]["b"]["residual_J"]
    assert abs(created) < 0.1 * work and abs(baseline) < 0.1 * work
    assert audit["bonds"]["b"]["checks"]["coupling"]["status"] == "passed"
    # The group's supply includes the event's work: the spring gives back more than it
    # held at the start, and stays passive counting what the event put in.
    group = audit["groups"]["spring"]
    assert group["event_work_J"] == pytest.approx(work, rel=1e-12)
    assert group["checks"]["passivity"]["status"] == "passed"
    assert group["checks"]["passivity"]["evidence"]["events"] == ["spring.k"]


def test_event_work_is_the_same_in_both_loops_and_in_run_json(msd_path, tmp_path):
    python = spring_with_event(msd_path, True)
    text = python.run_info()
    assert text["events"] == python.audit()["events"]
    diagram = tmp_path / "d.yaml"
    diagram.write_text(json.dumps(python.resolved))
    compiled = cosim.load(tmp_path / "d.yaml").run(engine="compiled")
    assert compiled.engine == "compiled"
    assert compiled.events == python.events


# ------------------------------------------------------------------ 3. a closed group

def test_a_closed_group_is_unverified_and_says_why(tmp_path):
    result = cosim.loads("""
time: {start: 0, stop: 0.5, step: 0.001}
blocks:
  mass: {type: Mass, parameters: {m: 1.0, v0: 1.0}}
  spring: {type: SpringDamper, parameters: {k: 400.0, c: 0.5}}
bonds:
  - {between: [mass.flange, spring.flange], name: b}
audit:
  groups:
    closed: {blocks: [mass, spring]}
""").run(engine="python")
    audit = result.audit()
    check = audit["groups"]["closed"]["checks"]["passivity"]
    assert check["status"] == "unverified" and not check["passed"]
    assert check["evidence"]["boundary"] == []
    assert "no boundary port" in check["blind"]
    summary = audit["summary"]
    assert summary["passed"] and not summary["strict_passed"]   # nothing failed, not proven
    assert summary["unverified"] == ["closed.passivity"]
    assert summary["counts"] == {"passed": 3, "failed": 0, "unverified": 1}


def test_strict_fails_on_an_unverified_check_and_the_summary_counts_it(tmp_path, capsys):
    diagram = tmp_path / "closed.yaml"
    diagram.write_text(textwrap.dedent("""\
        time: {start: 0, stop: 0.2, step: 0.0002}
        blocks:
          mass: {type: Mass, parameters: {m: 1.0, v0: 1.0}}
          spring: {type: SpringDamper, parameters: {k: 400.0}}
        bonds:
          - {between: [mass.flange, spring.flange], name: b}
        audit:
          groups:
            closed: {blocks: [mass, spring]}
        """))
    out = tmp_path / "run"
    assert main(["run", str(diagram), "--out", str(out), "--no-report"]) == 0
    text = capsys.readouterr().out
    assert "check closed.passivity  UNVERIFIED" in text
    assert "checks: 3 passed, 0 failed, 1 unverified" in text
    assert "warning: group closed: the passivity check is unverified: group closed has no " \
           "boundary port" in text
    assert main(["audit", str(out)]) == 0
    assert main(["audit", str(out), "--strict"]) == 1
    assert main(["report", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "| closed | passivity | UNVERIFIED |" in report
    assert "unverified" in (out / "report.html").read_text()


# ------------------------------------------------------- energy metadata in the FMU

def test_an_fmu_brings_its_energy_and_ports_without_yaml(msd_path):
    """The msd FMU's model description declares its storage, dissipation, its flange
    and the flange's exact integral: a diagram that names only the FMU gets them."""
    result = cosim.loads(f"""
time: {{start: 0, stop: 1.0, step: 0.001}}
blocks:
  plant: {{fmu: {msd_path}, parameters: {{m: 1.0, k: 100.0, c: 0.5, x0: 0.1}}}}
""").run(engine="python")
    audit = result.audit()
    assert audit["ports"]["plant.flange"]["view"] == "exact"
    balance = audit["blocks"]["plant"]
    assert balance["checks"]["balance"]["status"] == "passed"
    # an independent figure: the energy the FMU says it dissipated against c v^2 dt
    v = result["plant.v"]
    assert balance["dissipated_J"] == pytest.approx(
        0.5 * float(np.sum((v[:-1] ** 2 + v[1:] ** 2) / 2) * 0.001), rel=1e-3)


@pytest.mark.parametrize("yaml, path, says", [
    ("energy: {stored: E_port}", "blocks.plant.energy.stored", "declares 'E_stored'"),
    ("ports: {flange: {kind: LinearMechanicalPort, effort: F, flow: v, energy: a}}",
     "blocks.plant.ports.flange.energy", "declares 'E_port'"),
    ("ports: {flange: {kind: AngularMechanicalPort, effort: F, flow: v}}",
     "blocks.plant.ports.flange.kind", "declares 'LinearMechanicalPort'"),
    ("ports: {flange: {kind: LinearMechanicalPort, effort: F, flow: x}}",
     "blocks.plant.ports.flange", "with effort ['F'] and flow ['v']"),
])
def test_yaml_that_contradicts_the_fmu_is_a_located_error(tmp_path, msd_path, yaml, path,
                                                          says):
    diagram = tmp_path / "d.yaml"
    diagram.write_text(textwrap.dedent(f"""\
        time: {{start: 0, stop: 0.01, step: 0.001}}
        blocks:
          plant:
            fmu: {msd_path}
            {yaml}
        """))
    with pytest.raises(cosim.DiagramError) as info:
        cosim.load(diagram).validate()
    (problem,) = info.value.problems
    assert ".".join(str(p) for p in problem.path) == path
    assert problem.location.file == str(diagram) and problem.location.line == 5
    assert "model description" in str(problem) or "declares" in str(problem)
    assert says in str(problem)
