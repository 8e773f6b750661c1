"""Every read is bounded: devices, FIFOs and oversized files are refused before they are
read, an alias of a long string or a bomb in a --set value stops at the budget, and a
size that allocates is checked before it does."""

from __future__ import annotations

import os

import pytest

import cosim
from cosim.block import MAX_STATE_VALUES
from cosim.diagram.located import MAX_TEXT, MAX_WRITTEN
from cosim.diagram.overrides import split_override
from cosim.errors import CosimError, DiagramError
from cosim.files import DOCUMENT_LIMIT, InputFileError, read_bounded

SINE = "time: {stop: 1, step: 0.1}\nblocks: {s: {type: Sine}}\n"


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "part.yaml"
    os.mkfifo(path)
    return path


def test_a_device_and_a_fifo_are_refused_without_being_opened(fifo):
    for path in ("/dev/zero", fifo):    # opening the FIFO would block: this must not hang
        with pytest.raises(InputFileError, match="not a regular file"):
            read_bounded(path)
    with pytest.raises(DiagramError, match="it is a FIFO, not a regular file"):
        cosim.load(fifo)


def test_an_include_or_a_use_of_a_device_is_located_at_the_line_that_names_it(tmp_path, fifo):
    (tmp_path / "inc.yaml").write_text("include: /dev/zero\n" + SINE)
    with pytest.raises(DiagramError) as err:
        cosim.load(tmp_path / "inc.yaml")
    problem = err.value.problems[0]
    assert "cannot read /dev/zero: it is a device" in problem.message
    assert (problem.location.file, problem.location.line) == (str(tmp_path / "inc.yaml"), 1)
    (tmp_path / "use.yaml").write_text(f"time: {{stop: 1, step: 0.1}}\nblocks:\n  s:\n"
                                       f"    use: {fifo}\n")
    with pytest.raises(DiagramError) as err:
        cosim.load(tmp_path / "use.yaml")
    assert err.value.problems[0].path == ("blocks", "s", "use")
    assert "FIFO" in err.value.problems[0].message
    with pytest.raises(DiagramError, match="it is a device"):
        cosim.load(tmp_path / "use.yaml", {"blocks.s.use": "/dev/urandom"})


def test_a_data_file_that_is_a_device_is_the_parameters_error(tmp_path):
    (tmp_path / "rf.yaml").write_text("time: {stop: 1, step: 0.1}\nblocks:\n  hand:\n"
                                      "    type: RecordedForce\n    parameters: {file: /dev/zero}\n")
    with pytest.raises(CosimError) as err:
        cosim.load(tmp_path / "rf.yaml").plan()
    assert "cannot read /dev/zero: it is a device" in str(err.value)
    assert "blocks.hand.parameters.file" in str(err.value)


def test_a_document_larger_than_its_limit_is_refused_by_size(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text(SINE + "#" * DOCUMENT_LIMIT + "\n")
    with pytest.raises(DiagramError, match=f"larger than the {DOCUMENT_LIMIT // 2**20} MiB"):
        cosim.load(path)


def test_a_document_of_too_many_written_values_is_refused_before_the_parse():
    """A 300 000-element vector: refused by the libyaml pre-scan at the line that holds
    it (the round-trip parse would have taken minutes); a text whose separators are
    in a comment only is not refused."""
    vector = ", ".join(["1.5"] * 300_000)
    text = ("time: {start: 0, stop: 1, step: 0.1}\nblocks:\n"
            f"  c: {{type: Constant, parameters: {{value: [{vector}]}}}}\n")
    with pytest.raises(DiagramError, match=f"holds more than {MAX_WRITTEN:,} values as "
                                           r"written \(value 200,001 is at line 3\)"):
        cosim.loads(text, name="big.yaml")
    commented = ("# " + "," * 300_000 + "\ntime: {start: 0, stop: 1, step: 0.1}\n"
                 "blocks:\n  c: {type: Constant}\n")
    cosim.loads(commented).validate()


def test_an_alias_of_a_long_string_stops_at_the_text_budget():
    long = "x" * (1 << 20)
    text = SINE + f"a: &s {long}\nb: [" + ", ".join(["*s"] * (MAX_TEXT // len(long) + 1)) + "]\n"
    with pytest.raises(DiagramError, match="MiB of text"):
        cosim.loads(text, name="strings.yaml")


def test_a_bomb_in_a_set_value_names_the_override():
    levels = ["&a0 [1,1,1,1,1,1,1,1,1,1]"] + [
        f"&a{k} [" + ",".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, 6)]
    with pytest.raises(DiagramError) as err:
        split_override("blocks.s.parameters.amplitude=[" + ", ".join(levels) + ", *a5]")
    assert "the value of blocks.s.parameters.amplitude expands to more than" in str(err.value)
    # an ordinary value reads as before
    assert split_override("blocks.s.parameters.amplitude=[1, 2.5e-3, true, ~]")[1] == \
        [1, 0.0025, True, None]


def test_sizes_that_allocate_are_checked_before_they_do():
    doc = ("time: {stop: 1, step: 0.001}\nblocks:\n"
           "  d: {type: DelayLine, parameters: {channels: 4, max_delay: 1.0e9}}\n"
           "  m: {type: Measurement, parameters: {channels: 1000000000}}\n")
    with pytest.raises(CosimError) as err:
        cosim.loads(doc, name="big.yaml").plan()
    text = str(err.value)
    assert "would hold 4,000,000,000,009 state values" in text and f"{MAX_STATE_VALUES:,}" in text
    assert "channels = 1,000,000,000 makes signal 'u' longer than" in text


def test_a_foreign_file_named_as_a_diagram_or_table_is_not_quoted(tmp_path):
    secret = "sEcReT:*:20228:0:99999:7:::"
    (tmp_path / "secret").write_text(secret + "\n")
    (tmp_path / "inc.yaml").write_text(f"include: {tmp_path / 'secret'}\n" + SINE)
    with pytest.raises(DiagramError) as err:
        cosim.load(tmp_path / "inc.yaml")
    assert "sEcReT" not in str(err.value) and "unknown key (not quoted" in str(err.value)
    (tmp_path / "rf.yaml").write_text("time: {stop: 1, step: 0.1}\nblocks:\n  hand:\n"
                                      f"    type: RecordedForce\n    parameters: {{file: "
                                      f"{tmp_path / 'secret'}}}\n")
    with pytest.raises(CosimError) as err:
        cosim.load(tmp_path / "rf.yaml").plan()
    assert "sEcReT" not in str(err.value) and "has no column(s)" in str(err.value)
    # a misspelt key of a diagram is still quoted, with its suggestion
    with pytest.raises(DiagramError, match="unknown key 'blcks' \\(did you mean 'blocks'"):
        cosim.loads("time: {stop: 1, step: 0.1}\nblcks: {}\n")
