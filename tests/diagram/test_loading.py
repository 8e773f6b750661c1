"""Loading diagrams: ``include:``, ``use:``, overrides and the diagram digest.

Every diagram here is written into ``tmp_path`` so that file names and line
numbers are known exactly. Results are checked against closed forms: under
Gauss-Seidel a base-rate source without inputs publishes its output at
``t_{j+1}`` right after its update, and the Integrator after it integrates that
value over ``[t_j, t_{j+1}]``: at sample ``k`` it holds
``x0 + h * sum(u(t_j) for 1 <= j <= k)``.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cosim
from cosim.diagram.model import TimeSpec
from cosim.diagram.overrides import parse_path, parse_value, split_override

from ..conftest import ROOT

MSD = ROOT / "fmus" / "msd"


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def line_of(path: Path, needle: str) -> int:
    """1-based number of the first line of ``path`` containing ``needle``."""
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if needle in line:
            return number
    raise AssertionError(f"{needle!r} not in {path}")


def one_problem(exc: pytest.ExceptionInfo):
    problems = exc.value.problems
    assert len(problems) == 1, problems
    return problems[0]


# A chain with a known closed form: src (Constant 2) -> integ, h = 0.1, 10 steps.
CHAIN = """
time: {start: 0.0, stop: 1.0, step: 0.1}
blocks:
  src:
    type: Constant
    parameters: {value: 2.0}
  integ:
    type: Integrator
connections:
  - {from: src.y, to: integ.u}
"""


# ============================================================================ include:

@pytest.mark.slow
def test_include_merges_the_base_and_the_including_file_wins(tmp_path):
    write(tmp_path, "base.yaml", CHAIN)
    top = write(tmp_path, "top.yaml", """
        include: base.yaml
        blocks:
          src:
            parameters: {value: 5.0}
          wave:
            type: Sine
            parameters: {amplitude: 3.0, frequency: 2.0}
        """)
    d = cosim.load(top)
    specs = {b.name: b for b in d.blocks}
    assert list(specs) == ["src", "integ", "wave"]
    assert specs["src"].type == "Constant"  # kept from the base
    assert specs["src"].parameters == {"value": 5.0}  # overridden by the top
    assert specs["integ"].type == "Integrator"
    assert specs["wave"].parameters == {"amplitude": 3.0, "frequency": 2.0}
    assert d.time.stop == 1.0 and d.time.step == 0.1
    assert [(c.source, c.target) for c in d.connections] == [("src.y", "integ.u")]
    r = d.run()
    k = np.arange(11)
    np.testing.assert_allclose(r["integ.y"], 5.0 * 0.1 * k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["wave.y"], 3.0 * np.sin(4 * np.pi * r.times), rtol=0,
                               atol=1e-12)
    # The values keep their own file as location.
    assert d.where(("blocks", "src", "parameters", "value")).file == str(top)
    assert d.where(("blocks", "integ", "type")).file == str(tmp_path / "base.yaml")


def test_an_error_in_a_value_from_the_included_file_names_that_file_and_line(tmp_path):
    base = write(tmp_path, "base.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src:
            type: Constant
          integ:
            type: Integrator
            step: -0.5
        connections:
          - {from: src.y, to: integ.u}
        """)
    top = write(tmp_path, "top.yaml", """
        include: base.yaml
        blocks:
          src:
            parameters: {value: 5.0}
        """)
    with pytest.raises(cosim.DiagramError) as exc:
        cosim.load(top)
    p = one_problem(exc)
    assert p.location.file == str(base)
    assert p.location.line == line_of(base, "step: -0.5")
    assert p.path == ("blocks", "integ", "step")
    assert f"{base}:{line_of(base, 'step: -0.5')}" in str(exc.value)


