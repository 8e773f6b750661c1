"""Every user mistake in a diagram is a located ``cosim.DiagramError`` before anything runs.

Each test writes a small diagram into ``tmp_path`` (so the line numbers are
known exactly), loads and validates it, and checks that the error names the
file, the line of the offending key or value, the dotted YAML path and the
fix (a suggestion such as "did you mean 'k'?").
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

import cosim
from cosim import Block, DiagramError, Parameter, PowerPortDecl, Signal
from cosim.blocks.registry import BLOCK_TYPES
from cosim.errors import Problem, format_path

REPO = Path(__file__).resolve().parents[2]
MSD = REPO / "fmus" / "msd"  # source FMU: F (input, N); x [m], v [m/s], a, E_stored ... outputs


# FMUs are built into the session's cache (tests/conftest.py), never into ~/.cache.
# --------------------------------------------------------------------------- fixtures

class Flywheel(Block):
    """A rotational impedance (torque out, speed in), to bond against a linear port."""

    type_name = "TestFlywheel"
    parameters = (Parameter("J", 1.0, "kg.m2"),)
    inputs = (Signal("w", unit="rad/s", default=0.0),)
    outputs = (Signal("tau", unit="N.m"),)
    power_ports = (PowerPortDecl("shaft", "AngularMechanicalPort", effort="tau", flow="w"),)

    @staticmethod
    def output(t, u, x, p, y):
        y[0] = 0.0

    @staticmethod
    def update(t, h, u, x, p):
        pass


@pytest.fixture
def flywheel(monkeypatch):
    """Register :class:`Flywheel` for one test only."""
    monkeypatch.setitem(BLOCK_TYPES, Flywheel.type_name, Flywheel)
    return Flywheel.type_name


# --------------------------------------------------------------------------- helpers

def write(tmp_path: Path, text: str, name: str = "diagram.yaml") -> Path:
    """Write dedented YAML; its first line is line 1."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def error_of(path: Path, overrides: dict | None = None) -> DiagramError:
    """The DiagramError that loading and validating ``path`` raises."""
    with pytest.raises(DiagramError) as info:
        cosim.load(path, overrides=overrides).validate()
    return info.value


def problem_at(err: DiagramError, yaml_path: str) -> Problem:
    """The (first) problem located at the dotted YAML path."""
    found = [p for p in err.problems if format_path(p.path) == yaml_path]
    assert found, f"no problem at {yaml_path!r} in:\n{err}"
    return found[0]


def check(err: DiagramError, file: Path | str, line: int, yaml_path: str | None,
          *expected: str) -> Problem:
    """Assert a problem names ``file:line``, ``yaml_path`` and every ``expected`` text.

    The checks are made on the structured :class:`Problem` and on the text
    the user reads (``str(err)``).
    """
    if yaml_path is None:
        assert len(err.problems) == 1, str(err)
        p = err.problems[0]
    else:
        p = problem_at(err, yaml_path)
    text = str(err)
    assert p.location is not None, text
    assert p.location.file == str(file), text
    assert p.location.line == line, text
    assert str(p) in text
    assert f"{file}:{line}:" in str(p), text
    if yaml_path is not None:
        assert f"{yaml_path}: " in str(p), text
    for piece in expected:
        assert piece in str(p), f"{piece!r} not in {str(p)!r}"
    return p


def check_override(err: DiagramError, item: str, yaml_path: str, *expected: str) -> Problem:
    """Assert a problem is located at the ``--set`` override ``item``."""
    p = problem_at(err, yaml_path)
    assert p.location is not None and p.location.file.startswith("--set"), str(err)
    assert str(p).startswith(f"--set {item}: {yaml_path}: "), str(p)
    for piece in expected:
        assert piece in str(p), f"{piece!r} not in {str(p)!r}"
    return p


GAIN_PLANT = """
    time: {stop: 1.0, step: 0.1}
    blocks:
      plant:
        type: Gain
        parameters:
          k: 2.0
      c: {type: Constant}
    connections:
      - {from: c.y, to: plant.u}
    """


