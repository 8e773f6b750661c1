"""The Lee & Li controller's kernels, interpreted against compiled: the same bits.

The controller block is run as the plan runs it (arrays sized from its signals,
``initial_state``, ``parameter_vector``, ``bind``, ``initialize``, then the
``output``/``update`` it has after binding), one copy interpreted and one
through :func:`cosim.kernel.compiled`, over a few thousand samples of
pseudo-random but physically plausible measurements (smooth joint motion, a
coordination error of a few degrees, hand forces of a few newtons, contact
phases of tens of newtons at the slave, rest at the start), for every part of
the control law switched on or off. Every output and state is compared bit for
bit at every sample. The helpers (kinematics, decomposition, 2x2 algebra,
potential fields, PVFC, flywheels) are compared the same way on random
configurations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.teleop import kinematics
from cosim.kernel import compiled, is_kernel
from cosim.teleop import controller, decomposition, flywheel, linalg2, potential, pvfc
from cosim.teleop.controller import N_TANK, LeeLiController

T = 0.002                                  # the controller's period [s]
Q0 = (0.3, 1.2)                            # the paper's start pose [rad]
MASTER = (0.0889, 0.0072, 0.0113)          # a, b, d [kg m^2]
SLAVE = (3.74, 0.2095, 0.286)
MASTER_LINKS = (0.14, 0.14)                # [m]
SLAVE_LINKS = (0.38, 0.36)
N_SAMPLES = 3000

PARAMETER_SETS = {
    "defaults": {},
    "pvfc-sigma-5": {"pvfc_on": 1, "sigma": 5.0},
    "potential-fields": {"slave_region_stiffness": 2000.0,
                         "slave_region": (0.39, 0.47, 0.03, 0.03),
                         "master_region_stiffness": 500.0,
                         "master_region": (0.05, 0.2, 0.04, 0.06)},
    "model-error": {"master_model": (0.0889 * 1.2, 0.0072 * 1.2, 0.0113 * 1.2, 0.14, 0.14),
                    "slave_model": (3.74 * 0.8, 0.2095 * 0.8, 0.286 * 0.8, 0.38, 0.36)},
    "scaling-eta-0.6": {"eta": 0.6, "inertia_scaling_on": 1, "E_locked0": 0.05},
    "scaling-eta-1.5-kinematic": {"eta": 1.5, "alpha_scale": (0.8, 1.25),
                                  "alpha_offset": (0.1, -0.05)},
    "passive-off": {"passive_on": 0},
    "flywheel-euler": {"flywheel": "euler", "E_shape0": 0.0},
    "init-theorem2": {"init_theorem2": 1, "pvfc_on": 1, "sigma": 3.0},
    "no-feedforward-no-potential": {"feedforward_on": 0, "potential_on": 0,
                                    "inertia_scaling_on": 0},
    "empty-flywheels": {"E_locked0": 0.0, "E_shape0": 0.0, "flywheel_inertia": (0.5, 2.0),
                        "flywheel": "ledger"},
    "delivered-rationed": {"E_locked0": 0.0, "E_shape0": 0.02, "accel_bound": (2000.0, 1000.0)},
}

#: Timed parameter changes (sample, name, value), as a diagram's events would make them.
EVENTS = {
    "defaults": [(1000, "Kp", (120.0, 60.0)), (2000, "pvfc_on", 1), (2000, "sigma", 5.0)],
    "pvfc-sigma-5": [(1500, "pvfc_on", 0), (2200, "field_rate", -0.5), (2300, "pvfc_on", 1)],
    "potential-fields": [(1500, "potential_on", 0), (2500, "potential_on", 1)],
}


#: What each drive must reach (the outputs y: 4 E_locked, 5 E_shape, 6 E_coordination,
#: 8 kappa_c1, 10 p, 11 xg_locked, 12 xg_shape, 13 c_coordination).
COVERS = {
    "defaults": {"the coordination ledger scaling the P-action (after the Kp change)":
                 lambda y: (y[:, 13] < 1.0).any()},
    "scaling-eta-0.6": {"the locked flywheel running out":
                        lambda y: y[:, 4].min() < 1e-3 and (y[:, 11] < 1.0).any()},
    "potential-fields": {"a barrier holding energy": lambda y: y[:, 8].max() > 1.0,
                         "region C both ways": lambda y: (y[:, 10] == 0.0).any()
                         and (y[:, 10] == 1.0).any()},
    "init-theorem2": {"region C both ways": lambda y: (y[:, 10] == 0.0).any()
                      and (y[:, 10] == 1.0).any()},
    "flywheel-euler": {"the shape flywheel below the threshold f_o":
                       lambda y: (y[:, 12] < 1.0).any()},
    "passive-off": {"a tank tallied below zero": lambda y: y[:, 4].min() < 0.0},
    "empty-flywheels": {"both flywheels at the threshold": lambda y: (y[:, 11] < 1.0).all()
                        and (y[:, 12] < 1.0).any()},
    "delivered-rationed": {"the storage rationing every action for its worst period":
                           lambda y: (y[:, 13] < 1.0).any()},
}


def bits(values) -> np.ndarray:
    """The uint64 patterns of a number, an array or nested tuples of numbers."""
    def flat(v):
        if isinstance(v, tuple):
            return [x for item in v for x in flat(item)]
        return list(np.ravel(np.asarray(v, dtype=np.float64)))
    return np.array(flat(values), dtype=np.float64).view(np.uint64)


def assert_same_bits(interpreted, fast, what=""):
    a, b = bits(interpreted), bits(fast)
    assert a.shape == b.shape, what
    if not np.array_equal(a, b):
        i = int(np.flatnonzero(a != b)[0])
        pytest.fail(f"{what}: element {i} differs: {a.view(np.float64)[i]!r} interpreted, "
                    f"{b.view(np.float64)[i]!r} compiled")


def measurements(seed: int, n: int, alpha=(1.0, 1.0), offset=(0.0, 0.0)):
    """(n, 12) inputs (q1, qd1, q2, qd2, f1, f2) of a plausible teleoperation.

    The master moves smoothly about the start pose (velocities of about a rad/s),
    the slave follows in the scaled coordinates q2a = A q2 + o with an error of a
    few degrees; the hand pushes with a few newtons; in contact phases the slave
    feels tens of newtons. Everything is at rest for the first samples.
    """
    rng = np.random.default_rng(seed)
    A, o = np.asarray(alpha, dtype=float), np.asarray(offset, dtype=float)
    u = np.zeros((n, 12))
    q1, qd1 = np.array(Q0), np.zeros(2)
    e, ed = np.zeros(2), np.zeros(2)
    f1, f2 = np.zeros(2), np.zeros(2)
    contact = False
    for k in range(n):
        if k >= 20:  # at rest, no force, at first
            qd1 = 0.98 * qd1 - 2.0 * T * (q1 - Q0) + rng.normal(0.0, 0.15, 2)
            ed = 0.9 * ed - 20.0 * T * e + rng.normal(0.0, 0.02, 2)
            f1 = 0.97 * f1 + rng.normal(0.0, 0.6, 2)
            if rng.random() < 1.0 / 300.0:
                contact = not contact
            target = np.array([-10.0, -60.0]) if contact else np.zeros(2)
            f2 = 0.9 * f2 + 0.1 * target + rng.normal(0.0, 8.0 if contact else 0.5, 2)
        q1 = q1 + T * qd1
        e = e + T * ed
        q2a, qd2a = q1 + e, qd1 + ed
        u[k] = np.concatenate([q1, qd1, (q2a - o) / A, qd2a / A, f1, f2])
    return u


class Copy:
    """The block's arrays as the plan lays them out, and its step functions after bind."""

    def __init__(self, block: LeeLiController, fast: bool):
        self.block = block
        nu = sum(s.size for s in block.input_signals)
        ny = sum(s.size for s in block.output_signals)
        self.u, self.y = np.zeros(nu), np.zeros(ny)
        pos = 0
        for sig in block.input_signals:
            if sig.default is not None:
                self.u[pos:pos + sig.size] = sig.default
            pos += sig.size
        self.x = np.zeros(block.num_states())
        self.x[:] = block.initial_state()
        self.p = np.zeros(block.parameter_vector().size)
        self.p[:] = block.parameter_vector()
        block.bind(self.u, self.x, self.p, self.y)
        output, update = block.output, block.update
        assert is_kernel(output) and is_kernel(update)
        self.output = compiled(output) if fast else output
        self.update = compiled(update) if fast else update

    def start(self, t0: float, t_stop: float):
        self.block.initialize(t0, t_stop, self.u, self.x, self.p)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_controller_block_compiled_gives_the_interpreted_bits(name):
    params = PARAMETER_SETS[name]
    slow = Copy(LeeLiController("c", dict(params), T), fast=False)
    fast = Copy(LeeLiController("c", dict(params), T), fast=True)
    assert_same_bits(slow.x, fast.x, "initial state")
    assert_same_bits(slow.p, fast.p, "parameters")
    inputs = measurements(sum(map(ord, name)), N_SAMPLES,
                          params.get("alpha_scale", (1.0, 1.0)),
                          params.get("alpha_offset", (0.0, 0.0)))
    events = sorted(EVENTS.get(name, []))
    slow.start(0.0, N_SAMPLES * T)
    fast.start(0.0, N_SAMPLES * T)
    ys = np.empty((N_SAMPLES, slow.y.size))
    for k in range(N_SAMPLES):
        t = k * T
        while events and events[0][0] == k:
            _, parameter, value = events.pop(0)
            for c in (slow, fast):
                c.block.set_parameter(parameter, value, c.p)
                c.output(t, c.u, c.x, c.p, c.y)   # the loop shows an event's change at once
            assert_same_bits(slow.y, fast.y, f"{name}: outputs after the event at sample {k}")
        for c in (slow, fast):
            c.u[:] = inputs[k]
            c.output(t, c.u, c.x, c.p, c.y)
        assert_same_bits(slow.y, fast.y, f"{name}: outputs at sample {k}")
        assert_same_bits(slow.x, fast.x, f"{name}: state after the output at sample {k}")
        for c in (slow, fast):
            c.update(t, T, c.u, c.x, c.p)
        assert_same_bits(slow.x, fast.x, f"{name}: state after the update at sample {k}")
        ys[k] = slow.y
    # The drive made the law act, and reach the branches this parameter set is for.
    assert np.all(np.isfinite(ys)) and np.all(np.isfinite(slow.x))
    assert (ys[:, 9] > 0.0).sum() > N_SAMPLES // 10              # the controller supplied
    assert (np.abs(ys[:, :4]).max(axis=1) > 1e-3).sum() > N_SAMPLES // 2
    for what, reached in COVERS.get(name, {}).items():
        assert reached(ys), f"{name}: the drive never reached: {what}"