def test_a_misspelt_key_in_an_included_file_is_located_there(tmp_path):
    base = write(tmp_path, "parts/base.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src:
            type: Constant
            paramters: {value: 1.0}
        """)
    top = write(tmp_path, "top.yaml", """
        include: parts/base.yaml
        blocks:
          other: {type: Sine}
        """)
    with pytest.raises(cosim.DiagramError) as exc:
        cosim.load(top)
    p = one_problem(exc)
    assert p.location.file == str(base)
    assert p.location.line == line_of(base, "paramters")
    assert "did you mean 'parameters'" in str(exc.value)


def test_an_include_cycle_is_a_diagram_error_naming_the_cycle(tmp_path):
    a = write(tmp_path, "a.yaml", """
        include: b.yaml
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks: {s: {type: Sine}}
        """)
    b = write(tmp_path, "b.yaml", "include: c.yaml\n")
    c = write(tmp_path, "c.yaml", "include: a.yaml\n")
    with pytest.raises(cosim.DiagramError, match="include cycle") as exc:
        cosim.load(a)
    p = one_problem(exc)
    assert f"{a} -> {b} -> {c} -> {a}" in p.message
    assert p.location.file == str(c) and p.location.line == 1
    assert p.path == ("include",)


@pytest.mark.parametrize("content, what", [("- a\n- b\n", "holds a list"),
                                           ("just text\n", "holds a str"),
                                           ("", "is empty")])
def test_an_included_file_that_is_no_diagram_is_located_at_its_include(tmp_path, content,
                                                                        what):
    write(tmp_path, "part.yaml", content)
    a = write(tmp_path, "a.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        include: part.yaml
        blocks: {s: {type: Sine}}
        """)
    with pytest.raises(cosim.DiagramError, match="the included file .*part.yaml " + what) \
            as exc:
        cosim.load(a)
    p = one_problem(exc)
    assert p.location.file == str(a) and p.location.line == line_of(a, "include:")


def test_a_diamond_of_includes_is_refused_before_it_multiplies(tmp_path):
    """25 levels, each including the next twice: 2^25 reads, refused after 1000."""
    for level in range(25):
        write(tmp_path, f"l{level}.yaml", f"include: [l{level + 1}.yaml, l{level + 1}.yaml]\n")
    write(tmp_path, "l25.yaml", "connections: []\n")
    top = write(tmp_path, "top.yaml", """
        include: l0.yaml
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks: {s: {type: Sine}}
        """)
    with pytest.raises(cosim.DiagramError, match="reads more than 1000 included files"):
        cosim.load(top)


def test_an_override_of_include_is_refused_not_ignored(tmp_path):
    a = write(tmp_path, "a.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks: {s: {type: Sine}}
        """)
    for key in ("include", "include.0"):
        with pytest.raises(cosim.DiagramError, match=f"override {key}: an override cannot "
                                                     "include a file"):
            cosim.load(a, {key: "missing.yaml"})


def test_a_file_including_itself_is_a_cycle(tmp_path):
    a = write(tmp_path, "a.yaml", """
        include: [a.yaml]
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks: {s: {type: Sine}}
        """)
    with pytest.raises(cosim.DiagramError, match="include cycle") as exc:
        cosim.load(a)
    assert f"{a} -> {a}" in one_problem(exc).message


def test_a_missing_included_file_is_located_at_the_include(tmp_path):
    top = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks: {s: {type: Sine}}
        include: nothere.yaml
        """)
    with pytest.raises(cosim.DiagramError, match="file not found") as exc:
        cosim.load(top)
    p = one_problem(exc)
    assert p.location.file == str(top) and p.location.line == 3
    assert str(tmp_path / "nothere.yaml") in p.message


def test_a_list_of_includes_merges_in_order_and_later_wins(tmp_path):
    write(tmp_path, "one.yaml", CHAIN)
    write(tmp_path, "two.yaml", """
        time: {stop: 2.0}
        blocks:
          src:
            parameters: {value: 3.0}
          extra: {type: Sine}
        """)
    write(tmp_path, "three.yaml", """
        blocks:
          src:
            parameters: {value: 7.0}
        """)
    top = write(tmp_path, "top.yaml", """
        include: [one.yaml, two.yaml, three.yaml]
        """)
    d = cosim.load(top)
    specs = {b.name: b for b in d.blocks}
    assert specs["src"].parameters["value"] == 7.0
    assert set(specs) == {"src", "integ", "extra"}
    assert d.time == TimeSpec(0.0, 2.0, 0.1)
    r = d.run()
    assert r.data.shape[0] == 21
    np.testing.assert_allclose(r["integ.y"], 7.0 * 0.1 * np.arange(21), rtol=0, atol=1e-12)

    # Reversed order: the first file's value 2.0 now comes last and wins.
    top2 = write(tmp_path, "top2.yaml", """
        include: [three.yaml, two.yaml, one.yaml]
        """)
    d2 = cosim.load(top2)
    assert {b.name: b for b in d2.blocks}["src"].parameters["value"] == 2.0
    assert d2.time.stop == 1.0