# --------------------------------------------------------------------------- 1. YAML syntax

def test_bad_indentation_names_the_line(tmp_path):
    path = write(tmp_path, """
        time:
          stop: 1.0
           step: 0.1
        blocks:
          c: {type: Constant}
        """)
    err = error_of(path)
    check(err, path, 3, None, "malformed YAML", "check indentation")


def test_unclosed_bracket_names_the_line(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c: {type: Constant, parameters: {value: [1, 2}}
        """)
    err = error_of(path)
    check(err, path, 3, None, "malformed YAML", "expected ',' or ']'", "brackets")


def test_unclosed_flow_mapping_is_reported_where_detected(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1
        blocks:
          c: {type: Constant}
        """)
    err = error_of(path)
    check(err, path, 2, None, "malformed YAML", "brackets")


def test_unclosed_flow_mapping_names_where_it_was_opened(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1
        blocks:
          c: {type: Constant}
        """)
    err = error_of(path)
    assert "flow mapping at line 1" in str(err) and f"{path}:2:" in str(err)


def test_duplicate_key_names_the_second_occurrence(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c: {type: Constant}
          c: {type: Gain}
        """)
    err = error_of(path)
    check(err, path, 4, None, "duplicate key \"c\"")


# --------------------------------------------------------------------------- 2. unknown keys

@pytest.mark.parametrize("text, line, yaml_path, hint", [
    ("""
     time: {stop: 1.0, step: 0.1}
     blockz:
       c: {type: Constant}
     blocks:
       c: {type: Constant}
     """, 2, "blockz", "did you mean 'blocks'?"),
    ("""
     time: {stop: 1.0, step: 0.1}
     blocks:
       c:
         type: Constant
         paramters: {value: 1}
     """, 5, "blocks.c.paramters", "did you mean 'parameters'?"),
    ("""
     time: {stop: 1.0, step: 0.1}
     blocks:
       c: {type: Constant}
       i: {type: Integrator}
     connections:
       - from: c.y
         to: i.u
         gian: 2
     """, 8, "connections[0].gian", "did you mean 'gain'?"),
    ("""
     time: {stop: 1.0, step: 0.1}
     blocks:
       c: {type: Constant}
       i: {type: Integrator}
     connections:
       - from: c.y
         too: i.u
     """, 7, "connections[0].too", "did you mean 'to'?"),
], ids=["top-level", "block", "connection", "connection-required-key-misspelt"])
def test_unknown_key_suggests_the_allowed_one(tmp_path, text, line, yaml_path, hint):
    path = write(tmp_path, text)
    err = error_of(path)
    key = yaml_path.rsplit(".", 1)[-1]
    check(err, path, line, yaml_path, f"unknown key '{key}'", hint)


def test_block_name_that_is_not_an_identifier(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          my-block: {type: Constant}
        """)
    err = error_of(path)
    assert len(err.problems) == 1, str(err)
    p = err.problems[0]
    assert p.location.line == 3, str(p)  # where the name is written
    assert "'my-block'" in p.message and "underscores" in (p.suggestion or ""), str(p)


# --------------------------------------------------------------------------- 3. block types

def test_unknown_block_type_suggests_a_registered_one(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          s:
            type: Sin
        """)
    err = error_of(path)
    check(err, path, 4, "blocks.s.type", "unknown block type 'Sin'", "did you mean 'Sine'?")


def test_unknown_block_type_without_close_match_lists_the_types(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          s:
            type: Blorp
        """)
    err = error_of(path)
    check(err, path, 4, "blocks.s.type", "unknown block type 'Blorp'", "registered types:",
          "Integrator", "Sine")


# --------------------------------------------------------------------------- 4. FMU files

def test_missing_fmu_file(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          plant:
            fmu: nowhere/x.fmu
        """)
    err = error_of(path)
    # relative paths resolve against the YAML file that wrote them
    check(err, path, 4, "blocks.plant.fmu", f"no FMU at {tmp_path / 'nowhere' / 'x.fmu'}",
          "expected a .fmu file or a source FMU directory")


def _fmu_without_binary(tmp_path: Path) -> Path:
    fmu = tmp_path / "nobinary.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.write(MSD / "modelDescription.xml", "modelDescription.xml")
    return fmu


def test_fmu_without_binary_for_this_platform_and_no_sources(tmp_path):
    fmu = _fmu_without_binary(tmp_path)
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {fmu}
        """)
    err = error_of(path)
    check(err, path, 4, "blocks.plant.fmu", str(fmu), "has no binary binaries/",
          "no C sources to build one from")


@pytest.mark.parametrize("case", ["missing", "no-binary"])
def test_fmu_file_problems_suggest_a_fix(tmp_path, case):
    target = "nowhere/x.fmu" if case == "missing" else str(_fmu_without_binary(tmp_path))
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {target}
        """)
    p = problem_at(error_of(path), "blocks.plant.fmu")
    assert p.suggestion, str(p)
    if case == "missing":
        assert "relative path" in p.suggestion
    else:
        assert "sources/" in p.suggestion or "binaries/" in p.suggestion


