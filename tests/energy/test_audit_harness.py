"""The coupling check of the energy audit against an independent reference, on
generated diagrams (:mod:`tests.energy.audit_harness`).

First the harness itself: its generator, its test blocks (the one LineWall of
tests/support.py, the bare FMU copies), and its reference against closed forms and
against what the blocks did, the wall FMU's clipped Kelvin-Voigt law included (a
formula that does not close is fixed in the harness, never in the audit). Then the
declaration rule: the view the audit takes of each side is the one its declarations
give (an FMU's annotation and the YAML, or the YAML alone for a bare copy). Then the
properties: the audit never passes a bond that created or destroyed more than its
tolerance, and where both sides give an own view its created energy is the
reference's, events on a wall's stiffness included.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import Phase, given, settings, strategies as st

from cosim.blocks.registry import block_type
from tests import support
from tests.energy import audit_harness as harness
from tests.energy.audit_harness import (
    ADMITTANCE, CREATED, DESTROYED, IMPEDANCE, WITHIN, Case, Outcome, Side, block_steps,
    column, confusion, confusion_markdown, coupling_status, declarations, dissipated,
    dissipation_steps, elongation, expected_view, judge, judge_seeds, make_case,
    parameters_at, penetration, reference_created, reference_verdict, run, stored, views_of,
    wall_frame,
)

#: Seeds of the slow suite, in chunks that pytest-xdist spreads over its workers.
SEEDS, CHUNKS = 1000, 10
#: Seeds are not ordered by how simple their case is: shrinking one means nothing.
# Derandomized: the same 30 seeds every session (the slow suite's 1000 are fixed too),
# so a red run is a change of the code, not of the draw.
QUICK = settings(max_examples=30, deadline=None, database=None, derandomize=True,
                 phases=(Phase.explicit, Phase.generate))


def seed_where(predicate, limit: int = 20000) -> int:
    """The first seed whose case satisfies ``predicate`` (cases are cheap to make)."""
    return next(s for s in range(limit) if predicate(make_case(s)))


def kind(case: Case) -> tuple:
    """What a case's formulas depend on: the models (msd with or without its spring;
    Mass2D against the wall FMU in the plane), the impedance's ratio and the
    algorithm."""
    return (case.admittance.model, case.admittance.parameters.get("k", 0.0) > 0,
            case.impedance.model, case.impedance.ratio, case.algorithm)


#: One seed per kind of case, for the sanity tests of the formulas.
KIND_SEEDS = sorted({kind(make_case(s)): s for s in reversed(range(SEEDS))}.values())


# ----------------------------------------------------------------- the generator

def test_a_seed_makes_the_same_case_and_diagram_every_time():
    assert make_case(12345) == make_case(12345)
    assert harness.diagram_text(make_case(12345)) == harness.diagram_text(make_case(12345))
    assert make_case(1) != make_case(2)


def assert_within_ranges(case: Case) -> None:
    """The generator's promises for one case: step, length, parameters, stability
    (k (r h)^2 / m and c r h / m, also after the event), event at a block sample."""
    load = case.impedance
    m, k, c = (case.admittance.parameters["m"], load.parameters[load.stiffness_key],
               load.parameters[load.damping_key])
    rh = load.ratio * case.h
    assert harness.H_RANGE[0] * (1 - 1e-12) <= case.h <= harness.H_RANGE[1]
    assert 200 - case.impedance.ratio < case.n_steps <= 3000
    assert case.n_steps % case.impedance.ratio == 0
    assert 0.2 <= m <= 5.0 and 0.0 <= c <= 50.0
    low = min(m, case.parameter(ADMITTANCE, "m", case.n_steps))
    high = max(k, case.parameter(IMPEDANCE, load.stiffness_key, case.n_steps))
    assert high * rh * rh / low <= harness.STIFFNESS_NUMBER * (1 + 1e-12)
    assert c * rh / low <= harness.DAMPING_NUMBER * (1 + 1e-12)
    if case.event is not None:
        ratio = case.impedance.ratio if case.event.block == IMPEDANCE else 1
        assert case.event.step % ratio == 0 and 0 < case.event.step < case.n_steps
    if case.planar:   # thrown at the wall, out of contact, reaching it within stop / 2
        mass = case.admittance.parameters
        assert mass["b"] == 0.0 and load.parameters["law"] == 0
        _, n = wall_frame(load)
        gap, speed = -penetration(load, mass["p0"]), -(np.asarray(mass["v0"]) @ n)
        assert gap >= 0.0 and 0.1 * (1 - 1e-12) <= speed and gap <= speed * case.stop / 2


def test_every_generated_case_stays_within_its_ranges():
    for seed in range(SEEDS):
        try:
            assert_within_ranges(make_case(seed))
        except AssertionError as error:
            raise AssertionError(f"seed {seed}: {make_case(seed)}") from error


#: Every (model, FMU variant, declaration) a side can have: the native classes, and
#: each FMU bare with any YAML declaration or annotated with those that agree.
SIDES = ({(m, None, d) for m, classes in harness.NATIVE_CLASSES.items() for d in classes}
         | {(m, fmu, d) for m, keys in harness.FMU_DECLARATIONS.items()
            for fmu in harness.FMU_VARIANTS for d in keys if harness.accepts(m, fmu, d)})


def test_the_generated_cases_cover_every_model_declaration_and_schedule():
    cases = [make_case(s) for s in range(SEEDS)]
    sides = {(side.model, side.fmu, side.declared) for c in cases
             for side in (c.admittance, c.impedance)}
    assert sides == SIDES
    assert ("msd", "annotated", "not passive") not in SIDES   # contradicts the annotation
    assert ("wall", "bare", "E_port") not in SIDES            # the wall has no port energy
    line = {(a, sprung, i, r, alg)
            for a, sprung in (("Mass", False), ("msd", False), ("msd", True))
            for i in ("SpringDamper", "LineWall") for r in (1, 2)
            for alg in ("gauss-seidel", "jacobi")}
    plane = {("Mass2D", False, "wall", r, alg) for r in (1, 2)
             for alg in ("gauss-seidel", "jacobi")}
    assert {kind(c) for c in cases} == line | plane
    assert {(c.admittance.model, c.impedance.model) for c in cases} == {
        ("Mass", "SpringDamper"), ("Mass", "LineWall"), ("msd", "SpringDamper"),
        ("msd", "LineWall"), ("Mass2D", "wall")}
    events = {(c.impedance.model, c.event.block, c.event.parameter) for c in cases if c.event}
    assert events == ({(i, ADMITTANCE, "m") for i in ("SpringDamper", "LineWall", "wall")}
                      | {("SpringDamper", IMPEDANCE, "k"), ("LineWall", IMPEDANCE, "k"),
                         ("wall", IMPEDANCE, "stiffness")})


# ----------------------------------------------------------------- the test blocks

def test_the_line_wall_is_one_class_under_both_of_its_names():
    """tests/support.py defines it once: test_audit_truth's ``type: test.LineWall`` and
    the harness's module path name the same class, and the harness's variants derive
    from it."""
    assert block_type("test.LineWall") is support.LineWall
    assert block_type("tests.energy.audit_harness:LineWall") is support.LineWall
    assert harness.LineWall is support.LineWall
    assert issubclass(harness.LineWallNoEnergy, support.LineWall)
    from tests.energy import test_audit_truth
    assert test_audit_truth.LineWall is support.LineWall


def test_bare_copies_carry_no_annotation_and_are_made_once_per_process():
    for model, source in harness.FMUS.items():
        assert harness.annotation(source)["stored"] == "E_stored", model
        bare = harness.fmu_path(model, "bare")
        assert harness.fmu_path(model, "bare") == bare          # one copy per process
        assert harness.annotation(bare) == {}, model
        assert not bare.is_relative_to(harness.ROOT)           # never in the checkout
        assert harness.fmu_path(model, "annotated") == source
    assert harness.ANNOTATIONS["msd"]["ports"] == {"flange": "E_port"}
    assert harness.ANNOTATIONS["wall"]["ports"] == {"contact": None}


# ----------------------------------------------------------------- the reference

def test_the_reference_is_the_closed_form_of_jacobi_on_a_mass_and_spring():
    """Jacobi: (s, v) -> (s + v h, v - (k/m) s h) scales m v^2/2 + k s^2/2 by exactly
    1 + (k/m) h^2 per step, from m v0^2 / 2 at s0 = 0."""
    m, k, v0, h, n = 1.0, 400.0, 1.0, 1e-3, 1000
    case = Case(0, Side("Mass", "passive one-port", {"m": m, "x0": 0.0, "v0": v0}),
                Side("SpringDamper", "passive one-port", {"k": k, "c": 0.0, "s0": 0.0}),
                "jacobi", h, n)
    closed = 0.5 * m * v0 ** 2 * ((1.0 + k / m * h * h) ** n - 1.0)
    assert reference_created(case, run(case)) == pytest.approx(closed, rel=1e-9)


def test_the_reference_is_the_closed_form_of_gauss_seidel_on_a_mass_and_spring():
    """Gauss-Seidel (symplectic Euler) keeps E - (k h/2) s v: it ends with
    created = (k h/2) s_N v_N = -(h/2) F_N v_N (c = 0)."""
    h = 1e-4
    case = Case(0, Side("Mass", "passive one-port", {"m": 1.0, "x0": 0.0, "v0": 1.0}),
                Side("SpringDamper", "passive one-port", {"k": 400.0, "c": 0.0, "s0": 0.0}),
                "gauss-seidel", h, 20000)
    recording = run(case)
    closed = -(h / 2) * recording[f"{IMPEDANCE}.F"][-1] * recording[f"{ADMITTANCE}.v"][-1]
    assert reference_created(case, recording) == pytest.approx(closed, rel=1e-6)


def test_the_reference_of_a_stiff_wall_is_its_half_step_late_spring():
    """A body bouncing off an undamped wall under Gauss-Seidel holds -k x_n over each
    step: the coupling creates (k h/2) sum v_n^2 h over the contact (within the O(h)
    of the exit step), the negative damping k h/2 of the late force."""
    k, h, v0 = 3.3e4, 2.5e-4, 0.5
    case = Case(0, Side("Mass", "passive one-port", {"m": 1.0, "x0": 0.0, "v0": v0}),
                Side("LineWall", "passive one-port", {"k": k, "c": 0.0}),
                "gauss-seidel", h, 800)
    recording = run(case)
    x, v = recording[f"{ADMITTANCE}.x"], recording[f"{ADMITTANCE}.v"]
    contact = (x[:-1] > 0) | (x[1:] > 0)
    assert contact.sum() > 30 and x[-1] < 0   # one bounce, then free flight
    closed = (k * h / 2) * np.sum(v[:-1][contact] ** 2) * h
    assert reference_created(case, recording) == pytest.approx(closed, rel=0.05)


@pytest.mark.parametrize("seed", [seed_where(lambda c, r=r, a=a: c.impedance.model ==
                                             "SpringDamper" and c.impedance.ratio == r
                                             and c.algorithm == a and c.event is not None
                                             and c.event.block == IMPEDANCE)
                                  for r in (1, 2) for a in ("gauss-seidel", "jacobi")])
def test_the_spring_force_is_that_of_the_elongation_of_its_held_inputs(seed):
    """At each of its samples the spring applies F = -(k s + c v), s the elongation
    integrated from the inputs recorded as held, v the mass's velocity it gathered,
    k the one in force (after the event from the event's sample on)."""
    case = make_case(seed)
    recording = run(case)
    starts, _ = block_steps(case.n_steps, case.impedance.ratio)
    c = case.impedance.parameters["c"]
    expected = [-(case.parameter(IMPEDANCE, "k", n) * elongation(case, recording, n)
                  + c * recording[f"{ADMITTANCE}.v"][n]) for n in starts]
    force = recording[f"{IMPEDANCE}.F"][starts]
    np.testing.assert_allclose(force, expected, rtol=1e-10,
                               atol=1e-12 * np.max(np.abs(force)))


@pytest.mark.parametrize("seed", [seed_where(lambda c, r=r, a=a: c.impedance.model ==
                                             "LineWall" and c.impedance.ratio == r
                                             and c.algorithm == a
                                             and c.impedance.parameters["c"] > 0)
                                  for r in (1, 2) for a in ("gauss-seidel", "jacobi")])
def test_the_wall_force_is_that_of_the_position_and_velocity_it_sees(seed):
    """At each of its samples the wall applies -(k x + c v) while x > 0, x and v the
    mass's outputs at that instant."""
    case = make_case(seed)
    recording = run(case)
    starts, _ = block_steps(case.n_steps, case.impedance.ratio)
    k, c = case.impedance.parameters["k"], case.impedance.parameters["c"]
    x, v = (recording[f"{ADMITTANCE}.{s}"][starts] for s in ("x", "v"))
    expected = np.where(x > 0, -(k * x + c * v), 0.0)
    force = recording[f"{IMPEDANCE}.F"][starts]
    assert np.any(force != 0.0)
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(force)))


