"""Reliability: faults injected on purpose, interrupted runs, atomic files, any YAML."""

from __future__ import annotations

import copy
import json
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

import cosim
from cosim import Block, Parameter, Signal
from cosim.cli import main
from cosim.engine.plan import RecordingSizeWarning


def ramp_through_faults(faults: str):
    return cosim.loads(f"""
time: {{start: 0, stop: 1, step: 0.1}}
blocks:
  ramp: {{type: Integrator}}
  one: {{type: Constant, parameters: {{value: 1.0}}}}
  f: {{type: Faults, parameters: {{faults: {faults}}}}}
connections:
  - {{from: one.y, to: ramp.u}}
  - {{from: ramp.y, to: f.u}}
""").run()


@pytest.mark.slow
def test_sensor_faults_dropout_stuck_spike_offset():
    r = ramp_through_faults("[{kind: dropout, from: 0.15, to: 0.35}, {kind: stuck, from: 0.45, "
                            "to: 0.65}, {kind: spike, from: 0.8, value: 10.0}, "
                            "{kind: offset, from: 0.85, value: 100.0}]")
    u, y = r["ramp.y"], r["f.y"]
    expected = u.copy()
    t = r.times
    expected[(t >= 0.15) & (t < 0.35)] = 0.0                  # dead sensor
    expected[(t >= 0.45) & (t < 0.65)] = u[4]                  # holds its last sample
    expected[8] += 10.0                                        # one sample
    expected[t >= 0.85] += 100.0                               # from then on
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_a_delay_jump_is_a_timed_event_on_the_delay_line():
    r = cosim.loads("""
time: {start: 0, stop: 1, step: 0.01}
blocks:
  src: {type: Sine, parameters: {frequency: 2.0}}
  d: {type: DelayLine, parameters: {delay: 0.02, max_delay: 0.2}}
connections:
  - {from: src.y, to: d.u}
events:
  - {at: 0.5, block: d, parameter: delay, value: 0.1}
""").run()
    for at, lag in ((0.3, 2), (0.7, 10)):
        k = int(round(at / 0.01))
        assert r["d.y"][k] == r["src.y"][k - lag]


class Interrupting(Block):
    """Presses Ctrl-C at t0, as a user would."""

    type_name = "test.Interrupting"
    parameters = (Parameter("t0", 0.5, "s"),)
    outputs = (Signal("y"),)

    @staticmethod
    def output(t, u, x, p, y):
        if t >= p[0]:
            raise KeyboardInterrupt
        y[0] = t

    @staticmethod
    def update(t, h, u, x, p):
        pass


cosim.register_block(Interrupting)

INTERRUPTED = """
time: {start: 0, stop: 1, step: 0.01}
blocks:
  key: {type: test.Interrupting, parameters: {t0: 0.5}}
  mass: {type: Mass, parameters: {v0: 1.0}}
  spring: {type: SpringDamper, parameters: {k: 10.0, c: 0.1}}
bonds:
  - {between: [mass.flange, spring.flange]}
"""


def test_ctrl_c_stops_cleanly_and_keeps_what_was_recorded(tmp_path):
    r = cosim.loads(INTERRUPTED).run()
    assert r.status == "interrupted"
    assert r.error.block == "key" and r.error.time == pytest.approx(0.5)
    assert r.data.shape[0] == 49 and np.all(np.isfinite(r.data))
    path = tmp_path / "d.yaml"
    path.write_text(INTERRUPTED)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 1
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and info["error_at"]["block"] == "key"
    assert len(pd.read_parquet(out / "timeseries.parquet")) == 49
    assert "run incomplete" in (out / "report.html").read_text().lower()


def test_a_crash_while_writing_leaves_no_file_that_looks_complete(tmp_path, monkeypatch):
    r = cosim.loads(INTERRUPTED.replace("t0: 0.5", "t0: 10.0")).run()

    import pyarrow.parquet as pq

    def crash(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pq.ParquetWriter, "write_table", crash)   # after the file is opened
    with pytest.raises(OSError):
        r.save(tmp_path / "out")
    assert list((tmp_path / "out").iterdir()) == []


def test_a_huge_recording_warns_with_its_size_and_the_decimation_to_use(monkeypatch):
    monkeypatch.setenv("COSIM_RECORD_LIMIT_BYTES", "100000")
    d = cosim.loads(INTERRUPTED.replace("t0: 0.5", "t0: 10.0").replace("step: 0.01",
                                                                       "step: 0.0001"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        d.plan().close()
    (w,) = [c for c in caught if issubclass(c.category, RecordingSizeWarning)]
    assert "10001 samples" in str(w.message) and "record: {every: " in str(w.message)


VALID = {
    "time": {"start": 0.0, "stop": 0.5, "step": 0.1},
    "blocks": {"src": {"type": "Sine", "parameters": {"amplitude": 2.0}},
               "acc": {"type": "Integrator"},
               "mass": {"type": "Mass", "parameters": {"m": 1.0}},
               "spring": {"type": "SpringDamper", "parameters": {"k": 5.0}}},
    "connections": [{"from": "src.y", "to": "acc.u"}],
    "bonds": [{"between": ["mass.flange", "spring.flange"]}],
    "events": [{"at": 0.2, "block": "spring", "parameter": "k", "value": 6.0}],
    "record": "all",
}
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
                 st.text(max_size=6), st.lists(st.integers(0, 2), max_size=3),
                 st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw):
    doc = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["delete", "replace", "rename"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = draw(JUNK)
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = parent.pop(path[-1])
    return doc


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=mutated())
def test_any_mutation_of_a_valid_diagram_is_valid_or_a_located_diagram_error(doc, tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "d.yaml"
    with path.open("w") as f:
        YAML(typ="safe").dump(doc, f)
    try:
        cosim.load(path).plan().close()
    except cosim.DiagramError as exc:
        assert all(p.location is not None for p in exc.problems), exc


@settings(max_examples=80, deadline=None)
@given(st.text(max_size=80))
def test_any_text_is_a_diagram_or_a_diagram_error(text):
    try:
        cosim.loads(text).plan().close()
    except cosim.DiagramError:
        pass
