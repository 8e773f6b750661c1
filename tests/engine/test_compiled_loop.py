"""The compiled loop against the Python loop: same bits, same errors, clear fallbacks."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import cosim
from cosim import Block, Parameter, Signal
from cosim.cli import main
from cosim.errors import DiagramError
from cosim.kernel import kernel

from ..conftest import ROOT


def both(text: str, **run):
    """The diagram run by the Python loop and by the compiled loop."""
    diagram = cosim.loads(text)
    slow = diagram.run(engine="python", **run)
    fast = diagram.run(engine="compiled", **run)
    assert slow.engine == "python" and fast.engine == "compiled"
    return slow, fast


def assert_same_bits(slow, fast):
    assert slow.status == fast.status and slow.steps == fast.steps
    assert slow.columns == fast.columns
    assert slow.data.shape == fast.data.shape
    assert np.array_equal(slow.data.view(np.uint64), fast.data.view(np.uint64))
    assert np.array_equal(slow.times, fast.times)
    for port, energy in slow.port_energy.items():
        assert np.float64(energy).view(np.uint64) == \
            np.float64(fast.port_energy[port]).view(np.uint64), port


class Blowup(Block):
    """Outputs 1/(t0 - t): a NaN-free kernel that goes infinite, then NaN, at t0."""

    type_name = "test.Blowup"
    parameters = (Parameter("t0", 0.5, "s"),)
    outputs = (Signal("y"),)

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        d = p[0] - t
        y[0] = (1.0 / d if d != 0.0 else np.inf) * (0.0 if d < 0.0 else 1.0)

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        pass


class PlainGain(Block):
    """A block whose step functions are plain Python (no kernel)."""

    type_name = "test.PlainGain"
    inputs = (Signal("u", default=0.0),)
    outputs = (Signal("y", feedthrough=True),)

    @staticmethod
    def output(t, u, x, p, y):
        y[0] = 2.0 * u[0]

    @staticmethod
    def update(t, h, u, x, p):
        pass


cosim.register_block(Blowup)
cosim.register_block(PlainGain)


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ["msd_path", "msd3_path"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmus_with_events_integers_and_booleans_give_the_same_bits(fixture, algorithm,
                                                                   request):
    path = request.getfixturevalue(fixture)
    slow, fast = both(f"""
time: {{start: 0.0, stop: 2.0, step: 0.001}}
algorithm: {algorithm}
blocks:
  a: {{fmu: {path}, parameters: {{x0: 0.1, k: 50.0, c: 0.2, n_substeps: 3}}}}
  b: {{fmu: {path}, step: 0.004, parameters: {{k: 20.0, c: 0.1}}}}
  held: {{fmu: {path}, parameters: {{clamp_to_rest: true, x0: 0.1}}}}
connections:
  - {{from: a.x, to: b.F, gain: 30.0, check_units: false}}
events:
  - {{at: 0.7, block: a, parameter: c, value: 1.5}}
  - {{at: 1.3, block: a, input: F, value: 2.0}}
""")
    assert_same_bits(slow, fast)
    assert "a.n_steps" in slow.columns and "held.moving" in slow.columns
    assert fast["a.n_steps"][-1] == 2000 and np.all(fast["held.moving"] == 0)
    assert np.ptp(fast["b.x"]) > 1e-3  # the chain really moved b


@pytest.mark.slow
@pytest.mark.parametrize("substeps", [1, 4])
def test_model_exchange_fmus_integrated_in_the_compiled_loop_give_the_same_bits(msd_path,
                                                                             substeps):
    slow, fast = both(f"""
time: {{start: 0.0, stop: 2.0, step: 0.001}}
blocks:
  plant: {{fmu: {msd_path}, fmi_type: ModelExchange, substeps: {substeps},
          parameters: {{x0: 0.1, k: 80.0, c: 0.4}}}}
  held: {{fmu: {msd_path}, fmi_type: ModelExchange, step: 0.004,
         parameters: {{x0: 0.1, clamp_to_rest: true}}}}
  push: {{type: Sine, parameters: {{amplitude: 0.5}}}}
connections:
  - {{from: push.y, to: plant.F}}
events:
  - {{at: 0.5, block: plant, parameter: c, value: 1.0}}