def _clips(case: Case) -> bool:
    """Whether the mass leaves the wall within the run (it meets it by stop / 2 and a
    contact lasts about pi sqrt(m / k)) and the wall's damping is large enough for its
    force to clip on the way out: it does once d < c r / k, a window wider than an
    update's travel r (r h) when c > 2 k (r h)."""
    load = case.impedance
    k = [load.parameters["stiffness"], case.parameter(IMPEDANCE, "stiffness", case.n_steps)]
    m = [case.admittance.parameters["m"], case.parameter(ADMITTANCE, "m", case.n_steps)]
    leaves = math.pi * math.sqrt(max(m) / min(k)) < 0.4 * case.stop
    return leaves and load.parameters["damping"] > 2 * max(k) * load.ratio * case.h


def _planar_seed(ratio: int, algorithm: str, event: bool) -> int:
    """A planar case whose wall clips, at that ratio and algorithm, with or without an
    event on the wall's stiffness."""
    return seed_where(lambda c: c.planar and c.impedance.ratio == ratio
                      and c.algorithm == algorithm and _clips(c)
                      and (c.event is not None and c.event.block == IMPEDANCE) == event)


PLANAR_SEEDS = [_planar_seed(r, a, e) for r, a, e in
                ((1, "gauss-seidel", False), (2, "gauss-seidel", True), (1, "jacobi", True),
                 (2, "jacobi", False))]