# ------------------------------------------------------------- the helper kernels


def random_states(seed, count=300):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (tuple(rng.uniform(-math.pi, math.pi, 2)), tuple(rng.normal(0.0, 2.0, 2)),
               tuple(rng.uniform(-math.pi, math.pi, 2)), tuple(rng.normal(0.0, 2.0, 2)))


def check(fn, *args):
    """fn(*args) interpreted and compiled give the same bits; returns the result."""
    slow = fn(*args)
    assert_same_bits(slow, compiled(fn)(*args), f"{fn.__name__}{args}")
    return slow


HELPERS = [kinematics.forward_entries, kinematics.jacobian_entries,
           kinematics.inertia_entries, kinematics.coriolis_entries,
           linalg2.add, linalg2.sub, linalg2.scale, linalg2.transpose, linalg2.matmul,
           linalg2.tmatmul, linalg2.matvec, linalg2.tmatvec, linalg2.dot, linalg2.quad,
           linalg2.solve,
           decomposition.decompose_entries, decomposition.shape_coriolis,
           decomposition.joint_torques, decomposition.split_forces,
           potential.barrier_entries, potential.joint_potential_entries,
           pvfc.paper_field_entries, pvfc.field_entries, pvfc.normalise, pvfc.pvfc_entries,
           flywheel.speed, flywheel.x_g, flywheel.g, flywheel.fund, flywheel.euler_speed,
           controller.locked_inertia_entries, controller.guidance_field,
           controller.guidance_torque, controller.control_law,
           LeeLiController.output, LeeLiController.update]