""")
    assert_same_bits(slow, fast)
    assert np.all(fast["held.x"] == 0.1) and np.ptp(fast["plant.x"]) > 0.1


@pytest.mark.slow
def test_a_model_exchange_error_inside_the_compiled_loop_is_the_same_located_error(msd_path):
    slow, fast = both(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  plant: {{fmu: {msd_path}, fmi_type: ModelExchange}}
events:
  - {{at: 0.3, block: plant, parameter: m, value: 0.0}}
""")
    assert fast.status == "failed" and str(fast.error) == str(slow.error)
    assert fast.error.block == "plant" and "fmi2" in str(fast.error)
    assert_same_bits(slow, fast)


@pytest.mark.slow
def test_native_blocks_multi_rate_groups_and_gains_give_the_same_bits():
    slow, fast = both("""
time: {start: 0.0, stop: 3.0, step: 0.0005}
blocks:
  push: {type: Sine, parameters: {amplitude: 2.0, frequency: 1.5}}
  mass: {type: Mass, parameters: {m: 0.7, v0: 0.3}}
  spring: {type: SpringDamper, parameters: {k: 300.0, c: 0.6}}
  filter: {type: LowPass, step: 0.002, parameters: {cutoff: 20.0}}
  late: {type: DelayLine, parameters: {delay: 0.0123}}
  scale: {type: Gain, parameters: {k: -0.5}}
bonds:
  - {between: [mass.flange, spring.flange]}
connections:
  - {from: mass.v, to: filter.u, check_units: false}
  - {from: filter.y, to: late.u}
  - {from: late.y, to: scale.u, gain: 3.0}
events:
  - {at: 1.2345, block: spring, parameter: c, value: 2.0}
""")
    assert_same_bits(slow, fast)


def test_an_fmu_error_inside_the_compiled_loop_is_the_same_located_error(msd_path):
    slow, fast = both(f"""
time: {{start: 0, stop: 1, step: 0.01}}
blocks:
  plant: {{fmu: {msd_path}}}
events:
  - {{at: 0.3, block: plant, parameter: m, value: 0.0}}
""")
    assert fast.status == "failed"
    assert str(fast.error) == str(slow.error)
    assert (fast.error.block, fast.error.step) == ("plant", 30)
    assert "fmi2DoStep returned Error" in str(fast.error)
    assert_same_bits(slow, fast)


@pytest.mark.slow
def test_a_non_finite_signal_in_the_compiled_loop_stops_the_run_the_same_way():
    slow, fast = both("""
time: {start: 0, stop: 2, step: 0.001}
blocks:
  bad: {type: test.Blowup, parameters: {t0: 1.5}}
  mass: {type: Mass}
connections:
  - {from: bad.y, to: mass.F, check_units: false}
""")
    assert fast.status == "failed" and str(fast.error) == str(slow.error)
    assert fast.error.block == "bad" and fast.error.time == pytest.approx(1.5)
    assert_same_bits(slow, fast)
    # Under Gauss-Seidel the mass takes bad.y(t_n+1) over step n: row 1499 already
    # holds the infinite force, so 1499 finite rows are kept.
    assert fast.data.shape[0] == 1499 and np.all(np.isfinite(fast.data))


PLAIN = """
time: {start: 0, stop: 0.1, step: 0.01}
ENGINE
blocks:
  src: {type: Constant, parameters: {value: 1.0}}
  twice: {type: test.PlainGain}
connections:
  - {from: src.y, to: twice.u}
"""


def test_a_plain_python_block_runs_the_python_loop_and_says_which_block():
    r = cosim.loads(PLAIN.replace("ENGINE", "")).run()
    assert r.ok and r.engine == "python"
    assert "block 'twice' (test.PlainGain)" in r.engine_note and "kernel" in r.engine_note
    assert np.all(r["twice.y"] == 2.0)


def test_engine_compiled_with_a_plain_python_block_is_a_located_error():
    with pytest.raises(DiagramError) as caught:
        cosim.loads(PLAIN.replace("ENGINE", "engine: compiled"), name="plain.yaml").run()
    message = str(caught.value)
    assert "plain.yaml:3" in message and "engine" in message
    assert "block 'twice'" in message and "engine: auto" in message