# --------------------------------------------------------------------------- 5. unknown ports

def test_unknown_port_of_a_native_block(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c: {type: Constant}
          i: {type: Integrator}
        connections:
          - from: c.yy
            to: i.u
        """)
    err = error_of(path)
    check(err, path, 6, "connections[0].from", "block 'c' has no port 'yy'",
          "did you mean 'y'?")


def test_unknown_port_of_an_fmu_block(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          c: {{type: Constant}}
          plant: {{fmu: {MSD}}}
        connections:
          - from: c.y
            to: plant.FF
        """)
    err = error_of(path)
    check(err, path, 7, "connections[0].to", "block 'plant' has no port 'FF'",
          "did you mean 'F'?")


def test_unknown_port_without_close_match_lists_the_fmu_ports(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant: {{fmu: {MSD}}}
          i: {{type: Integrator}}
        connections:
          - from: plant.zzzzzz
            to: i.u
        """)
    err = error_of(path)
    p = check(err, path, 6, "connections[0].from", "block 'plant' has no port 'zzzzzz'",
              "its ports:")
    for port in ("F", "x", "v", "a", "E_stored"):
        assert port in p.suggestion.replace(",", " ").split()


# --------------------------------------------------------------------------- 6. sizes and units

SIZE_MISMATCH = """
    time: {stop: 1.0, step: 0.1}
    blocks:
      c:
        type: Constant
        parameters: {value: [1, 2]}
      i:
        type: Integrator
        parameters: {x0: 0.0}
    connections:
      - from: c.y
        to: i.u
    """


def test_size_mismatch(tmp_path):
    path = write(tmp_path, SIZE_MISMATCH)
    err = error_of(path)
    check(err, path, 10, "connections[0]", "size mismatch: c.y has 2 element(s), i.u has 1",
          "select elements")


def test_rejected_connection_is_not_also_reported_as_unconnected_input(tmp_path):
    path = write(tmp_path, SIZE_MISMATCH)
    err = error_of(path)
    assert [format_path(p.path) for p in err.problems] == ["connections[0]"], str(err)


UNIT_MISMATCH = f"""
    time: {{stop: 1.0, step: 0.1}}
    blocks:
      a: {{fmu: {MSD}}}
      b: {{fmu: {MSD}}}
    connections:
      - from: a.x
        to: b.F
    """


def test_unit_mismatch(tmp_path):
    path = write(tmp_path, UNIT_MISMATCH)
    err = error_of(path)
    check(err, path, 6, "connections[0]", "unit mismatch: a.x is in 'm', b.F expects 'N'",
          "gain:", "check_units: false")


def test_check_units_false_accepts_the_unit_mismatch(tmp_path):
    path = write(tmp_path, UNIT_MISMATCH.replace("to: b.F", "to: b.F\n        check_units: false"))
    cosim.load(path).validate()


# --------------------------------------------------------------------------- 7. two sources

def test_input_driven_twice_names_both_connections(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c1: {type: Constant}
          c2: {type: Constant}
          i: {type: Integrator}
        connections:
          - from: c1.y
            to: i.u
          - from: c2.y
            to: i.u
        """)
    err = error_of(path)
    p = check(err, path, 9, "connections[1]", "i.u is driven twice", "Add block")
    assert f"already by the connection at {path}:7:" in p.message


