"""The ``cosim`` command: run, validate, info, and its exit codes.

Most tests call :func:`cosim.cli.main` in-process and read what it printed
with ``capsys``; a few run ``python -m cosim.cli`` in a subprocess to check the
exit codes the shell sees. Exit codes: 0 success, 1 the run failed, 2 the
diagram or the command line is invalid.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.cli import main

from ..conftest import ROOT

OSC = ROOT / "diagrams" / "examples" / "oscillator.yaml"
MSD_EXAMPLE = ROOT / "diagrams" / "examples" / "msd.yaml"
MSD = ROOT / "fmus" / "msd"


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def run_json(out: Path) -> dict:
    return json.loads((out / "run.json").read_text())


def same_frame(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Equal columns and bit-identical values."""
    assert list(a.columns) == list(b.columns)
    assert a.shape == b.shape
    assert a.to_numpy(dtype=float).tobytes() == b.to_numpy(dtype=float).tobytes()


@pytest.fixture(scope="module")
def oscillator():
    """The oscillator example run in-process, as the reference for the CLI's files."""
    return cosim.load(OSC).run()


# Free unit mass on a spring (k = 100, no damping), from x0 = 0.1; at t = 0.3 s an
# event sets the mass to 0, the FMU's next doStep returns fmi2Error.
FAULT = """
time: {{start: 0.0, stop: 1.0, step: 0.01}}
blocks:
  plant:
    fmu: {msd}
    parameters: {{k: 100.0, c: 0.0, x0: 0.1}}
{events}
"""
EVENT = """events:
  - {at: 0.3, block: plant, parameter: m, value: 0.0}
"""


@pytest.fixture
def fault(tmp_path) -> Path:
    return write(tmp_path, "fault.yaml", FAULT.format(msd=MSD, events=EVENT))


@pytest.fixture
def broken(tmp_path) -> Path:
    return write(tmp_path, "broken.yaml", """
        time: {start: 0.0, stop: 1.0, step: 0.1}
        blocks:
          src: {type: Constant}
          sum: {type: Integrator}
        connections:
          - {from: src.y, to: sum.w}
        """)


# ============================================================================ run