@pytest.mark.parametrize("fn", HELPERS, ids=lambda f: f.__qualname__)
def test_every_function_the_controller_calls_is_a_kernel(fn):
    assert is_kernel(fn)


@pytest.mark.parametrize("robot, links", [(MASTER, MASTER_LINKS), (SLAVE, SLAVE_LINKS)],
                         ids=["master", "slave"])
def test_kinematics_kernels_compiled_give_the_interpreted_bits(robot, links):
    a, b, d = robot
    for q1, qd1, _, _ in random_states(1):
        check(kinematics.forward_entries, q1[0], q1[1], *links)
        check(kinematics.jacobian_entries, q1[0], q1[1], *links)
        check(kinematics.inertia_entries, q1[1], a, b, d)
        check(kinematics.coriolis_entries, q1[1], qd1[0], qd1[1], b)
    # and the array faces give the kernels' numbers
    q, qd = np.array([0.4, -1.1]), np.array([0.3, 2.0])
    assert_same_bits(kinematics.forward(q, *links), kinematics.forward_entries(0.4, -1.1, *links))
    assert_same_bits(kinematics.jacobian(q, *links),
                     kinematics.jacobian_entries(0.4, -1.1, *links))
    assert_same_bits(kinematics.inertia(q, a, b, d), kinematics.inertia_entries(-1.1, a, b, d))
    assert_same_bits(kinematics.coriolis(q, qd, b),
                     kinematics.coriolis_entries(-1.1, 0.3, 2.0, b))