# --------------------------------------------------------------------------- 8. required inputs

def test_unconnected_required_input_suggests_a_connection(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c: {type: Constant}
          i:
            type: Integrator
        """)
    err = error_of(path)
    check(err, path, 4, "blocks.i", "required input i.u is not connected",
          "add to connections: - {from: c.y, to: i.u}")


# --------------------------------------------------------------------------- 9. time and steps

def test_block_step_not_a_multiple_of_the_base_step(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c:
            type: Constant
            step: 0.25
        """)
    err = error_of(path)
    check(err, path, 5, "blocks.c.step",
          "block step 0.25 s is not an integer multiple of the base step 0.1 s",
          "use 0.2 or 0.3")


def test_block_step_smaller_than_the_base_step(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          c:
            type: Constant
            step: 0.05
        """)
    p = check(error_of(path), path, 5, "blocks.c.step", "shorter than the base step")
    assert p.suggestion != "use 0.1 or 0.1" and "time.step" in p.suggestion


def test_run_length_not_a_multiple_of_the_base_step(tmp_path):
    path = write(tmp_path, """
        time:
          stop: 1.05
          step: 0.1
        blocks:
          c: {type: Constant}
        """)
    err = error_of(path)
    check(err, path, 2, "time.stop", "not an integer multiple of the base step",
          "use time.stop = 1.1")


@pytest.mark.parametrize("step", ["-0.1", "0"])
def test_base_step_must_be_positive(tmp_path, step):
    path = write(tmp_path, f"""
        time:
          stop: 1.0
          step: {step}
        blocks:
          c: {{type: Constant}}
        """)
    err = error_of(path)
    check(err, path, 3, "time.step", f"{step} must be > 0")


@pytest.mark.parametrize("step", ["-0.2", "0"])
def test_block_step_must_be_positive(tmp_path, step):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          c:
            type: Constant
            step: {step}
        """)
    err = error_of(path)
    check(err, path, 5, "blocks.c.step", f"{step} must be > 0")


@pytest.mark.parametrize("start", ["2.0", "1.0"], ids=["stop<start", "stop==start"])
def test_stop_must_be_after_start(tmp_path, start):
    path = write(tmp_path, f"""
        time:
          start: {start}
          stop: 1.0
          step: 0.1
        blocks:
          c: {{type: Constant}}
        """)
    err = error_of(path)
    check(err, path, 3, "time.stop", f"stop time 1.0 is not after start time {start}",
          "time.stop must be greater than time.start")


@pytest.mark.parametrize("time, block_step, line, yaml_path", [
    ("{stop: .inf, step: 0.1}", "0.1", 1, "time.stop"),
    ("{stop: .nan, step: 0.1}", "0.1", 1, "time.stop"),
    ("{stop: 1.0, step: 0.1}", ".inf", 5, "blocks.c.step"),
], ids=["stop-inf", "stop-nan", "block-step-inf"])
def test_non_finite_times_are_diagram_errors(tmp_path, time, block_step, line, yaml_path):
    path = write(tmp_path, f"""
        time: {time}
        blocks:
          c:
            type: Constant
            step: {block_step}
        """)
    try:
        err = error_of(path)
    except (OverflowError, ValueError) as exc:
        if isinstance(exc, DiagramError):
            raise
        pytest.fail(f"raw {type(exc).__name__}: {exc}")
    check(err, path, line, yaml_path)


