"""The quarter car: a chassis Mass bonded to a QuarterCarWheel, against independent facts.

* the wheel's own energy balance, E_port + W_road = Delta E_stored + E_dissipated,
  recomputed from its recorded outputs at every sample;
* the co-simulated trajectory against ``monolithic_reference`` (scipy's DOP853 on
  the uncoupled 4-state ODE), with the first-order error the held coupling makes;
* on a flat road without damping, the reference conserves energy and the
  co-simulation's energy error halves with the step;
* the compiled loop and the Python loop give the same bits, and so do the
  kernels called directly.
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.block import BlockConfigError
from cosim.blocks.quarter_car import QuarterCarWheel, monolithic_reference, road
from cosim.kernel import compiled

from ..conftest import ROOT

YAML = ROOT / "diagrams" / "examples" / "quarter_car.yaml"
M_S, M_U, K_S, K_T = 250.0, 40.0, 16000.0, 160000.0
H_BUMP = 0.05

# Flat road, no damping, the suspension stretched 1 cm (the chassis placed to match).
FLAT = {"blocks.wheel.parameters.bump_height": 0.0, "blocks.wheel.parameters.c_s": 0.0,
        "blocks.wheel.parameters.c_t": 0.0, "blocks.wheel.parameters.d0": 0.01,
        "blocks.chassis.parameters.x0": 0.01}
FLAT_REF = {"bump_height": 0.0, "c_s": 0.0, "c_t": 0.0, "d0": 0.01}


def run(overrides=None, **options):
    r = cosim.load(YAML, overrides).run(**options)
    assert r.status == "ok", r.error
    return r


def total_energy(x_body, v_body, x_wheel, v_wheel):
    """Chassis kinetic + suspension spring + tyre spring + wheel kinetic energy [J], flat road."""
    d = x_body - x_wheel
    return 0.5 * M_S * v_body ** 2 + 0.5 * K_S * d ** 2 + 0.5 * K_T * x_wheel ** 2 + \
        0.5 * M_U * v_wheel ** 2


# ----------------------------------------------------------------- the road


def test_road_is_the_raised_cosine_bump_and_its_derivative():
    t = np.linspace(0.0, 0.3, 3001)
    z, zdot = np.array([road(ti, H_BUMP, 0.1, 0.1) for ti in t]).T
    inside = (t >= 0.1) & (t <= 0.2)
    np.testing.assert_allclose(z[inside], H_BUMP / 2 * (1 - np.cos(2 * np.pi * (t[inside] - 0.1)
                                                                   / 0.1)), atol=1e-15)
    assert np.all(z[~inside] == 0.0) and np.all(zdot[~inside] == 0.0)
    assert z.max() == pytest.approx(H_BUMP, rel=1e-12)
    # The analytic rate is the derivative of the height: central differences are off by
    # at most max|z'''| dt^2 / 6 where both neighbours are on the bump (z'' jumps at its ends).
    dt = t[1] - t[0]
    both = inside[:-2] & inside[2:]
    bound = H_BUMP / 2 * (2 * np.pi / 0.1) ** 3 * dt ** 2 / 6
    np.testing.assert_allclose(zdot[1:-1][both], ((z[2:] - z[:-2]) / (2 * dt))[both],
                               rtol=0, atol=1.01 * bound)
    assert np.max(np.abs(zdot)) == pytest.approx(H_BUMP * np.pi / 0.1, rel=1e-6)


# ----------------------------------------------------------------- the wheel's balance


@pytest.mark.parametrize("c_t", [0.0, 200.0])
def test_wheel_energy_balance_holds_at_every_sample(c_t):
    """E_port + W_road = E_stored - E_stored(0) + E_dissipated to RK4 accuracy.

    Measured at the YAML's 1 ms step (RK4 substeps of 0.1 ms): 4.4e-11 of the largest
    energy (367 J dissipated), 1.1e-8 at a 4 ms step (the residual goes as dt^4).
    """
    r = run({"blocks.wheel.parameters.c_t": c_t})
    ep, es, ed, wr = (r[f"wheel.{c}"] for c in ("E_port", "E_stored", "E_dissipated", "W_road"))
    scale = max(np.max(np.abs(a)) for a in (ep, es, ed, wr))
    residual = ep + wr - (es - es[0]) - ed
    assert np.max(np.abs(residual)) < 1e-9 * scale
    # The terms are not trivially zero: the road supplies what the dampers dissipate.
    assert ed[-1] > 300.0 and wr[-1] > 300.0 and np.all(np.diff(ed) >= 0.0)
    # The outputs the balance uses are the block's states and the road.
    np.testing.assert_array_equal(r["wheel.z_road"],
                                  [road(t, H_BUMP, 0.1, 0.1)[0] for t in r.times])
    z = r["wheel.z_road"]
    np.testing.assert_allclose(es, 0.5 * K_S * r["wheel.d"] ** 2 + 0.5 * K_T *
                               (r["wheel.x_wheel"] - z) ** 2 + 0.5 * M_U * r["wheel.v_wheel"] ** 2,
                               rtol=1e-13, atol=1e-15)
    # The port force is the suspension force on the chassis, with the chassis velocity.
    np.testing.assert_allclose(r["wheel.F"], -(K_S * r["wheel.d"] + 1000.0 *
                                               (r["chassis.v"] - r["wheel.v_wheel"])),
                               rtol=1e-12, atol=1e-9)


# ----------------------------------------------------------------- against the reference


def test_cosimulation_converges_to_the_monolithic_reference_at_first_order():
    """The held chassis velocity lags by about half a step, so the chassis position is off
    by about (h/2) max|v_body| (the wheel integrates its deflection from the held value).

    Measured, 0.5 s horizon, Gauss-Seidel: chassis 1.457e-5 m at h = 0.1 ms
    (2.9e-4 of the bump height; (h/2) max|v_body| = 1.62e-5 m), wheel 6.5e-7 m; at 1 ms
    ten times both (1.459e-4 m, 6.48e-6 m).
    """
    errors = {}
    for h in (1e-4, 1e-3):
        r = run({"time.step": h, "time.stop": 0.5})
        ref = monolithic_reference(r.times)
        errors[h] = (np.max(np.abs(r["chassis.x"] - ref.x_body)),
                     np.max(np.abs(r["wheel.x_wheel"] - ref.x_wheel)))
        assert errors[h][0] < h / 2 * np.max(np.abs(ref.v_body))
        assert errors[h][1] < 0.1 * errors[h][0]
        assert np.max(ref.x_body) > 0.3 * H_BUMP  # the bump moves the chassis
    assert errors[1e-4][0] < 2e-5 and errors[1e-4][1] < 1e-6
    for k in range(2):
        assert 9.5 < errors[1e-3][k] / errors[1e-4][k] < 10.5


def test_reference_rejects_unknown_parameters():
    with pytest.raises(KeyError, match="k_tire"):
        monolithic_reference([0.0, 1.0], {"k_tire": 1.0})


# ----------------------------------------------------------------- energy, flat road


def test_flat_road_reference_conserves_energy_and_cosimulation_error_is_first_order():
    """Without damping and road, the quarter car conserves 0.8 J (k_s d0^2 / 2).

    The reference keeps it to 1.5e-14 of itself. The co-simulation does not: Jacobi
    creates energy steadily (measured +5.5 %, +2.7 %, +1.4 % after 1 s at 1, 0.5,
    0.25 ms); Gauss-Seidel keeps a bounded error (max 0.39 %, 0.20 %, 0.099 %). Both
    halve with the step.
    """
    t = np.linspace(0.0, 1.0, 1001)
    ref = monolithic_reference(t, FLAT_REF)
    e_ref = total_energy(*ref)
    assert e_ref[0] == pytest.approx(0.8, rel=1e-14)
    assert np.max(np.abs(e_ref - e_ref[0])) < 1e-11 * e_ref[0]
    assert np.ptp(ref.x_wheel) > 1e-3  # it does oscillate
    for algorithm in ("jacobi", "gauss-seidel"):
        drift = []
        for h in (1e-3, 5e-4, 2.5e-4):
            r = run({**FLAT, "time.step": h, "time.stop": 1.0}, algorithm=algorithm)
            energy = r["chassis.E_kinetic"] + r["wheel.E_stored"]
            assert energy[0] == pytest.approx(0.8, rel=1e-14)
            drift.append(np.max(np.abs(energy - energy[0])) / energy[0])
        assert 1e-4 < drift[0] < 0.1, algorithm
        for coarse, fine in zip(drift, drift[1:]):
            assert 1.9 < coarse / fine < 2.2, (algorithm, drift)


# ----------------------------------------------------------------- compiled = interpreted


def test_compiled_and_python_loops_record_the_same_bits():
    slow = run(engine="python")
    fast = run(engine="compiled")
    assert slow.engine == "python" and fast.engine == "compiled"
    assert slow.columns == fast.columns and "wheel.W_road" in slow.columns
    assert np.array_equal(slow.times, fast.times)
    assert np.array_equal(slow.data.view(np.uint64), fast.data.view(np.uint64))


def test_compiled_kernels_give_the_interpreted_bits():
    """Random chassis velocities over a bump crossed in 20 steps, tyre damping on."""
    block = QuarterCarWheel("w", {"c_t": 150.0, "bump_start": 0.02, "bump_duration": 0.02,
                                  "x0": 0.001, "v0": -0.2, "d0": 0.003, "substeps": 3})
    h, steps = 1e-3, 60
    x = [block.initial_state() for _ in range(2)]
    p = block.parameter_vector()
    u = np.zeros(1)
    y = [np.zeros(9) for _ in range(2)]
    outputs = (block.output, compiled(block.output))
    updates = (block.update, compiled(block.update))
    rng = np.random.default_rng(5)
    for n in range(steps):
        t = n * h
        u[0] = rng.normal(0.0, 0.5)
        for k in range(2):
            outputs[k](t, u, x[k], p, y[k])
        assert np.array_equal(y[0].view(np.uint64), y[1].view(np.uint64)), n
        for k in range(2):
            updates[k](t, h, u, x[k], p)
        assert np.array_equal(x[0].view(np.uint64), x[1].view(np.uint64)), n
    assert np.all(np.isfinite(x[0])) and x[0][5] != 0.0  # the road did work


# ----------------------------------------------------------------- configuration


@pytest.mark.parametrize("name, value", [("m_u", 0.0), ("k_t", -1.0), ("bump_duration", 0.0),
                                         ("substeps", 0)])
def test_bad_parameters_are_refused(name, value):
    with pytest.raises(BlockConfigError, match=name):
        QuarterCarWheel("w", {name: value})