def test_an_unknown_engine_is_a_located_error_with_the_choices():
    with pytest.raises(DiagramError) as caught:
        cosim.loads(PLAIN.replace("ENGINE", "engine: fast"), name="fast.yaml")
    message = str(caught.value)
    assert "fast.yaml:3" in message and "compiled" in message and "python" in message


def test_cosim_run_prints_which_loop_ran_and_run_json_keeps_it(tmp_path, capsys):
    diagram = ROOT / "diagrams" / "examples" / "oscillator.yaml"
    for engine in ("python", "compiled"):
        out = tmp_path / engine
        assert main(["run", str(diagram), "--engine", engine, "--out", str(out), "--quiet",
                     "--no-report"]) == 0
        printed = capsys.readouterr().out
        assert f"{engine} loop" in printed
        info = json.loads((out / "run.json").read_text())
        assert info["engine"] == engine
        assert (info["compile_time_s"] > 0) == (engine == "compiled")


@pytest.mark.slow
def test_a_second_process_loads_the_loop_from_the_cache(tmp_path):
    env = dict(os.environ, COSIM_CACHE_DIR=str(tmp_path / "cache"))
    script = ("import cosim; d = cosim.load(%r)\n"
              "for stop in (0.5, 1.0): print(d.run(engine='compiled', stop_time=stop)"
              ".engine_note)" % str(ROOT / "diagrams" / "examples" / "oscillator.yaml"))
    notes = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                            text=True, check=True).stdout.splitlines() for _ in range(2)]
    assert "compiled now" in notes[0][0]
    assert "compiled earlier in this process" in notes[0][1]  # another stop time, same loop
    assert "machine code from the cache" in notes[1][0]


# 5e8 steps: some 15 s compiled, so that the signal always comes during the run (20M
# steps once ended before a loaded machine sent it); times are computed, not stored.
LONG = """
time: {start: 0, stop: 500000.0, step: 0.001}
blocks:
  wave: {type: Sine, parameters: {frequency: 0.5}}
  area: {type: Integrator}
connections:
  - {from: wave.y, to: area.u}
record: {signals: all, every: 1000}
"""


@pytest.mark.slow
def test_ctrl_c_stops_the_compiled_loop_cleanly_and_keeps_what_was_recorded(tmp_path):
    """SIGINT to a process in a long compiled run: status interrupted, samples kept."""
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    # The child takes Ctrl-C even when started from a shell that ignores SIGINT (a
    # background job of a non-interactive shell, as a CI script may be).
    script = f"""
import signal
signal.signal(signal.SIGINT, signal.default_int_handler)
import cosim
from cosim.engine.engines import choose_loop, run_chosen
plan = cosim.load({str(path)!r}).plan()
chosen = choose_loop(plan, "compiled")   # plan and compile before the signal
print("running", flush=True)
r = run_chosen(plan, chosen)
print(r.status, r.engine, r.error.block, r.data.shape[0], r.steps, flush=True)
"""
    env = dict(os.environ, COSIM_CACHE_DIR=str(tmp_path / "cache"))
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                             env=env)
    assert child.stdout.readline().strip() == "running"
    import signal
    import time
    time.sleep(0.2)
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=60)
    status, engine, block, rows, steps = out.split()
    assert (status, engine, block) == ("interrupted", "compiled", "None")
    # Stopped between two chunks of 8192 samples, every sample taken so far kept.
    assert 0 < int(steps) < 500_000_000
    assert int(rows) == -(-int(steps) // 1000)


@pytest.mark.slow
def test_outputs_nobody_reads_are_not_read_and_the_rest_is_unchanged(msd_path):
    """b's outputs go nowhere: the compiled loop skips reading them; a is unaffected."""
    text = f"""
time: {{start: 0.0, stop: 1.0, step: 0.001}}
algorithm: jacobi
blocks:
  a: {{fmu: {msd_path}, parameters: {{x0: 0.1, n_substeps: 1}}}}
  b: {{fmu: {msd_path}, parameters: {{n_substeps: 1}}}}
connections:
  - {{from: a.x, to: b.F, check_units: false}}
record: RECORD
"""
    slow, fast = both(text.replace("RECORD", "[a.x]"))
    assert_same_bits(slow, fast)
    full = cosim.loads(text.replace("RECORD", "all")).run(engine="compiled")
    assert np.array_equal(full["a.x"], fast["a.x"])