# --------------------------------------------------------------------------- 10. overrides

@pytest.mark.parametrize("key, yaml_path, hint", [
    ("blocks.nothere.parameters.k", "blocks.nothere.parameters.k", "existing keys: c, plant"),
    ("blocks.plnt.parameters.k", "blocks.plnt.parameters.k", "did you mean 'plant'?"),
    ("time.stp", "time.stp", "did you mean 'stop'?"),
])
def test_override_that_names_nothing(tmp_path, key, yaml_path, hint):
    path = write(tmp_path, GAIN_PLANT)
    err = error_of(path, overrides={key: 1})
    missing = key.split(".")[1] if key.startswith("blocks") else "stp"
    check_override(err, f"{key}=1", yaml_path, "names nothing in the diagram",
                   f"no '{missing}'", hint)


def test_override_of_a_parameter_the_block_does_not_have(tmp_path):
    path = write(tmp_path, GAIN_PLANT)
    err = error_of(path, overrides={"blocks.plant.parameters.kk": 3})
    check_override(err, "blocks.plant.parameters.kk=3", "blocks.plant.parameters.kk",
                   "Gain has no parameter 'kk'", "did you mean 'k'?")


def test_override_with_a_value_of_the_wrong_type(tmp_path):
    path = write(tmp_path, GAIN_PLANT)
    err = error_of(path, overrides={"blocks.plant.parameters.k": "abc"})
    check_override(err, "blocks.plant.parameters.k=abc", "blocks.plant.parameters.k",
                   "parameter 'k' must be a number, got 'abc'")


def test_every_bad_override_is_reported(tmp_path):
    path = write(tmp_path, GAIN_PLANT)
    err = error_of(path, overrides={"time.stp": 3, "blocks.nothere.parameters.k": 1})
    assert str(err).startswith("2 problems in the diagram:")
    check_override(err, "time.stp=3", "time.stp", "did you mean 'stop'?")
    check_override(err, "blocks.nothere.parameters.k=1", "blocks.nothere.parameters.k")


def test_good_override_passes(tmp_path):
    path = write(tmp_path, GAIN_PLANT)
    d = cosim.load(path, overrides={"blocks.plant.parameters.k": 3.0})
    d.validate()
    assert d.doc.data["blocks"]["plant"]["parameters"]["k"] == 3.0


# --------------------------------------------------------------------------- 11. parameters

def test_unknown_parameter_of_a_native_block(tmp_path):
    path = write(tmp_path, GAIN_PLANT.replace("k: 2.0", "kk: 2.0"))
    err = error_of(path)
    check(err, path, 6, "blocks.plant.parameters.kk", "Gain has no parameter 'kk'",
          "did you mean 'k'?")


def test_unknown_parameter_of_an_fmu(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            parameters:
              m: 1.0
              kk: 2.0
        """)
    err = error_of(path)
    check(err, path, 7, "blocks.plant.parameters.kk", "has no parameter 'kk'",
          "did you mean 'k'?")


def test_string_for_a_float_parameter_of_a_native_block(tmp_path):
    path = write(tmp_path, GAIN_PLANT.replace("k: 2.0", "k: fast"))
    err = error_of(path)
    check(err, path, 6, "blocks.plant.parameters.k", "parameter 'k' must be a number",
          "got 'fast'")


def test_string_for_a_float_parameter_of_an_fmu(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            parameters:
              m: heavy
        """)
    err = error_of(path)
    check(err, path, 6, "blocks.plant.parameters.m", "parameter 'm' must be a number [kg]",
          "got 'heavy'")