@pytest.mark.parametrize("seed", PLANAR_SEEDS)
def test_the_wall_fmu_force_is_that_of_the_penetration_and_rate_it_sees(seed):
    """At each of its samples the wall FMU applies max(k d + c r, 0) n, d = -(p - point)
    . n and r = -v . n from the mass's outputs at that instant, n its unit normal, k
    the stiffness in force: frictionless, never pulling."""
    case = make_case(seed)
    recording = run(case)
    starts, _ = block_steps(case.n_steps, case.impedance.ratio)
    _, n = wall_frame(case.impedance)
    p, v = (column(recording, f"{ADMITTANCE}.{s}")[starts] for s in ("p", "v"))
    d, rate = penetration(case.impedance, p), -(v @ n)
    k = np.array([case.parameter(IMPEDANCE, "stiffness", s) for s in starts])
    normal = np.where(d > 0, np.maximum(k * d + case.impedance.parameters["damping"] * rate,
                                        0.0), 0.0)
    force = column(recording, f"{IMPEDANCE}.F")[starts]
    assert np.max(normal) > 0.0
    np.testing.assert_allclose(force, np.outer(normal, n), rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(force)))


@pytest.mark.parametrize("seed", PLANAR_SEEDS)
def test_the_wall_fmu_energy_is_its_penetration_and_clipped_damping(seed):
    """The reference's wall terms against the FMU's own outputs at each of its samples:
    E_stored = k d^2 / 2 of the position it sees (the mass's p), with k in force
    (across the event), and E_dissipated summing (f - k d) r dt over its updates with
    the held inputs. The clipped steps (f = 0, the mass receding faster than the
    spring relaxes) are there, and c r^2 dt alone would miss their -k d r dt."""
    case = make_case(seed)
    recording = run(case)
    starts, lengths = block_steps(case.n_steps, case.impedance.ratio)
    samples = np.append(starts, case.n_steps)
    e_stored = recording[f"{IMPEDANCE}.E_stored"]
    mine = [stored(case, recording, IMPEDANCE, s, parameters_at(case, IMPEDANCE, s))
            for s in samples]
    assert np.max(e_stored) > 0.0
    np.testing.assert_allclose(mine, e_stored[samples], rtol=1e-9,
                               atol=1e-12 * np.max(e_stored))
    lost = recording[f"{IMPEDANCE}.E_dissipated"]
    steps = dissipation_steps(case, recording)
    np.testing.assert_allclose(np.cumsum(steps), lost[starts + lengths] - lost[0],
                               rtol=1e-9, atol=1e-12 * lost[-1])
    p, _ = harness.held_inputs(case, recording, "p")
    v, dt = harness.held_inputs(case, recording, "v")
    _, n = wall_frame(case.impedance)
    d, rate = penetration(case.impedance, p), -(v @ n)
    c = case.impedance.parameters["damping"]
    k = np.array([case.parameter(IMPEDANCE, "stiffness", s) for s in starts])
    clipped = (d > 0) & (k * d + c * rate < 0)
    assert clipped.any() and np.all(steps >= 0.0)
    unclipped = np.sum(np.where(d > 0, c * rate * rate * dt, 0.0))
    assert unclipped > steps.sum()      # c r^2 dt over-counts the clipped steps


