"""The Wall (Kelvin-Voigt and Hunt-Crossley) and FreeSpace, hit by a 2-D point mass.

The mass is a small native block defined here (exact update for a held force,
optionally with a linear drag to ground so it can settle). Every physical fact
is checked against an independent computation: the meter's rule recomputed in
numpy from the recorded port signals, the contact ODE integrated by scipy, or
the static equilibrium in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cosim

from ..support import Mass2D  # noqa: F401  (registers type test.Mass2D)

KV = {"law": "kelvin_voigt", "stiffness": 3.3e4, "damping": 20.0}
# Hunt-Crossley: the Wall documents lambda in s/m, i.e. f = k delta^e (1 + lambda rate).
HC = {"law": "hunt_crossley", "stiffness": 1.0e6, "damping": 0.15, "exponent": 1.5}

def law_param(name, params, hc_bug: bool):
    return pytest.param(params, id=name)


def wall_yaml(params: dict) -> str:
    items = ", ".join(f"{k}: {list(v) if isinstance(v, (list, tuple)) else v}"
                      for k, v in params.items())
    return "{type: Wall, parameters: {" + items + "}}"


def throw(wall: dict, h: float = 1e-4, stop: float = 0.03, p0=(0.0, 0.0005),
          v0=(0.1, -1.0), m: float = 1.0, b: float = 0.0, push=(0.0, 0.0)):
    r = cosim.loads(f"""
time: {{start: 0, stop: {stop}, step: {h}}}
blocks:
  mass: {{type: test.Mass2D, parameters: {{m: {m}, b: {b}, p0: {list(p0)},
          v0: {list(v0)}}}}}
  push: {{type: Constant, parameters: {{value: {list(push)}}}}}
  wall: {wall_yaml(wall)}
connections:
  - {{from: mass.p, to: wall.p}}
  - {{from: push.y, to: mass.F_ext}}
bonds:
  - {{between: [mass.flange, wall.contact]}}