def test_float_for_an_integer_parameter(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            parameters:
              n_substeps: 2.5
        """)
    err = error_of(path)
    check(err, path, 6, "blocks.plant.parameters.n_substeps",
          "parameter 'n_substeps' must be an integer, got 2.5")


def test_boolean_for_a_float_parameter(tmp_path):
    path = write(tmp_path, GAIN_PLANT.replace("k: 2.0", "k: true"))
    err = error_of(path)
    check(err, path, 6, "blocks.plant.parameters.k", "parameter 'k' must be a number")


def test_negative_size_parameter(tmp_path):
    path = write(tmp_path, GAIN_PLANT.replace("k: 2.0", "n: -1"))
    try:
        err = error_of(path)
    except ValueError as exc:
        if isinstance(exc, DiagramError):
            raise
        pytest.fail(f"raw ValueError: {exc}")
    check(err, path, 6, "blocks.plant.parameters.n", "'n'")


# --------------------------------------------------------------------------- 12. algebraic loop

def test_algebraic_loop_names_blocks_and_ports(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          g1: {type: Gain}
          g2: {type: Gain}
        connections:
          - from: g1.y
            to: g2.u
          - from: g2.y
            to: g1.u
        """)
    err = error_of(path)
    p = problem_at(err, "connections")
    assert p.location.file == str(path)
    assert p.location.line in (5, 6, 8)  # 'connections:' or one of the connections in the loop
    assert f"{path}:{p.location.line}:" in str(err)
    assert "algebraic loop through g1, g2" in p.message
    for port in ("g1.y", "g2.u", "g2.y", "g1.u"):
        assert port in p.message
    assert "without direct feedthrough" in p.suggestion


# --------------------------------------------------------------------------- 13. bonds

def test_bond_of_two_ports_with_the_same_causality(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          m1: {type: Mass}
          m2: {type: Mass}
        bonds:
          - between: [m1.flange, m2.flange]
        """)
    err = error_of(path)
    check(err, path, 6, "bonds[0]", "both ports of the bond have their effort as inputs",
          "admittance port (effort in) with an impedance port (effort out)")


def test_bond_of_an_fmu_port_and_a_native_port_with_the_same_causality(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            ports:
              flange: {{kind: LinearMechanicalPort, effort: F, flow: v}}
          m: {{type: Mass}}
        bonds:
          - between: [plant.flange, m.flange]
        """)
    err = error_of(path)
    check(err, path, 9, "bonds[0]", "effort as inputs", "impedance port")


def test_bond_of_a_signal_instead_of_a_power_port(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          m1: {type: Mass}
          s: {type: SpringDamper}
        bonds:
          - between: [m1.x, s.flange]
        """)
    err = error_of(path)
    check(err, path, 6, "bonds[0].between[0]", "m1.x is a signal, not a power port",
          "power ports of 'm1': flange")


def test_bond_of_ports_of_different_kinds(tmp_path, flywheel):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          m1: {{type: Mass}}
          f: {{type: {flywheel}}}
        bonds:
          - between: [m1.flange, f.shaft]
        """)
    err = error_of(path)
    check(err, path, 6, "bonds[0]", "a bond joins ports of one kind",
          "m1.flange is a LinearMechanicalPort", "f.shaft a AngularMechanicalPort")


def test_bond_with_a_misspelt_port(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          m1: {type: Mass}
          s: {type: SpringDamper}
        bonds:
          - between: [m1.flang, s.flange]
        """)
    err = error_of(path)
    check(err, path, 6, "bonds[0].between[0]", "block 'm1' has no port 'flang'",
          "did you mean 'flange'?")


def test_power_port_in_a_signal_connection(tmp_path):
    path = write(tmp_path, """
        time: {stop: 1.0, step: 0.1}
        blocks:
          m1: {type: Mass}
          s: {type: SpringDamper}
        connections:
          - from: s.flange
            to: m1.F
        """)
    err = error_of(path)
    check(err, path, 6, "connections[0].from", "flange of 's' is a power port",
          "move it to bonds")


def test_unknown_power_port_kind_of_an_fmu_is_located_at_the_kind(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            ports:
              flange:
                kind: LinearMechanical
                effort: F
                flow: v
        """)
    err = error_of(path)
    check(err, path, 7, "blocks.plant.ports.flange.kind",
          "unknown power port kind 'LinearMechanical'", "did you mean 'LinearMechanicalPort'?")