#: Each model's outputs that carry its stored and dissipated energy [J] (whether or
#: not the case declares them), for the sanity test only: the reference never reads them.
ENERGY_OUTPUTS = {"Mass": ("E_kinetic", None), "msd": ("E_stored", "E_dissipated"),
                  "Mass2D": ("E_kinetic", None), "SpringDamper": ("E_spring", "E_damper"),
                  "LineWall": ("E_stored", "E_dissipated"),
                  "wall": ("E_stored", "E_dissipated")}


@pytest.mark.parametrize("seed", KIND_SEEDS)
def test_the_reference_terms_are_the_blocks_own_energy_outputs(seed):
    """H(0), H(T) and D of each block, by the harness's formulas, equal what the block
    itself reports at the same samples."""
    case = make_case(seed)
    recording = run(case)
    for name in (ADMITTANCE, IMPEDANCE):
        stored_out, lost_out = ENERGY_OUTPUTS[case.side(name).model]
        column = recording[f"{name}.{stored_out}"]
        scale = max(float(np.max(np.abs(column))), 1e-12)
        for step in (0, case.n_steps):
            mine = stored(case, recording, name, step, parameters_at(case, name, step))
            assert mine == pytest.approx(column[step], rel=1e-9, abs=1e-12 * scale), \
                (name, step)
        if lost_out is not None:
            lost = recording[f"{name}.{lost_out}"]
            assert dissipated(case, recording, name) == pytest.approx(
                lost[-1] - lost[0], rel=1e-9, abs=1e-12 * scale), name