def test_linalg2_kernels_compiled_give_the_interpreted_bits():
    rng = np.random.default_rng(2)
    for _ in range(300):
        A, B = tuple(rng.normal(0.0, 3.0, 4)), tuple(rng.normal(0.0, 3.0, 4))
        u, v = tuple(rng.normal(0.0, 3.0, 2)), tuple(rng.normal(0.0, 3.0, 2))
        s = float(rng.normal())
        for fn, args in ((linalg2.add, (A, B)), (linalg2.sub, (A, B)), (linalg2.scale, (s, A)),
                         (linalg2.transpose, (A,)), (linalg2.matmul, (A, B)),
                         (linalg2.tmatmul, (A, B)), (linalg2.matvec, (A, v)),
                         (linalg2.tmatvec, (A, v)), (linalg2.dot, (u, v)),
                         (linalg2.quad, (u, A, v)), (linalg2.solve, (A, B))):
            check(fn, *args)
        X = linalg2.solve(A, B)
        np.testing.assert_allclose(np.reshape(linalg2.matmul(A, X), (2, 2)),
                                   np.reshape(B, (2, 2)),
                                   atol=1e-9 * np.abs(A).max() * np.abs(X).max())


MODELS = [(MASTER, SLAVE), (tuple(1.2 * v for v in MASTER), tuple(0.8 * v for v in SLAVE))]


@pytest.mark.parametrize("master, slave", MODELS, ids=["accurate", "wrong"])
def test_decomposition_kernels_compiled_give_the_interpreted_bits(master, slave):
    rng = np.random.default_rng(3)
    rho = 15.0
    for q1, qd1, q2, qd2 in random_states(4):
        M1 = kinematics.inertia_entries(q1[1], *master)
        M2 = kinematics.inertia_entries(q2[1], *slave)
        C1 = kinematics.coriolis_entries(q1[1], qd1[0], qd1[1], master[1])
        C2 = kinematics.coriolis_entries(q2[1], qd2[0], qd2[1], slave[1])
        phi = check(decomposition.decompose_entries, rho, M1, M2, C1, C2, qd1, qd2)[0]
        check(decomposition.shape_coriolis, rho, phi, C1, C2)
        check(decomposition.joint_torques, rho, phi, tuple(rng.normal(0.0, 5.0, 2)),
              tuple(rng.normal(0.0, 5.0, 2)))
        check(decomposition.split_forces, rho, phi, tuple(rng.normal(0.0, 3.0, 2)),
              tuple(rng.normal(0.0, 30.0, 2)))