# --------------------------------------------------------------------------- 14. several at once

MULTI = """
    time: {stop: 1.0, step: 0.1}
    blocks:
      c: {type: Constant}
      g: {type: Gain}
      i: {type: Integrator}
    connections:
      - from: c.yy
        to: g.u
      - from: g.y
        to: i.uu
    """


def test_validate_reports_every_problem_at_once(tmp_path):
    path = write(tmp_path, MULTI)
    err = error_of(path)
    assert len(err.problems) >= 2
    assert str(err).startswith(f"{len(err.problems)} problems in the diagram:")
    check(err, path, 7, "connections[0].from", "block 'c' has no port 'yy'",
          "did you mean 'y'?")
    check(err, path, 10, "connections[1].to", "block 'i' has no port 'uu'",
          "did you mean 'u'?")


# --------------------------------------------------------------------------- nothing runs

@pytest.mark.parametrize("text", [
    MULTI,
    UNIT_MISMATCH,
    """
    time: {stop: 1.0, step: 0.1}
    blocks:
      s: {type: Sin}
    """,
], ids=["native-wiring", "fmu-wiring", "schema"])
def test_errors_are_raised_before_anything_runs(tmp_path, monkeypatch, text):
    import cosim.engine.loop
    from cosim.fmu.block import FmuBlock

    def must_not_run(*args, **kwargs):
        raise AssertionError("the diagram started running before it was validated")

    monkeypatch.setattr(cosim.engine.loop, "run_plan", must_not_run)
    monkeypatch.setattr(FmuBlock, "bind", must_not_run)
    monkeypatch.setattr(FmuBlock, "initialize", must_not_run)
    path = write(tmp_path, text)
    with pytest.raises(DiagramError):
        cosim.load(path).run()


# --------------------------------------------------------------------------- 15. the CLI

def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=60)


def test_cli_validate_bad_diagram_exits_2_with_located_errors(tmp_path):
    path = write(tmp_path, MULTI, "bad.yaml")
    out = cli("validate", str(path), cwd=tmp_path)
    assert out.returncode == 2, out
    assert "Traceback" not in out.stderr
    assert out.stdout == ""
    assert out.stderr.startswith("error: ")
    assert f"{path}:7:5: connections[0].from: block 'c' has no port 'yy' (did you mean 'y'?)" \
        in out.stderr
    assert f"{path}:10:5: connections[1].to: block 'i' has no port 'uu' (did you mean 'u'?)" \
        in out.stderr


def test_cli_validate_malformed_yaml_exits_2(tmp_path):
    path = write(tmp_path, """
        time:
          stop: 1.0
           step: 0.1
        blocks:
          c: {type: Constant}
        """, "bad.yaml")
    out = cli("validate", str(path), cwd=tmp_path)
    assert out.returncode == 2, out
    assert "Traceback" not in out.stderr
    assert f"error: {path}:3:" in out.stderr and "malformed YAML" in out.stderr


def test_cli_validate_bad_override_exits_2(tmp_path):
    path = write(tmp_path, GAIN_PLANT, "good.yaml")
    out = cli("validate", str(path), "--set", "time.stp=3", cwd=tmp_path)
    assert out.returncode == 2, out
    assert "Traceback" not in out.stderr
    assert "error: --set time.stp=3: time.stp: " in out.stderr
    assert "did you mean 'stop'?" in out.stderr


def test_cli_validate_never_prints_a_traceback(tmp_path):
    path = write(tmp_path, """
        time: {stop: .inf, step: 0.1}
        blocks:
          c: {type: Constant}
        """, "bad.yaml")
    out = cli("validate", str(path), cwd=tmp_path)
    assert "Traceback" not in out.stderr, out.stderr
    assert out.returncode == 2 and f"error: {path}:1:" in out.stderr