def test_the_verdict_is_beyond_only_past_the_tolerance_and_the_band():
    tol, net = 0.01, 2.0
    limit = tol * net * (1 + harness.BAND)
    assert reference_verdict(0.999 * limit, tol, net) == WITHIN
    assert reference_verdict(1.001 * limit, tol, net) == CREATED
    assert reference_verdict(-1.001 * limit, tol, net) == DESTROYED
    assert reference_verdict(0.9e-9, tol, 0.0) == WITHIN
    assert reference_verdict(1.1e-9, tol, 0.0) == CREATED


def test_a_check_without_a_status_reads_as_its_pass_or_fail():
    assert coupling_status({"passed": True}) == "passed"
    assert coupling_status({"passed": False}) == "failed"
    assert coupling_status({"passed": False, "status": "unverified"}) == "unverified"


def test_the_confusion_table_counts_each_status_against_each_verdict():
    case = make_case(0)
    outcomes = [Outcome(case, status, verdict, 0.0, 0.0, 1.0, 0.01)
                for status, verdict in (("passed", WITHIN), ("passed", CREATED),
                                        ("passed", CREATED), ("unverified", DESTROYED))]
    table = confusion(outcomes)
    assert table[("passed", CREATED)] == 2 and table[("unverified", DESTROYED)] == 1
    assert sum(table.values()) == 4 and len(table) == 9
    assert "| passed | 1 | 2 | 0 |" in confusion_markdown(outcomes)
    assert [o.false_pass for o in outcomes] == [False, True, True, False]


