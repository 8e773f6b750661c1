"""A YAML text is parsed once per process; every reader gets a document of its own."""

from __future__ import annotations

import copy

import cosim
from cosim.diagram import located
from cosim.diagram.located import parse_yaml, read_yaml


def test_each_reader_gets_its_own_copy_of_a_parsed_text():
    text = "blocks:\n  a: {type: Gain, parameters: {k: 2.0}}\n"
    first = parse_yaml(text, "part.yaml")
    first.data["blocks"]["a"]["parameters"]["k"] = 99.0     # what overrides do in place
    first.locations[("blocks", "b")] = first.locations[("blocks", "a")]
    second = parse_yaml(text, "part.yaml")
    assert second.data == {"blocks": {"a": {"type": "Gain", "parameters": {"k": 2.0}}}}
    assert ("blocks", "b") not in second.locations
    assert str(second.where(("blocks", "a", "parameters", "k"))) == "part.yaml:2:32"   # the key k
    # The same text under another file name is located in that file.
    assert parse_yaml(text, "other.yaml").where(("blocks", "a")).file == "other.yaml"


def test_a_file_edited_between_two_reads_is_read_anew(tmp_path):
    path = tmp_path / "part.yaml"
    path.write_text("k: 1.0\n")
    assert read_yaml(path).data == {"k": 1.0}
    path.write_text("k: 2.0\n")
    assert read_yaml(path).data == {"k": 2.0}


def test_the_kept_documents_are_bounded():
    for i in range(located.PARSED_KEPT + 10):
        parse_yaml(f"k: {i}\n", "bounded.yaml")
    assert len(located._PARSED) <= located.PARSED_KEPT


def test_a_copied_document_shares_no_data_with_the_original():
    doc = parse_yaml("a: {b: [1, 2]}\n", "x.yaml")
    twin = copy.deepcopy(doc)
    twin.data["a"]["b"].append(3)
    twin.locations[("c",)] = doc.locations[("a",)]
    assert doc.data == {"a": {"b": [1, 2]}} and ("c",) not in doc.locations
    assert twin.where(("a", "b", 1)) == doc.where(("a", "b", 1))


def test_a_diagram_loaded_twice_with_different_overrides_keeps_each_value(msd_path):
    text = f"""
time: {{start: 0, stop: 0.01, step: 0.001}}
blocks:
  plant: {{fmu: {msd_path}, parameters: {{k: 50.0}}}}
"""
    a = cosim.loads(text, {"blocks.plant.parameters.k": 10.0})
    b = cosim.loads(text)
    assert a.blocks[0].parameters["k"] == 10.0
    assert b.blocks[0].parameters["k"] == 50.0