""").run()
    assert r.status == "ok", r.error
    return r


def vec(r, name):
    return np.column_stack([r[f"{name}[0]"], r[f"{name}[1]"]])


def metered(r, port_block: str, h: float, sign: float = -1.0):
    """Running sampled energy into an impedance port: -v_held . (F_n + F_n+1) / 2 h."""
    F, v = vec(r, f"{port_block}.F"), vec(r, f"{port_block}.v")
    steps = sign * np.sum(v[:-1] * (F[:-1] + F[1:]), axis=1) * h / 2
    return np.concatenate([[0.0], np.cumsum(steps)])


def contact_exit_speed(wall: dict, v_impact: float, m: float = 1.0) -> float:
    """Rebound speed of the 1-D normal contact ODE, integrated by scipy to 1e-12."""
    k, c, e = wall["stiffness"], wall["damping"], wall.get("exponent", 1.5)

    def force(d, rate):
        if d <= 0:
            return 0.0
        if wall["law"] == "kelvin_voigt":
            return max(k * d + c * rate, 0.0)
        return max(k * d ** e * (1.0 + c * rate), 0.0)

    def rhs(t, s):
        return [s[1], -force(s[0], s[1]) / m]

    def leave(t, s):
        return s[0]
    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0, 1.0), [1e-15, v_impact], events=leave, rtol=1e-12,
                    atol=1e-15, max_step=1e-5)
    return -sol.y_events[0][0][1]


# ----------------------------------------------------------------- thrown at the wall


@pytest.mark.parametrize("wall", [law_param("kelvin_voigt", KV, False),
                                  law_param("hunt_crossley", HC, False)])
def test_the_wall_pushes_and_never_pulls(wall):
    r = throw(wall)
    F = vec(r, "wall.F")
    assert np.all(F[:, 1] >= 0.0)          # F . n >= 0 with n = (0, 1)
    assert np.all(F[:, 0] == 0.0)          # frictionless: only along the normal
    assert np.max(F[:, 1]) > 100.0         # it did hit
    # Out of contact, no force at all.
    assert np.all(F[r["wall.penetration"] <= 0, 1] == 0.0)


@pytest.mark.parametrize("wall", [law_param("kelvin_voigt", KV, False),
                                  law_param("hunt_crossley", HC, True)])
def test_the_wall_dissipates_what_it_does_not_store(wall):
    h = 1e-4
    r = throw(wall, h)
    into = metered(r, "wall", h)
    assert into[-1] == pytest.approx(r.port_energy["wall.contact"], rel=1e-12, abs=1e-15)
    stored, lost = r["wall.E_stored"], r["wall.E_dissipated"]
    assert np.all(np.diff(lost) >= 0.0)
    # What entered through the port covers what is stored at every sample ...
    assert np.all(into >= stored)
    # ... and the dissipated energy is a real share of the 0.505 J of the throw.
    assert lost[-1] > 0.05
    # The stored energy is the elastic potential k delta^(e+1) / (e+1).
    d = np.clip(r["wall.penetration"], 0, None)
    e = 1.0 if wall["law"] == "kelvin_voigt" else wall["exponent"]
    np.testing.assert_allclose(stored, wall["stiffness"] * d ** (e + 1) / (e + 1),
                               rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("wall", [law_param("kelvin_voigt", KV, False),
                                  law_param("hunt_crossley", HC, True)])
def test_a_damped_wall_returns_less_speed_than_it_received(wall):
    r = throw(wall, h=1e-5)
    assert r["wall.penetration"][-1] < 0           # back in free flight
    rebound, impact = r["mass.v[1]"][-1], 1.0
    assert 0 < rebound < impact
    # ... by as much as the contact law says: scipy on the same 1-D contact ODE.
    assert rebound == pytest.approx(contact_exit_speed(wall, impact), rel=1e-2)
    assert r["mass.v[0]"][-1] == pytest.approx(0.1, abs=1e-12)  # no tangential force


@pytest.mark.parametrize("wall", [
    law_param("kelvin_voigt", {**KV, "damping": 0.0}, False),
    law_param("hunt_crossley", {**HC, "damping": 0.0}, False)])
def test_an_undamped_wall_returns_the_impact_speed_with_a_small_step(wall):
    r = throw(wall, h=1e-5)
    assert r["wall.penetration"][-1] < 0
    assert r["mass.v[1]"][-1] == pytest.approx(1.0, rel=1e-2)
    assert np.all(r["wall.E_dissipated"] == 0.0)


def test_hunt_crossley_force_is_continuous_at_first_touch_and_kelvin_voigt_jumps():
    h, v_impact = 1e-4, 1.0
    kv, hc = throw(KV, h), throw({**HC, "damping": 0.5}, h)
    for r in (kv, hc):
        assert r["wall.penetration"][0] < 0
    first_kv = int(np.argmax(kv["wall.penetration"] > 0))
    first_hc = int(np.argmax(hc["wall.penetration"] > 0))
    jump_kv = kv["wall.F[1]"][first_kv] - kv["wall.F[1]"][first_kv - 1]
    jump_hc = hc["wall.F[1]"][first_hc] - hc["wall.F[1]"][first_hc - 1]
    # Kelvin-Voigt jumps by c v_impact (plus k delta of the first sample, delta < v h).
    c = KV["damping"]
    assert c * v_impact <= jump_kv <= c * v_impact + KV["stiffness"] * v_impact * h * 1.01
    # Hunt-Crossley starts from zero: k delta^e (1 + lambda rate) with delta < v h.
    k, e = HC["stiffness"], HC["exponent"]
    assert jump_hc <= k * (v_impact * h) ** e * (1 + 0.5 * v_impact) * 1.01
    assert jump_hc < 0.02 * np.max(hc["wall.F[1]"])


@pytest.mark.parametrize("wall, expected", [
    (KV, lambda F0: F0 / KV["stiffness"]),
    (HC, lambda F0: (F0 / HC["stiffness"]) ** (1 / HC["exponent"])),
], ids=["kelvin_voigt", "hunt_crossley"])
def test_static_penetration_under_a_constant_push(wall, expected):
    F0 = 10.0
    r = throw(wall, h=1e-4, stop=0.4, p0=(0.0, 0.0), v0=(0.0, 0.0), b=150.0,
              push=(0.0, -F0))
    assert r["wall.penetration"][-1] == pytest.approx(expected(F0), rel=1e-6)
    assert r["wall.F[1]"][-1] == pytest.approx(F0, rel=1e-6)
    assert abs(r["mass.v[1]"][-1]) < 1e-8


def test_a_tilted_wall_normal_is_normalised():
    n_raw = np.array([3.0, 4.0])
    n = n_raw / 5.0
    wall = {**KV, "normal": [3.0, 4.0], "point": [0.01, -0.02]}
    # Static push along -n: the penetration is F0 / k, not scaled by |normal| = 5.
    F0 = 10.0
    start = np.array([0.01, -0.02])
    r = throw(wall, h=1e-4, stop=0.4, p0=tuple(start.tolist()), v0=(0.0, 0.0), b=150.0,
              push=tuple((-F0 * n).tolist()))
    assert r["wall.penetration"][-1] == pytest.approx(F0 / KV["stiffness"], rel=1e-6)
    np.testing.assert_allclose(vec(r, "wall.F")[-1], F0 * n, rtol=1e-6)
    # Thrown obliquely: the force is along n, pushes, and the penetration is -(p - point).n.
    r = throw(wall, h=1e-4, p0=tuple((start + 0.0005 * n).tolist()),
              v0=tuple((-1.0 * n + 0.2 * np.array([-n[1], n[0]])).tolist()))
    F, p = vec(r, "wall.F"), vec(r, "mass.p")
    assert np.max(F @ n) > 100.0
    assert np.all(F @ n >= 0.0)
    np.testing.assert_allclose(F[:, 0] * n[1] - F[:, 1] * n[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(r["wall.penetration"], -((p - start) @ n), rtol=0, atol=1e-15)


def test_free_space_gives_no_force():
    r = cosim.loads("""
time: {start: 0, stop: 0.1, step: 0.001}
blocks:
  mass: {type: test.Mass2D, parameters: {p0: [0.0, 0.0], v0: [0.3, -0.4]}}
  env: {type: FreeSpace}
bonds:
  - {between: [mass.flange, env.contact]}
""").run()
    assert r.status == "ok"
    assert np.all(vec(r, "env.F") == 0.0)
    np.testing.assert_allclose(vec(r, "mass.p")[-1], [0.03, -0.04], rtol=0, atol=1e-15)
    assert r.port_energy["env.contact"] == 0.0