def test_cli_validate_good_diagram_exits_0(tmp_path):
    path = write(tmp_path, f"""
        time: {{stop: 1.0, step: 0.1}}
        blocks:
          plant:
            fmu: {MSD}
            ports:
              flange: {{kind: LinearMechanicalPort, effort: F, flow: v, energy: E_port}}
          spring:
            type: SpringDamper
            parameters: {{k: 400.0}}
          c: {{type: Constant, parameters: {{value: 2.0}}}}
          i: {{type: Integrator}}
        connections:
          - {{from: c.y, to: i.u}}
        bonds:
          - between: [plant.flange, spring.flange]
        """, "good.yaml")
    out = cli("validate", str(path), cwd=tmp_path)
    assert out.returncode == 0, out
    assert out.stderr == ""
    assert f"{path}: valid: 4 blocks" in out.stdout
    assert "1 bonds" in out.stdout


MANY_MISTAKES = """
time: {start: 0.0, stop: 1.0, step: 0.001}
blocks:
  src: {type: Constant, parameters: {value: 1.0, valu: 2.0}}
  g: {type: Gain, parameters: {k: 2.0}, colour: red}
  h: {type: Gain}
connections:
  - {from: src.y, to: g.u}
  - {from: h.y, to: g.u}
events:
  - {at: 0.5, block: src, parameter: nothere, value: 1.0}
  - {at: 0.5, block: g, parameter: kk, value: 1.0}
  - {at: 0.6, block: g, parameter: k, value: fast}
"""


def test_every_mistake_at_once_across_the_stages():
    """An unknown key (found by the schema) and an unknown parameter (found when the
    block is made) hide none of the wiring and event mistakes that do not depend on them."""
    with pytest.raises(DiagramError) as err:
        cosim.loads(MANY_MISTAKES, name="many.yaml")
    found = [(p.path, p.message) for p in err.value.problems]
    assert [path for path, _ in found] == [
        ("blocks", "g", "colour"), ("blocks", "src", "parameters", "valu"),
        ("connections", 1), ("blocks", "h"), ("events", 0, "parameter"),
        ("events", 1, "parameter"), ("events", 2, "value")]
    assert "g.u is driven twice" in found[2][1]
    assert "no parameter 'nothere'" in found[4][1]
    assert "parameter 'k' must be a number, got 'fast'" in found[6][1]   # not at run time
    assert all(str(p.location).startswith("many.yaml:") for p in err.value.problems)


def test_a_mistake_in_the_shape_still_stops_before_the_plan():
    """A value of the wrong type leaves no diagram to plan: only the schema speaks."""
    text = MANY_MISTAKES.replace("step: 0.001", "step: fast")
    with pytest.raises(DiagramError) as err:
        cosim.loads(text, name="many.yaml")
    assert [p.path for p in err.value.problems] == [("blocks", "g", "colour"),
                                                     ("time", "step")]


def test_a_bad_block_step_and_a_misspelt_fmu_parameter_hide_no_other_mistake(msd_path):
    """Five mistakes in one round: a block step off the grid, a parameter the FMU does
    not have, and three wiring mistakes, two of them on that FMU's ports."""
    doc = f"""
time: {{start: 0, stop: 1, step: 0.001}}
blocks:
  plant:
    fmu: {msd_path}
    parameters: {{mass: 1.0}}
  s: {{type: Sine, step: 0.0015}}
  g: {{type: Gain}}
connections:
  - {{from: s.y, to: g.u}}
  - {{from: plant.nothere, to: g.u2}}
  - {{from: g.y, to: plant.F_nope}}
"""
    with pytest.raises(DiagramError) as err:
        cosim.loads(doc, name="many.yaml").validate()
    assert sorted(format_path(p.path) for p in err.value.problems) == [
        "blocks.plant.parameters.mass", "blocks.s.step", "connections[1].from",
        "connections[1].to", "connections[2].to"]
