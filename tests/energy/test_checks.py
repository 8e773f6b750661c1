"""Group check kinds: the registry, and what each registered kind computes on physics.

The physical expectations are closed forms of the coupled mass-spring(-damper)
(m = 1 kg, k = 400 N/m, v0 = 1 m/s, so omega = 20 rad/s and E0 = 0.5 J) or the
blocks' own ledgers (the damper's dissipated energy), never the audit re-read.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import cosim
from cosim.energy.checks import (GROUP_CHECKS, LOSSLESS_TOLERANCE, RESULT_KEYS, GroupCheck,
                                 GroupSeries, register_check)
from cosim.energy.spec import AuditSpec
from cosim.errors import DiagramError, RunFilesError

M, K, V0 = 1.0, 400.0, 1.0
OMEGA = math.sqrt(K / M)      # rad/s
E0 = 0.5 * M * V0 ** 2        # J


def oscillator(h: float, c: float, groups: str):
    """Mass and spring-damper on one bond (Gauss-Seidel), with the given audit groups."""
    return cosim.loads(f"""
time: {{start: 0, stop: 2, step: {h}}}
blocks:
  mass: {{type: Mass, parameters: {{m: {M}, v0: {V0}}}}}
  spring: {{type: SpringDamper, parameters: {{k: {K}, c: {c}}}}}
bonds:
  - {{between: [mass.flange, spring.flange], name: b}}
audit:
  groups:
{textwrap.indent(textwrap.dedent(groups).strip(), "    ")}
""").run()


@pytest.fixture
def registry():
    """GROUP_CHECKS as it was before the test, restored after it."""
    saved = dict(GROUP_CHECKS)
    yield GROUP_CHECKS
    GROUP_CHECKS.clear()
    GROUP_CHECKS.update(saved)


# ------------------------------------------------------------------ registered kinds

@pytest.mark.parametrize("h", [5e-4, 2.5e-4])
def test_a_free_undamped_oscillator_is_lossless_within_its_coupling_energy_swing(h):
    """Gauss-Seidel is symplectic Euler: it keeps E - (k h / 2) s v, so with nothing
    crossing the boundary the residual -(H - H0) is (h/2) F v at every sample and
    swings up to h omega E0 / 2, inside the 1 % tolerance for h omega < 0.02."""
    r = oscillator(h, 0.0, "free: {blocks: [mass, spring], checks: [passivity, lossless]}")
    group = r.audit()["groups"]["free"]
    assert group["boundary"] == [] and group["final_supply_J"] == 0.0
    check = group["checks"]["lossless"]
    assert check["passed"] and check["violations"] == []
    # Nothing crosses a closed group's boundary: its passivity check says nothing, and
    # says so (while its lossless check is a real test of conservation).
    passivity = group["checks"]["passivity"]
    assert passivity["status"] == "unverified" and not passivity["passed"]
    assert "no boundary port" in passivity["blind"] and check["status"] == "passed"
    k = int(np.flatnonzero(r.times == check["t_min_s"])[0])
    assert check["residual_J"] == pytest.approx(h / 2 * r["spring.F"][k] * r["mass.v"][k],
                                                rel=1e-6)
    assert abs(check["residual_J"]) == pytest.approx(h * OMEGA * E0 / 2, rel=2 * h * OMEGA)
    scale = float(np.max(r["mass.E_kinetic"] + r["spring.E_spring"]))
    assert check["margin_J"] == pytest.approx(LOSSLESS_TOLERANCE * scale
                                              - abs(check["residual_J"]), rel=1e-9)


def test_a_coarse_step_makes_the_free_oscillator_fail_lossless():
    """At h omega = 0.04 the swing h omega E0 / 2 is 2 % of E0: over the 1 % tolerance."""
    h = 2e-3
    check = oscillator(h, 0.0, "free: {blocks: [mass, spring], checks: [lossless]}") \
        .audit()["groups"]["free"]["checks"]["lossless"]
    assert not check["passed"] and check["violations"]
    assert abs(check["fraction"]) == pytest.approx(h * OMEGA / 2, rel=3 * h * OMEGA)
    assert check["margin_J"] < 0


def test_a_damped_spring_is_passive_but_not_lossless():
    """Light damping (zeta = c / (2 sqrt(k m)) = 0.01): per cycle the damper takes
    4 pi zeta E while 4 E goes through the spring's port, so the lossless residual is
    pi zeta of the energy through; taken over the oscillator, it is what the damper
    dissipated (its own ledger) up to the coupling's swing h omega E0 / 2."""
    c, h = 0.4, 2.5e-4
    zeta = c / (2 * math.sqrt(K * M))
    r = oscillator(h, c, """
        spring: {blocks: [spring], checks: [passivity, lossless]}
        free: {blocks: [mass, spring], checks: [lossless]}
        """)
    spring = r.audit()["groups"]["spring"]["checks"]
    assert spring["passivity"]["passed"]
    assert not spring["lossless"]["passed"] and spring["lossless"]["violations"]
    assert spring["lossless"]["fraction"] == pytest.approx(math.pi * zeta, rel=2e-2)

    free = r.audit()["groups"]["free"]["checks"]["lossless"]
    assert not free["passed"] and free["t_min_s"] == pytest.approx(2.0)
    assert free["residual_J"] == pytest.approx(r["spring.E_damper"][-1],
                                               abs=h * OMEGA * E0 / 2)