def test_potential_kernels_compiled_give_the_interpreted_bits():
    rng = np.random.default_rng(5)
    outside = 0
    for _ in range(300):
        q = tuple(rng.uniform(-math.pi, math.pi, 2))
        center, radii = tuple(rng.uniform(-0.3, 0.3, 2)), tuple(rng.uniform(0.05, 0.3, 2))
        k = float(rng.choice([0.0, rng.uniform(10.0, 5000.0)]))
        value = check(potential.joint_potential_entries, *q, *SLAVE_LINKS, *center, *radii,
                      k)[0]
        p = kinematics.forward_entries(*q, *SLAVE_LINKS)
        check(potential.barrier_entries, *p, *center, *radii, k)
        outside += value > 0.0
    assert outside > 50


def test_pvfc_kernels_compiled_give_the_interpreted_bits():
    rng = np.random.default_rng(6)
    rho = 15.0
    for q1, qd1, q2, qd2 in random_states(7):
        field = check(pvfc.field_entries, q1, q2, 0.5, 1.0, -math.pi / 2, 2.0)
        check(pvfc.paper_field_entries, q1[0], q2[1], 1.0, -math.pi / 2, 2.0)
        M1 = kinematics.inertia_entries(q1[1], *MASTER)
        M2 = kinematics.inertia_entries(q2[1], *SLAVE)
        M_L = linalg2.add(linalg2.scale(rho, M1), M2)
        C_L = tuple(rng.normal(0.0, 1.0, 4))
        E_V, sigma = float(rng.uniform(0.1, 2.0)), float(rng.uniform(-10.0, 10.0))
        V = check(pvfc.normalise, field, M_L, E_V)
        check(pvfc.pvfc_entries, V, tuple(rng.normal(0.0, 1.0, 2)), qd1, M_L, C_L, E_V, sigma)
    assert_same_bits(check(pvfc.normalise, (0.0, 0.0), (1.0, 0.0, 0.0, 1.0), 0.5), (0.0, 0.0))


def test_controller_helpers_compiled_give_the_interpreted_bits():
    for params in (PARAMETER_SETS["pvfc-sigma-5"], PARAMETER_SETS["scaling-eta-1.5-kinematic"]):
        p = LeeLiController("c", dict(params, pvfc_on=1), T).parameter_vector()
        for q1, qd1, q2, qd2 in random_states(8, 100):
            M_L = check(controller.locked_inertia_entries, q1, q2, p)
            check(controller.guidance_field, q1, q2, p)
            check(controller.guidance_torque, q1, q2, qd1, qd2, qd1, M_L, M_L, p)


def test_flywheel_kernels_compiled_give_the_interpreted_bits_at_the_edges():
    rng = np.random.default_rng(9)
    edges = [0.0, -0.0, 1e-300, -1e-300, 1e-12, -1e-12, 0.01, -0.01, 0.5, -3.0, 2.0]
    values = edges + list(rng.normal(0.0, 1.0, 40)) + list(rng.exponential(0.01, 20))
    for e in values:
        check(flywheel.speed, e, 1.0)
        check(flywheel.speed, e, 0.3)
        check(flywheel.x_g, e, 0.01)
        check(flywheel.g, e, 0.01)
        check(flywheel.euler_speed, e, 3.0, 0.5, T)
        for supply in edges:
            for wanted in (0.0, 0.3, 1.0):
                check(flywheel.fund, wanted, supply, e)
                check(flywheel.fund, wanted, e, supply)
    # Python's max(-0.0, 0.0) is -0.0: the kernels keep the builtins' signed zeros.
    assert math.copysign(1.0, flywheel.speed(-0.0, 1.0)) == -1.0
    assert flywheel.fund(1.0, 2.0, -0.5) == 0.0


def test_the_kernels_read_module_constants_only():
    """No dictionary look-ups at run time: every parameter offset is an integer constant."""
    for name, i in controller.P.items():
        assert getattr(controller, "P_" + name.upper()) == i
    assert controller.N_TANK == N_TANK == 18