# ============================================================================ use:

def integrator_diagram(tmp_path: Path, part: str, extra: str = "") -> Path:
    """src (from the part) -> integ; ``extra`` lines go next to ``use:``."""
    extra = "".join(f"    {line}\n" for line in extra.splitlines())
    text = ("time: {start: 0.0, stop: 1.0, step: 0.01}\n"
            "blocks:\n"
            "  src:\n"
            f"    use: {part}\n"
            f"{extra}"
            "  integ:\n"
            "    type: Integrator\n"
            "connections:\n"
            "  - {from: src.y, to: integ.u}\n")
    return write(tmp_path, f"diagram-{Path(part).stem}.yaml", text)


@pytest.fixture
def parts(tmp_path):
    write(tmp_path, "parts/sine.yaml", """
        type: Sine
        parameters: {amplitude: 2.0, frequency: 1.0}
        """)
    write(tmp_path, "parts/step.yaml", """
        type: Step
        parameters: {initial: 0.0, final: 3.0, time: 0.5}
        """)
    return tmp_path / "parts"


def sine_sum(k: np.ndarray, theta: float) -> np.ndarray:
    """sum_{j=0}^{k-1} sin(j theta), in closed form."""
    return np.sin(k * theta / 2) * np.sin((k - 1) * theta / 2) / math.sin(theta / 2)


@pytest.mark.slow
def test_use_swaps_the_block_definition_and_the_results_follow(tmp_path, parts):
    h = 0.01
    k = np.arange(101)
    r_sine = cosim.load(integrator_diagram(tmp_path, "parts/sine.yaml")).run()
    r_step = cosim.load(integrator_diagram(tmp_path, "parts/step.yaml")).run()
    t = r_sine.times
    np.testing.assert_allclose(r_sine["src.y"], 2.0 * np.sin(2 * np.pi * t), rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(r_sine["integ.y"], 2.0 * h * sine_sum(k + 1, 2 * np.pi * h),
                               rtol=0, atol=1e-12)
    # Step of 3 at t = 0.5 s (sample 50): the integral ramps from sample 50 on.
    np.testing.assert_array_equal(r_step["src.y"], np.where(k >= 50, 3.0, 0.0))
    np.testing.assert_allclose(r_step["integ.y"], 3.0 * h * np.clip(k - 49, 0, None),
                               rtol=0, atol=1e-12)
    assert not np.allclose(r_sine["integ.y"], r_step["integ.y"])


def test_keys_next_to_use_override_the_part(tmp_path, parts):
    path = integrator_diagram(tmp_path, "parts/step.yaml",
                              extra="parameters: {final: -1.5}\ndescription: negative")
    d = cosim.load(path)
    src = {b.name: b for b in d.blocks}["src"]
    assert src.type == "Step"
    assert src.parameters == {"initial": 0.0, "final": -1.5, "time": 0.5}
    assert d.doc.data["blocks"]["src"]["description"] == "negative"
    assert "use" not in d.doc.data["blocks"]["src"]
    r = d.run()
    k = np.arange(101)
    np.testing.assert_array_equal(r["src.y"], np.where(k >= 50, -1.5, 0.0))
    np.testing.assert_allclose(r["integ.y"], -1.5 * 0.01 * np.clip(k - 49, 0, None),
                               rtol=0, atol=1e-12)
    # The parameter given next to use: is located in the diagram; the others in the part.
    assert d.where(("blocks", "src", "parameters", "final")).file == str(path)
    assert d.where(("blocks", "src", "parameters", "time")).file == str(parts / "step.yaml")


def test_a_part_refining_another_part(tmp_path, parts):
    write(tmp_path, "parts/more/late_step.yaml", """
        use: ../step.yaml
        parameters: {time: 0.8}
        """)
    r = cosim.load(integrator_diagram(tmp_path, "parts/more/late_step.yaml")).run()
    k = np.arange(101)
    np.testing.assert_array_equal(r["src.y"], np.where(k >= 80, 3.0, 0.0))


def test_a_relative_fmu_path_in_a_part_is_resolved_against_the_part_file(tmp_path):
    # A relative path from tmp_path to the repository would climb to "/" and so
    # resolve the same from anywhere: link the FMU into tmp_path instead.
    (tmp_path / "fmus").mkdir()
    (tmp_path / "fmus" / "msd").symlink_to(MSD, target_is_directory=True)
    part_dir = tmp_path / "lib" / "plants" / "deep"
    rel = "../../../fmus/msd"
    part = write(part_dir, "msd.yaml", f"""
        fmu: {rel}
        parameters: {{k: 0.0, c: 0.0, x0: 0.0}}
        """)
    diagram = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.01}
        blocks:
          push: {type: Constant, parameters: {value: 2.0}}
          plant:
            use: lib/plants/deep/msd.yaml
        connections:
          - {from: push.y, to: plant.F, check_units: false}
        """)
    # The same relative text, read against the diagram's directory, names nothing.
    assert not (tmp_path / rel).resolve().exists()
    d = cosim.load(diagram)
    assert {b.name: b for b in d.blocks}["plant"].fmu == MSD.resolve()
    assert d.where(("blocks", "plant", "fmu")).file == str(part)
    r = d.run()
    assert r.ok
    # A free unit mass pushed by 2 N from rest: x = t^2.
    np.testing.assert_allclose(r["plant.x"], r.times ** 2, rtol=0, atol=1e-9)


def test_a_use_cycle_is_a_located_diagram_error(tmp_path):
    a = write(tmp_path, "parts/a.yaml", "use: b.yaml\nparameters: {value: 1.0}\n")
    b = write(tmp_path, "parts/b.yaml", "type: Constant\nuse: a.yaml\n")
    diagram = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src:
            use: parts/a.yaml
        """)
    with pytest.raises(cosim.DiagramError, match="use cycle") as exc:
        cosim.load(diagram)
    p = one_problem(exc)
    assert f"{a} -> {b} -> {a}" in p.message
    assert p.location.file == str(b)
    assert p.location.line == line_of(b, "use: a.yaml")


