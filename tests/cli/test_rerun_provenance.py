"""run.json records the sha256 of every file a block read (an FMU, its sources, a
recorded profile); ``cosim rerun`` names each one that changed since the run."""

from __future__ import annotations

import json
import shutil

import pytest

from cosim.cli import main
from cosim.files import content_sha256

from ..conftest import ROOT

DIAGRAM = """
time: {{start: 0, stop: 0.05, step: 0.001}}
blocks:
  plant:
    fmu: {fmu}
    parameters: {{m: 1.0, k: 100.0, c: 0.5, x0: 0.1}}
  hand:
    type: RecordedForce
    parameters: {{file: force.csv}}
"""


@pytest.fixture
def experiment(tmp_path):
    """A diagram reading an FMU from its sources and a CSV profile, both copies."""
    sources = tmp_path / "msd"
    shutil.copytree(ROOT / "fmus" / "msd", sources)
    (tmp_path / "force.csv").write_text("time,F_x,F_y\n0,1,0\n1,2,0\n")
    path = tmp_path / "diagram.yaml"
    path.write_text(DIAGRAM.format(fmu=sources))
    return path


def run(*argv) -> int:
    return main([*argv, "--no-report", "--quiet"])


def test_run_json_holds_the_sha256_of_every_file_read(experiment, tmp_path):
    assert run("run", str(experiment), "--out", str(tmp_path / "a")) == 0
    files = json.loads((tmp_path / "a" / "run.json").read_text())["files_read"]
    assert set(files) == {"plant.fmu", "hand.file"}
    assert files["hand.file"]["path"] == str(tmp_path / "force.csv")
    assert files["hand.file"]["sha256"] == content_sha256(tmp_path / "force.csv")
    assert files["plant.fmu"]["path"] == str(tmp_path / "msd")      # the sources as named
    assert files["plant.fmu"]["sha256"] == content_sha256(tmp_path / "msd")


def test_rerun_names_each_file_that_changed_and_only_those(experiment, tmp_path, capsys):
    assert run("run", str(experiment), "--out", str(tmp_path / "a")) == 0
    capsys.readouterr()
    assert run("rerun", str(tmp_path / "a"), "--out", str(tmp_path / "b")) == 0
    assert "changed since the run" not in capsys.readouterr().err     # nothing changed
    source = tmp_path / "msd" / "sources" / "msd_model.c"
    source.write_text(source.read_text() + "\n/* edited after the run */\n")
    (tmp_path / "force.csv").write_text("time,F_x,F_y\n0,3,0\n1,2,0\n")
    assert run("rerun", str(tmp_path / "a"), "--out", str(tmp_path / "c")) == 0
    err = capsys.readouterr().err
    assert f"plant.fmu: {tmp_path / 'msd'} changed since the run" in err
    assert f"hand.file: {tmp_path / 'force.csv'} changed since the run" in err
    assert err.count("changed since the run") == 2


def test_a_file_gone_since_the_run_is_named(experiment, tmp_path, capsys):
    assert run("run", str(experiment), "--out", str(tmp_path / "a")) == 0
    (tmp_path / "force.csv").unlink()
    capsys.readouterr()
    run("rerun", str(tmp_path / "a"), "--out", str(tmp_path / "b"))   # fails: no file
    assert f"hand.file: {tmp_path / 'force.csv'} is gone since the run" in capsys.readouterr().err


def test_a_folders_hash_sees_a_renamed_file_and_not_a_touched_one(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "a.c").write_text("int a;\n")
    before = content_sha256(tmp_path / "d")
    (tmp_path / "d" / "a.c").touch()
    assert content_sha256(tmp_path / "d") == before
    (tmp_path / "d" / "a.c").rename(tmp_path / "d" / "b.c")
    assert content_sha256(tmp_path / "d") != before