# ----------------------------------------------------------------- the declaration rule

def _declared(**said) -> dict:
    base = {"stored": False, "dissipated": False, "supplied": False,
            "passive_one_port": None, "port_energy": False, "ports": 1,
            "discrete_time": False}
    return {**base, **said}


@pytest.mark.parametrize("said, view", [
    ({"port_energy": True}, "exact"),
    ({"port_energy": True, "stored": True, "dissipated": True}, "exact"),
    ({"port_energy": True, "passive_one_port": False}, "exact"),
    ({"stored": True, "dissipated": True}, "balance"),
    ({"stored": True, "passive_one_port": True}, "balance"),
    ({"stored": True, "dissipated": True, "passive_one_port": False}, "meter"),
    ({"stored": True, "dissipated": True, "supplied": True}, "meter"),
    ({"stored": True, "dissipated": True, "ports": 2}, "meter"),
    ({"stored": True}, "meter"),
    ({"dissipated": True}, "meter"),
    ({}, "meter"),
    ({"discrete_time": True}, "held"),
])
def test_the_declaration_rule(said, view):
    """exact if the port declares its energy; else balance for a one-port with stored
    and dissipated energy and no supply, or one that says passive_one_port (with a
    stored energy); else held for a discrete-time block; else meter."""
    assert expected_view(_declared(**said)) == view


def test_what_a_side_declares_adds_the_yaml_to_the_annotation():
    def side(model, fmu, declared):
        return Side(model, declared, {}, fmu=fmu)
    bare = declarations(side("msd", "bare", "none"))
    assert (bare["stored"], bare["port_energy"], bare["source"]) == (False, False, "nothing")
    annotated = declarations(side("msd", "annotated", "none"))
    assert annotated["stored"] and annotated["dissipated"] and annotated["port_energy"]
    assert annotated["passive_one_port"] is True and annotated["source"] == "annotation"
    stored_only = declarations(side("wall", "bare", "stored"))
    assert stored_only["stored"] and not stored_only["dissipated"]
    assert stored_only["source"] == "yaml"
    assert declarations(side("wall", "annotated", "stored"))["source"] == "annotation+yaml"
    assert declarations(side("wall", "bare", "not passive"))["passive_one_port"] is False
    mass2d = declarations(side("Mass2D", None, "stored only"))
    assert mass2d["stored"] and not mass2d["dissipated"] and mass2d["passive_one_port"] is None


def _declaration_seeds() -> list:
    """Few seeds whose cases together give every side of SIDES (greedy)."""
    wanted, seeds = set(SIDES), []
    for seed in range(20000):
        case = make_case(seed)
        mine = {(s.model, s.fmu, s.declared) for s in (case.admittance, case.impedance)}
        if mine & wanted:
            seeds.append(seed)
            wanted -= mine
        if not wanted:
            return seeds
    raise AssertionError(f"no seed for {wanted}")


DECLARATION_SEEDS = _declaration_seeds()


def test_the_audit_takes_the_view_the_declarations_give():
    """Every model with every declaration it can have (bare FMUs with the YAML's only):
    the view the audit took of each side is the rule's. The views do not depend on
    the run, so each case runs a few steps."""
    wrong = []
    for seed in DECLARATION_SEEDS:
        case = make_case(seed)
        short = replace(case, n_steps=4 * case.impedance.ratio, event=None)
        views = views_of(run(short).audit())
        declared = (declarations(case.admittance), declarations(case.impedance))
        expected = tuple(expected_view(d) for d in declared)
        if views != expected:
            wrong.append(f"seed {seed}: {case.label()}: audit {views}, rule {expected}")
    assert not wrong, "\n".join(wrong)