def test_a_use_cycle_reports_a_yaml_path_that_exists(tmp_path):
    write(tmp_path, "parts/a.yaml", "use: b.yaml\n")
    write(tmp_path, "parts/b.yaml", "type: Constant\nuse: a.yaml\n")
    diagram = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src:
            use: parts/a.yaml
        """)
    with pytest.raises(cosim.DiagramError) as exc:
        cosim.load(diagram)
    p = one_problem(exc)
    assert "_" not in p.path
    assert "blocks._" not in str(exc.value)


def test_a_part_using_itself_is_a_use_cycle(tmp_path):
    a = write(tmp_path, "a.yaml", "type: Constant\nuse: a.yaml\n")
    diagram = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src: {use: a.yaml}
        """)
    with pytest.raises(cosim.DiagramError, match="use cycle") as exc:
        cosim.load(diagram)
    assert f"{a} -> {a}" in one_problem(exc).message


def test_a_missing_part_file_is_located_at_the_use(tmp_path):
    diagram = write(tmp_path, "top.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src: {type: Sine}
          other:
            use: parts/nothere.yaml
        """)
    with pytest.raises(cosim.DiagramError, match="file not found") as exc:
        cosim.load(diagram)
    p = one_problem(exc)
    assert p.location.file == str(diagram)
    assert p.location.line == line_of(diagram, "use: parts/nothere.yaml")
    assert p.path == ("blocks", "other", "use")
    assert str(tmp_path / "parts" / "nothere.yaml") in p.message


# ============================================================================ overrides

@pytest.fixture
def chain(tmp_path) -> Path:
    return write(tmp_path, "chain.yaml", CHAIN)


def test_a_parameter_override_changes_the_result(chain):
    k = np.arange(11)
    base = cosim.load(chain).run()
    np.testing.assert_allclose(base["integ.y"], 2.0 * 0.1 * k, rtol=0, atol=1e-12)
    d = cosim.load(chain, overrides={"blocks.src.parameters.value": 3.0})
    assert d.overrides == {"blocks.src.parameters.value": 3.0}
    r = d.run()
    np.testing.assert_array_equal(r["src.y"], np.full(11, 3.0))
    np.testing.assert_allclose(r["integ.y"], 3.0 * 0.1 * k, rtol=0, atol=1e-12)
    assert d.where(("blocks", "src", "parameters", "value")).file.startswith("--set")


def test_an_override_may_add_a_parameter_the_file_does_not_set(chain):
    r = cosim.load(chain, overrides={"blocks.integ.parameters.x0": -1.0}).run()
    np.testing.assert_allclose(r["integ.y"], -1.0 + 0.2 * np.arange(11), rtol=0, atol=1e-12)


def test_a_time_stop_override_changes_the_number_of_samples(chain):
    assert cosim.load(chain).run().data.shape[0] == 11
    r = cosim.load(chain, overrides={"time.stop": 2.5}).run()
    assert r.data.shape[0] == 26
    assert r.times[-1] == pytest.approx(2.5)
    assert r["integ.y"][-1] == pytest.approx(2.0 * 2.5)


@pytest.mark.slow
@pytest.mark.parametrize("key", ["connections.0.gain", "connections[0].gain"])
def test_a_list_index_override(chain, key):
    assert parse_path(key) == ("connections", 0, "gain")
    d = cosim.load(chain, overrides={key: 2})
    assert d.connections[0].gain == 2.0
    r = d.run()
    np.testing.assert_allclose(r["integ.y"], 2.0 * 2.0 * 0.1 * np.arange(11), rtol=0,
                               atol=1e-12)


def test_an_override_past_the_end_of_a_list_is_a_diagram_error(chain):
    with pytest.raises(cosim.DiagramError, match="names nothing") as exc:
        cosim.load(chain, overrides={"connections.3.gain": 2})
    assert "indices 0..0" in str(exc.value)


def test_a_misspelt_override_is_an_error_with_a_suggestion(chain):
    with pytest.raises(cosim.DiagramError) as exc:
        cosim.load(chain, overrides={"blocks.scr.parameters.value": 1.0})
    assert "did you mean 'src'" in str(exc.value)
    assert one_problem(exc).location.file.startswith("--set")


def test_parse_path_keeps_a_dotted_parameter_name_whole():
    assert parse_path("blocks.a.parameters.spring.k") == ("blocks", "a", "parameters",
                                                          "spring.k")
    assert parse_path("blocks.a.parameters.k") == ("blocks", "a", "parameters", "k")
    assert parse_path("time.stop") == ("time", "stop")
    assert parse_path("bonds[1].name") == ("bonds", 1, "name")


def test_a_dotted_fmu_parameter_override_reaches_the_block(chain):
    d = cosim.load(chain, overrides={"blocks.src.parameters.spring.k": 4.0})
    assert {b.name: b for b in d.blocks}["src"].parameters == {"value": 2.0, "spring.k": 4.0}


@pytest.mark.parametrize("text, value", [
    ("300", 300), ("300.5", 300.5), ("[1, 2]", [1, 2]), ("true", True), ("false", False),
    ("abc", "abc"), ("null", None), ("'3'", "3"), ("1e3", 1000.0),
])
def test_parse_value_reads_yaml(text, value):
    got = parse_value(text)
    assert got == value and type(got) is type(value)


def test_split_override():
    assert split_override("blocks.src.parameters.value=3") == ("blocks.src.parameters.value", 3)
    assert split_override(" a.b = [1, 2] ") == ("a.b", [1, 2])
    assert split_override("a=b=c") == ("a", "b=c")
    with pytest.raises(cosim.DiagramError, match="has no '='"):
        split_override("noequals")


# ============================================================================ digest

def test_the_digest_is_stable_and_follows_the_values(chain, tmp_path):
    d1 = cosim.load(chain)
    d2 = cosim.load(chain)
    assert d1.digest() == d2.digest()
    assert len(d1.digest()) == 64 and int(d1.digest(), 16) >= 0
    o = {"blocks.src.parameters.value": 3.0}
    assert cosim.load(chain, overrides=o).digest() == cosim.load(chain, overrides=o).digest()
    assert cosim.load(chain, overrides=o).digest() != d1.digest()
    assert cosim.load(chain, overrides={"time.stop": 2.0}).digest() != d1.digest()
    # The digest is of the resolved diagram: setting a value to what it already is,
    # or the same content in another file, changes nothing.
    same = cosim.load(chain, overrides={"blocks.src.parameters.value": 2.0})
    assert same.digest() == d1.digest()
    copy = write(tmp_path, "elsewhere/copy.yaml", CHAIN)
    assert cosim.load(copy).digest() == d1.digest()


# ============================================================================ property

VALID = """
time: {start: 0.0, stop: 0.5, step: 0.1}
blocks:
  src:
    type: Sine
    parameters: {amplitude: 1.0, frequency: 2.0}
  gain:
    type: Gain
    parameters: {k: 3.0}
  integ:
    type: Integrator
    parameters: {x0: 0.0}
connections:
  - {from: src.y, to: gain.u}
  - {from: gain.y, to: integ.u, gain: 0.5}
record: [src.y, integ.y]
"""

EXISTING = [  # paths that name something in VALID (or that the schema allows)
    "blocks.src.parameters.amplitude", "blocks.src.parameters.frequency",
    "blocks.src.parameters.phase", "blocks.gain.parameters.k", "blocks.gain.parameters.n",
    "blocks.integ.parameters.x0", "blocks.src.type", "blocks.integ.step", "blocks.gain.step",
    "time.stop", "time.step", "time.start", "connections.0.gain", "connections[1].gain",
    "connections.0.from", "connections.1.to", "connections.1.check_units", "algorithm",
    "record", "record.1", "blocks.src.parameters", "blocks.integ", "connections",
]
PIECES = [
    "blocks", "src", "gain", "integ", "parameters", "amplitude", "k", "n", "x0", "value",
    "type", "step", "time", "stop", "connections", "from", "record", "events", "0", "1", "7",
    "[0]", "[3]", "gain[0]",
    # misspelt or foreign
    "blokcs", "paramters", "scr", "stpo", "ampltude", "", "-1", "x", " ",
]
VALUES = st.sampled_from([
    "0", "1", "2", "-1", "-0.0", "0.5", "2.5", "3", "1e308", ".nan", ".inf", "-.inf", "abc",
    "true", "null", "[1, 2]", "[1.0]", "[[1]]", "[0.1, 0.2, 0.3]", "[]", "{}", "{a: 1}",
    "src.y", "gain.u", "gain.y", "Sine", "Gain", "jacobi", "0.05", "0.1", "0.2", "0.3",
    "0.25", "''", "all", "[src.y]", "[nope.y]", "{signals: all, every: 2}",
])


@st.composite
def override_path(draw):
    """An existing path, left alone or with one piece replaced, inserted or dropped."""
    pieces = draw(st.sampled_from(EXISTING)).split(".")
    how = draw(st.sampled_from(["keep", "keep", "replace", "insert", "drop", "random"]))
    if how == "random":
        return ".".join(draw(st.lists(st.sampled_from(PIECES), min_size=1, max_size=5)))
    if how != "keep":
        i = draw(st.integers(0, len(pieces) - 1))
        piece = draw(st.sampled_from(PIECES))
        if how == "replace":
            pieces[i] = piece
        elif how == "insert":
            pieces.insert(i, piece)
        elif len(pieces) > 1:
            del pieces[i]
    return ".".join(pieces)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(override_path(), VALUES), min_size=1, max_size=3))
def test_random_overrides_give_a_valid_diagram_or_a_diagram_error(items):
    overrides = {}
    for path, value in items:
        key, parsed = split_override(f"{path}={value}")
        overrides[key] = parsed
    try:
        d = cosim.loads(VALID, overrides=overrides)
        d.plan().close()
    except cosim.DiagramError:
        pass


@pytest.mark.parametrize("value", [float("nan"), 1e308])
def test_a_nan_or_huge_block_step_is_a_diagram_error(value):
    with pytest.raises(cosim.DiagramError, match="step"):
        cosim.loads(VALID, overrides={"blocks.gain.step": value}).plan().close()


def test_a_huge_stop_time_is_a_diagram_error():
    with pytest.raises(cosim.DiagramError, match="time.stop|stop"):
        cosim.loads(VALID, overrides={"time.stop": 1e308}).plan().close()


@pytest.mark.parametrize("value", [[1, 2], 1e308])
def test_an_integer_parameter_given_a_list_or_a_huge_value_is_a_diagram_error(value):
    with pytest.raises(cosim.DiagramError, match="n"):
        cosim.loads(VALID, overrides={"blocks.gain.parameters.n": value}).plan().close()


def test_a_vector_for_a_scalar_parameter_is_refused():
    d = cosim.loads(VALID, overrides={"blocks.src.parameters.amplitude": [1.0, 2.0]})
    with pytest.raises(cosim.DiagramError, match="amplitude"):
        d.plan().close()


@pytest.mark.slow
def test_the_valid_diagram_of_the_property_test_is_valid():
    r = cosim.loads(VALID).run()
    assert r.ok and r.columns == ["src.y", "integ.y"]