@pytest.mark.slow
def test_run_writes_the_time_series_and_run_json(tmp_path, capsys, oscillator):
    out = tmp_path / "out"
    assert main(["run", str(OSC), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("ok: 10000 steps of 0.0005 s (0 -> 5 s)")
    assert "energy into plant.flange" in printed and "energy into coupling.flange" in printed
    assert f"wrote {out}/" in printed
    assert sorted(p.name for p in out.iterdir()) == [".cosim-run", "audit.json", "report.html",
                                                     "report.md",
                                                     "run.json", "timeseries.parquet"]

    df = pd.read_parquet(out / "timeseries.parquet")
    assert df.columns[0] == "time"
    assert list(df.columns[1:]) == oscillator.columns
    assert {"plant.x", "plant.v", "plant.F", "coupling.F", "coupling.v"} <= set(df.columns)
    same_frame(df, oscillator.df)
    assert df["time"].iloc[-1] == 5.0 and len(df) == 10001

    info = run_json(out)
    assert info["status"] == "ok"
    assert info["error"] is None and info["error_at"] is None
    assert re.fullmatch(r"[0-9a-f]{64}", info["diagram_sha256"])
    assert info["diagram_sha256"] == cosim.load(OSC).digest()
    assert info["diagram"] == str(OSC)
    assert info["steps"] == 10000 and info["samples"] == 10001
    assert isinstance(info["wall_time_s"], float) and 0 < info["wall_time_s"] < 60
    assert info["versions"]["fmpy"] == metadata.version("fmpy")
    assert info["versions"]["numpy"] == np.__version__
    assert info["overrides"] == {}
    assert info["time"] == {"start": 0.0, "stop": 5.0, "step": 0.0005}
    assert info["evaluation_order"] == ["plant", "coupling"]
    assert set(info["port_energy_J"]) == {"plant.flange", "coupling.flange"}
    assert info["port_energy_J"] == oscillator.port_energy
    # The plant starts with 0.125 J of kinetic energy and hands most of it over.
    assert -0.125 < info["port_energy_J"]["plant.flange"] < -0.1
    assert info["bonds"] == {"plant_coupling": ["plant.flange", "coupling.flange"]}


def test_run_csv_round_trips_to_the_same_numbers(tmp_path, capsys, oscillator):
    out = tmp_path / "csv"
    assert main(["run", str(OSC), "--out", str(out), "--csv"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".cosim-run", "audit.json", "report.html",
                                                     "report.md",
                                                     "run.json", "timeseries.csv"]
    df = pd.read_csv(out / "timeseries.csv")
    same_frame(df, oscillator.df)


def test_set_and_stop_time(tmp_path, capsys, oscillator):
    out = tmp_path / "out"
    code = main(["run", str(OSC), "--out", str(out), "--stop-time", "1.0",
                 "--set", "blocks.plant.parameters.v0=0.25",
                 "--set", "blocks.coupling.parameters.k=100"])
    assert code == 0
    info = run_json(out)
    assert info["overrides"] == {"blocks.plant.parameters.v0": 0.25,
                                 "blocks.coupling.parameters.k": 100}
    assert info["time"]["stop"] == 1.0
    assert info["steps"] == 2000 and info["samples"] == 2001
    assert info["diagram_sha256"] != cosim.load(OSC).digest()
    df = pd.read_parquet(out / "timeseries.parquet")
    assert len(df) == 2001 and df["time"].iloc[-1] == 1.0
    assert df["plant.v"].iloc[0] == 0.25
    expected = cosim.load(OSC, overrides={"blocks.plant.parameters.v0": 0.25,
                                          "blocks.coupling.parameters.k": 100}).run(stop_time=1.0)
    same_frame(df, expected.df)
    # Half the initial speed, a quarter of the stiffness: not the default run.
    assert not np.allclose(df["plant.x"], oscillator.df["plant.x"].iloc[:2001])
    # A unit mass on the coupling's 100 N/m spring and 0.8 N.s/m damper (the plant's
    # own k and c are 0), from x = 0 at 0.25 m/s: the damped free oscillation,
    # within 1 % of its amplitude (explicit coupling at h = 0.5 ms).
    t = df["time"].to_numpy()
    zeta, wn = 0.8 / (2 * math.sqrt(100.0)), 10.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    decay = np.exp(-zeta * wn * t)
    v = 0.25 * decay * (np.cos(wd * t) - zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    x = 0.25 / wd * decay * np.sin(wd * t)
    assert np.max(np.abs(df["plant.v"] - v)) < 0.01 * 0.25
    assert np.max(np.abs(df["plant.x"] - x)) < 0.01 * 0.25 / wd


def test_run_refuses_a_non_empty_out_without_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    (out / "sub").mkdir()
    (out / "sub" / "data.csv").write_text("1,2")
    assert main(["run", str(OSC), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not written by cosim" in err and str(out) in err
    # --force replaces only a folder cosim wrote: the user's files stay
    assert main(["run", str(OSC), "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "--force replaces only a folder cosim wrote" in err
    assert (out / "keep.txt").read_text() == "precious"
    assert (out / "sub" / "data.csv").read_text() == "1,2"


def test_force_never_replaces_a_folder_of_runs_or_the_diagrams_folder(tmp_path, capsys):
    diagram = tmp_path / "here" / "osc.yaml"
    diagram.parent.mkdir()
    diagram.write_text(OSC.read_text().replace("../parts/", f"{OSC.parent.parent}/parts/"))
    runs = tmp_path / "runs"
    assert main(["run", str(diagram), "--out", str(runs / "a"), "--quiet", "--no-report"]) == 0
    assert (runs / "a" / ".cosim-run").is_file()       # cosim's own folders carry it
    for target in (runs, diagram.parent):
        assert main(["run", str(diagram), "--out", str(target), "--force", "--quiet"]) == 2
    assert "holds the diagram" in capsys.readouterr().err
    assert diagram.is_file() and (runs / "a" / "run.json").is_file()
    # a run folder cosim wrote is replaced whole, never merged
    (runs / "a" / "stale.txt").write_text("old")
    assert main(["run", str(diagram), "--out", str(runs / "a"), "--force", "--quiet",
                 "--no-report"]) == 0
    assert not (runs / "a" / "stale.txt").exists() and (runs / "a" / "run.json").is_file()


def test_run_into_an_existing_empty_out_is_fine(tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["run", str(MSD_EXAMPLE), "--out", str(out), "--stop-time", "0.1"]) == 0
    assert run_json(out)["samples"] == 101


@pytest.mark.slow
def test_a_failing_run_exits_1_and_keeps_what_was_recorded(tmp_path, capsys, fault):
    out = tmp_path / "out"
    assert main(["run", str(fault), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert captured.out.startswith("failed:")
    assert "error: block 'plant' at t = 0.3 s" in captured.err
    info = run_json(out)
    assert info["status"] == "failed"
    assert info["error_at"]["block"] == "plant"
    assert info["error_at"]["time_s"] == pytest.approx(0.3, abs=1e-12)
    assert info["error_at"]["step"] == 30
    assert "fmi2DoStep returned Error" in info["error"]
    df = pd.read_parquet(out / "timeseries.parquet")
    assert len(df) > 0
    assert np.all(np.isfinite(df.to_numpy(dtype=float)))
    assert df["time"].iloc[-1] < 0.3 and df["time"].iloc[-1] == pytest.approx(0.29)
    assert info["samples"] == len(df) == 30
    # Up to the fault, the recording is the run without the event, bit for bit.
    healthy = cosim.loads(FAULT.format(msd=MSD, events="")).run()
    assert healthy.ok
    same_frame(df, healthy.df.iloc[:len(df)].reset_index(drop=True))


def test_a_failing_run_with_csv_keeps_finite_rows(tmp_path, capsys, fault):
    out = tmp_path / "out"
    assert main(["run", str(fault), "--out", str(out), "--csv"]) == 1
    df = pd.read_csv(out / "timeseries.csv")
    assert len(df) == 30 and np.all(np.isfinite(df.to_numpy(dtype=float)))
    assert run_json(out)["status"] == "failed"


def test_run_errors_in_the_diagram_or_the_command_line_exit_2(tmp_path, capsys, broken):
    out = tmp_path / "out"
    assert main(["run", str(broken), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{broken}:6:" in err and "sum" in err
    assert not out.exists()

    assert main(["run", str(OSC), "--out", str(out), "--set", "noequals"]) == 2
    assert "has no '='" in capsys.readouterr().err
    assert main(["run", str(OSC), "--out", str(out),
                 "--set", "blocks.plant.paramters.k=1"]) == 2
    assert "did you mean 'parameters'" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "nothere.yaml"), "--out", str(out)]) == 2
    assert "diagram file not found" in capsys.readouterr().err
    assert not out.exists()


# ============================================================================ validate

@pytest.mark.parametrize("diagram, order", [(OSC, "plant -> coupling"), (MSD_EXAMPLE, "plant")])
def test_validate_the_examples(diagram, order, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # validating writes nothing
    assert main(["validate", str(diagram)]) == 0
    printed = capsys.readouterr().out
    assert f"{diagram}: valid:" in printed
    assert f"evaluation order: {order}\n" in printed
    assert list(tmp_path.iterdir()) == []


def test_validate_a_broken_diagram_exits_2_and_names_the_line(capsys, broken):
    assert main(["validate", str(broken)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("error: ")
    assert f"{broken}:6:" in captured.err


def test_validate_with_a_bad_set(capsys):
    assert main(["validate", str(OSC), "--set", "time.step=0"]) == 2
    assert "time.step" in capsys.readouterr().err


# ============================================================================ info

SECTIONS = ("signals:", "parameters:", "power ports:", "energy outputs:")


def table_rows(text: str, header: str) -> list[list[str]]:
    """Rows (split on whitespace) of the table printed after the line ``header:``."""
    lines = text.splitlines()
    rows = []
    for line in lines[lines.index(header + ":") + 2:]:  # skip the column header
        if not line.strip() or line.startswith(SECTIONS):
            break
        rows.append(line.split())
    return rows


def test_info_on_a_source_fmu(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["info", "fmus/msd"]) == 0
    text = capsys.readouterr().out
    assert "FMI 2.0" in text.splitlines()[0]
    signals = {row[1]: row for row in table_rows(text, "signals")}
    for name, direction, unit in [("F", "input", "N"), ("x", "output", "m"),
                                  ("v", "output", "m/s"), ("a", "output", "m/s2"),
                                  ("E_stored", "output", "J"),
                                  ("E_dissipated", "output", "J"), ("E_port", "output", "J")]:
        assert signals[name][0] == direction and signals[name][3] == unit, signals[name]
    params = {row[0]: row for row in table_rows(text, "parameters")}
    assert list(params) == ["m", "k", "c", "x0", "v0", "n_substeps", "clamp_to_rest"]
    assert params["m"][1:3] == ["1.0", "kg"]
    assert params["k"][1:3] == ["100.0", "N/m"]
    assert params["c"][1:3] == ["0.5", "N.s/m"]
    assert params["x0"][1:3] == ["0.1", "m"]
    assert params["v0"][1:3] == ["0.0", "m/s"]
    assert params["n_substeps"][1] == "10"
    assert params["clamp_to_rest"][1] == "False"


def test_info_on_a_block_type(capsys):
    assert main(["info", "SpringDamper"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("block type SpringDamper:")
    params = {row[0]: row for row in table_rows(text, "parameters")}
    assert params["k"][1:3] == ["100.0", "N/m"]
    assert params["c"][1:3] == ["0.0", "N.s/m"]
    assert params["s0"][1:3] == ["0.0", "m"]
    ports = table_rows(text, "power ports")
    assert ports == [["flange", "LinearMechanicalPort", "F", "v"]]
    signals = {row[1]: row for row in table_rows(text, "signals")}
    assert signals["v"][0] == "input" and signals["F"][0] == "output"


def test_info_on_an_unknown_type_exits_2(capsys):
    assert main(["info", "Sprin"]) == 2
    err = capsys.readouterr().err
    assert "unknown block type 'Sprin'" in err


def test_info_on_a_misspelt_type_suggests_the_type_it_is_a_prefix_of(capsys):
    assert main(["info", "Sprin"]) == 2
    assert "did you mean 'SpringDamper'" in capsys.readouterr().err


def test_info_on_a_diagram_lists_its_blocks(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["info", "diagrams/examples/oscillator.yaml"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("diagram diagrams/examples/oscillator.yaml: 2 blocks, "
                           "order plant -> coupling")
    heads = [line for line in text.splitlines() if re.match(r"^\w+: ", line)]
    assert heads[0].startswith("plant: FMU msd") and "FMI 2.0" in heads[0]
    assert "coupling: SpringDamper" in heads
    # The diagram's values, not the FMU's defaults (k: 0.0, v0: 0.5 in the file).
    plant = text.split("\n\ncoupling:")[0]
    params = {row[0]: row for row in table_rows(plant, "parameters")}
    assert params["k"][1] == "0.0" and params["v0"][1] == "0.5"


# ============================================================================ subprocess

def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in
                                                       [env.get("PYTHONPATH")] if p])
    env.pop("COSIM_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_exit_codes_seen_by_the_shell(tmp_path, broken, fault):
    ok = cli("validate", str(OSC))
    assert ok.returncode == 0, ok.stderr
    assert "evaluation order: plant -> coupling" in ok.stdout

    bad = cli("validate", str(broken))
    assert bad.returncode == 2
    assert f"{broken}:6:" in bad.stderr

    out = tmp_path / "out"
    failed = cli("run", str(fault), "--out", str(out))
    assert failed.returncode == 1, failed.stderr
    assert "block 'plant' at t = 0.3 s" in failed.stderr
    assert run_json(out)["status"] == "failed"

    usage = cli("run")
    assert usage.returncode == 2
    assert "usage:" in usage.stderr


@pytest.mark.slow
def test_audit_recomputes_the_recorded_audit_and_report_rebuilds_the_reports(tmp_path):
    import json
    out = tmp_path / "run"
    assert main(["run", str(ROOT / "diagrams/teleop/lee_li_contact.yaml"), "--out", str(out),
                 "--stop-time", "1.0", "--quiet"]) == 0
    first = json.loads((out / "audit.json").read_text())
    (out / "report.html").unlink()
    assert main(["audit", str(out)]) == 0
    again = json.loads((out / "audit.json").read_text())
    assert again == first
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").stat().st_size > 10_000


@pytest.mark.slow
def test_audit_exits_1_when_a_check_fails(tmp_path):
    diagram = tmp_path / "negative.yaml"
    diagram.write_text("""
time: {start: 0, stop: 1, step: 0.001}
blocks:
  mass: {type: Mass, parameters: {m: 1.0, v0: 1.0}}
  damper: {type: SpringDamper, parameters: {k: 0.0, c: -1.0}}
bonds:
  - {between: [mass.flange, damper.flange]}
audit:
  groups:
    damper: {blocks: [damper], storage: []}
""")
    out = tmp_path / "run"
    assert main(["run", str(diagram), "--out", str(out), "--no-report"]) == 1
    assert not (out / "report.html").exists() and (out / "audit.json").exists()
    assert main(["audit", str(out)]) == 1
    assert main(["audit", str(tmp_path / "nothing")]) == 2


def test_a_failed_coupling_check_warns_and_fails_only_under_strict(tmp_path, capsys):
    """The oscillator under Jacobi creates energy: a warning with its cure, exit 0; with
    --strict, exit 1, from cosim run and from cosim audit alike."""
    diagram = tmp_path / "jacobi.yaml"
    diagram.write_text("""
time: {start: 0, stop: 2, step: 0.001}
algorithm: jacobi
blocks:
  mass: {type: Mass, parameters: {m: 1.0, v0: 1.0}}
  spring: {type: SpringDamper, parameters: {k: 400.0}}
bonds:
  - {between: [mass.flange, spring.flange], name: b}
""")
    out = tmp_path / "run"
    assert main(["run", str(diagram), "--out", str(out), "--no-report"]) == 0
    text = capsys.readouterr().out
    assert re.search(r"^bond  b  created [0-9.]+ J .*coupling FAIL \(balance/balance\)  "
                     r"ECCO [0-9.e+-]+ %$", text,
                     re.MULTILINE)
    assert re.search(r"^warning: bond b: the sampled coupling created .* cure: a smaller "
                     r"time.step", text, re.MULTILINE)
    # the spring's own books close (its sampled input against its storage): the created
    # energy is the bond's alone
    assert json.loads((out / "audit.json").read_text())["summary"]["warnings"] == \
        ["bonds.b.coupling"]
    assert main(["audit", str(out)]) == 0
    assert main(["audit", str(out), "--strict"]) == 1
    assert main(["run", str(diagram), "--out", str(out), "--force", "--no-report",
                 "--quiet", "--strict"]) == 1


def test_cosim_info_prints_integers_as_integers_and_names_an_fmu_once(capsys):
    assert main(["info", "DelayLine"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^ *channels +1 *$", out, re.MULTILINE)
    assert main(["info", str(ROOT / "diagrams" / "examples" / "msd.yaml")]) == 0
    out = capsys.readouterr().out
    assert "plant: FMU msd (FMI 2.0" in out and "msd msd" not in out


def test_an_audit_of_a_recording_with_nan_says_unverified_not_pass(tmp_path, capsys):
    """A CSV recording edited to hold NaN (an older run.json without file hashes): the
    figures are NaN, so the checks are unverified with the reason, never PASS."""
    out = tmp_path / "run"
    assert main(["run", str(OSC), "--out", str(out), "--csv", "--quiet", "--no-report"]) == 0
    capsys.readouterr()
    df = pd.read_csv(out / "timeseries.csv")
    df.loc[len(df) // 2:, "coupling.E_spring"] = np.nan   # the spring's own view of its port
    df.to_csv(out / "timeseries.csv", index=False)
    info = run_json(out)
    del info["files"]
    (out / "run.json").write_text(json.dumps(info))
    assert main(["audit", str(out)]) == 0                 # no passivity check failed
    assert main(["audit", str(out), "--strict"]) == 1
    text = capsys.readouterr().out
    assert re.search(r"^bond  plant_coupling  created nan J .*coupling UNVERIFIED", text,
                     re.MULTILINE), text
    audit = json.loads((out / "audit.json").read_text())
    check = audit["bonds"]["plant_coupling"]["checks"]["coupling"]
    assert check["status"] == "unverified" and "not a number" in check["evidence"]["blind"]
    assert audit["blocks"]["coupling"]["checks"]["balance"]["status"] == "unverified"


@pytest.mark.parametrize("workers", ["0", "-1", "two"])
def test_sweep_workers_must_be_a_whole_number_of_at_least_one(workers, capsys):
    with pytest.raises(SystemExit) as info:
        main(["sweep", str(OSC), "--workers", workers])
    assert info.value.code == 2
    assert "--workers" in capsys.readouterr().err