# ----------------------------------------------------------------- the properties

@QUICK
@given(st.integers(0, 2**31 - 1))
def test_the_audit_never_passes_a_bond_beyond_its_tolerance(seed):
    outcome = judge(make_case(seed))
    assert not outcome.false_pass, outcome.describe()
    assert not outcome.view_mismatch, outcome.describe()


@QUICK
@given(st.integers(0, 2**31 - 1))
def test_own_views_give_the_reference_created_energy(seed):
    """Where both sides have an own view, the audit's created energy is the
    reference's (within 5 %, or 1e-9 J), events included."""
    outcome = judge(make_case(seed))
    error = outcome.accuracy_error()
    assert error is None or error <= 0.0, outcome.describe()


def _stiffening(model: str, algorithm: str, ratio: int) -> Case:
    """A unit mass driven into a wall at 0.5 m/s whose stiffness doubles from 3.3e4 N/m
    40 base steps (10 ms, mid-contact) later: h = 0.25 ms, 400 steps."""
    h, k = 2.5e-4, 3.3e4
    if model == "LineWall":
        mass = Side("Mass", "passive one-port", {"m": 1.0, "x0": 0.0, "v0": 0.5})
        wall = Side("LineWall", "passive one-port", {"k": k, "c": 0.0}, ratio)
    else:
        mass = Side("Mass2D", "passive one-port", {"m": 1.0, "b": 0.0, "p0": [0.0, 0.0],
                                                    "v0": [0.2, -0.5]})
        wall = Side("wall", "none", {"law": 0, "point_x": 0.0, "point_y": 0.0,
                                     "normal_x": 0.0, "normal_y": 1.0, "stiffness": k,
                                     "damping": 0.0}, ratio, "annotated")
    return Case(0, mass, wall, algorithm, h, 400,
                harness.Event(40, IMPEDANCE, wall.stiffness_key, 2 * k))


@pytest.mark.parametrize("model, algorithm, ratio", [
    (model, algorithm, ratio) for model in ("LineWall", "wall") for algorithm, ratio in (
        ("gauss-seidel", 1), ("gauss-seidel", 2), ("jacobi", 1), ("jacobi", 2))])
def test_an_event_on_a_wall_does_its_work_at_the_position_it_meets(model, algorithm, ratio):
    """The work of a stiffness change k -> k' on a wall in contact is (k' - k) d^2 / 2
    at the penetration d of that instant (the reference's event_work). The loop
    measures it after the output pass of that step, so also where the wall held an
    older position until then (Jacobi, or a wall stepping every 2 base steps)."""
    case = _stiffening(model, algorithm, ratio)
    recording = run(case)
    audit = recording.audit()
    assert views_of(audit) == ("balance", "balance")
    event, = audit["events"]
    assert event["work_J"] > 0.0
    assert event["work_J"] == pytest.approx(harness.event_work(case, recording), rel=1e-9)
    created = audit["bonds"][harness.BOND]["checks"]["coupling"]["created_J"]
    assert created == pytest.approx(reference_created(case, recording), rel=1e-6, abs=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_no_false_pass_in_a_chunk_of_seeds(chunk):
    size = SEEDS // CHUNKS
    outcomes = judge_seeds(range(chunk * size, (chunk + 1) * size))
    print(f"seeds {chunk * size}..{(chunk + 1) * size - 1}\n{confusion_markdown(outcomes)}")
    false = [o.describe() for o in outcomes if o.false_pass]
    assert not false, f"{len(false)} false passes:\n" + "\n".join(false)
    mismatched = [o.describe() for o in outcomes if o.view_mismatch]
    assert not mismatched, f"{len(mismatched)} views off the rule:\n" + "\n".join(mismatched)