def test_the_default_check_is_passivity_alone():
    a = oscillator(1e-3, 0.4, "spring: {blocks: [spring]}").audit()
    assert list(a["groups"]["spring"]["checks"]) == ["passivity"]


# ------------------------------------------------------------------ the registry

def test_a_registered_kind_is_accepted_and_computed_for_every_group_that_names_it(registry):
    seen = []

    @register_check("ends_full")
    def ends_full(series: GroupSeries) -> dict:
        """Ends holding at least its initial storage: H(T) >= H(0)."""
        seen.append(series)
        margin = float(series.storage[-1]) - series.initial_storage
        return {"passed": margin >= 0, "margin_J": margin, "t_min_s": float(series.times[-1]),
                "violations": []}

    r = oscillator(1e-3, 0.4, "spring: {blocks: [spring], checks: [ends_full, passivity]}")
    checks = r.audit()["groups"]["spring"]["checks"]
    assert list(checks) == ["ends_full", "passivity"]
    assert checks["ends_full"]["margin_J"] == pytest.approx(
        r["spring.E_spring"][-1] - r["spring.E_spring"][0], rel=1e-12)
    series, = seen
    np.testing.assert_array_equal(series.storage, r["spring.E_spring"])
    assert series.through == pytest.approx(r.audit()["ports"]["spring.flange"]["through_J"])


def test_a_name_taken_by_another_kind_cannot_be_registered(registry):
    with pytest.raises(ValueError, match="'passivity' is registered twice"):
        register_check("passivity")(lambda series: {})


def test_a_kind_that_leaves_out_a_result_key_is_refused(registry):
    register_check("sloppy")(lambda series: {"passed": True, "margin_J": 0.0})
    with pytest.raises(TypeError, match=r"'sloppy' returned no \['t_min_s', 'violations'\]"):
        oscillator(1e-3, 0.0, "g: {blocks: [spring], checks: [sloppy]}").audit()


def test_every_kind_returns_the_result_keys():
    times = np.linspace(0.0, 1.0, 11)
    series = GroupSeries(times, np.sin(times), np.sin(times), 1.0 + 0.0 * times, 2.0)
    for kind in GROUP_CHECKS.values():
        assert isinstance(kind, GroupCheck)
        assert RESULT_KEYS <= set(kind(series))


def test_an_unknown_check_is_a_located_error_with_a_suggestion(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(textwrap.dedent("""\
        time: {stop: 0.01, step: 0.001}
        blocks:
          mass: {type: Mass}
          spring: {type: SpringDamper}
        bonds:
          - {between: [mass.flange, spring.flange]}
        audit:
          groups:
            spring:
              blocks: [spring]
              checks:
                - passivity
                - losless
                - conservative
        """))
    with pytest.raises(DiagramError) as info:
        cosim.load(path).validate()
    misspelt, unknown = info.value.problems
    assert misspelt.path == ("audit", "groups", "spring", "checks", 1)
    assert (misspelt.location.file, misspelt.location.line) == (str(path), 13)
    assert str(misspelt) == (f"{path}:13:{misspelt.location.column}: "
                             "audit.groups.spring.checks[1]: group 'spring' names unknown "
                             "check 'losless' (did you mean 'lossless'?)")
    assert unknown.path == ("audit", "groups", "spring", "checks", 2)
    assert unknown.location.line == 14
    assert unknown.suggestion == "registered checks: lossless, passivity"


def test_a_check_name_must_be_text(tmp_path):
    with pytest.raises(DiagramError, match=r"audit\.groups\.g\.checks\[0\]: expected string"):
        cosim.loads("""
time: {stop: 0.01, step: 0.001}
blocks: {spring: {type: SpringDamper}}
audit: {groups: {g: {blocks: [spring], checks: [1]}}}
""")


def test_a_recorded_spec_naming_an_unregistered_kind_is_a_run_files_error(registry):
    register_check("ends_full")(lambda series: {})
    r = oscillator(1e-3, 0.0, "g: {blocks: [spring], checks: [ends_full]}")
    recorded = r.run_info()["audit_spec"]
    del registry["ends_full"]
    with pytest.raises(RunFilesError, match="'g' has the check 'ends_full'"):
        AuditSpec.from_dict(recorded)
