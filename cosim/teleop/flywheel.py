"""The passive implementation in sampled data: flywheels as exact energy ledgers.

In continuous time (Lee & Li, Section V, (56)-(69)) the feedforward actions are
funded by two fictitious flywheels: the locked one pays for the inertia scaling
T0_L, the shape one for the feedforward cancellation and recaptures damping
energy. A sampled controller holds its torque over each period T, and a literal
explicit-Euler update of the flywheel ODEs is *not* passive: each step adds
energy of order (T Tf)^2 / Mf, large near zero speed where g = sign(x)/f_o
(PAPER_NOTES item 7). The ledger keeps, per sample, the energy a flywheel gives
equal to the energy the action it funds takes over that sample, computed with
the same sampled velocities the action will meet, and scales the action down
when it would overdraw:

    locked:  c_L = min(x g(x), E_L / s_L)             E_L <- E_L - c_L s_L
    shape:   c_E = min(p(t), (E_E + r) / s_E)          E_E <- E_E + r - c_E s_E
    coordination (P-action and potential fields, the storage kappa_c,1 (52)):
             c_P = min(1, E_P / s_P)                   E_P <- E_P - c_P s_P

with s the energy each action would supply over the sample (positive: out of
the controller), r = x g(x) qE_dot^T Kv qE_dot T the recaptured damping energy,
x = sqrt(2 E / Mf) the flywheel speed and x g(x) = min(1, |x| / f_o) (68). The
controller storage kappa_c = E_L + E_E + E_P then falls by at least the sampled
controller supply over every sample: sum of sampled supplies <= kappa_c(0) -
kappa_c(k), exactly, in the controller's own books (``flywheel: ledger``). What
the plants receive differs by the energy the zero-order hold creates; with
``flywheel: delivered`` the controller settles that difference at the next
sample (:func:`pay`) from a reserve it keeps for it, so that Theorem 1 item 1
holds for the energy the plants actually received (cosim.teleop.controller).
E_P starts at kappa_c,1(0) and follows the sampled spring; its distance from the
true kappa_c,1(q) is the sampling residual, reported, not hidden.

Every function here is a kernel (:mod:`cosim.kernel`). ``min``/``max`` are
written as the comparisons Python's builtins make (first argument unless the
second is strictly smaller/larger), so signed zeros come out the same compiled.
"""

from __future__ import annotations

import math

from cosim.kernel import kernel


@kernel
def speed(energy: float, inertia: float) -> float:
    """Flywheel speed |x| [rad/s] holding ``energy`` [J] with ``inertia`` [kg m^2]."""
    held = 0.0 if 0.0 > energy else energy  # noqa: FURB136 (max(energy, 0.0), spelled out)
    return math.sqrt(2.0 * held / inertia)


@kernel
def x_g(x: float, f_o: float) -> float:
    """x g(x) = min(1, |x| / f_o): how much of a funded action a flywheel allows (68)."""
    ratio = abs(x) / f_o
    return ratio if ratio < 1.0 else 1.0  # noqa: FURB136 (min(1.0, ratio), spelled out)


@kernel
def g(x: float, f_o: float) -> float:
    """The threshold function g of (68)."""
    if abs(x) > f_o:
        return 1.0 / x
    if x != 0.0:
        return math.copysign(1.0 / f_o, x)
    return 1.0 / f_o


#: Overdrafts below this [J] are round-off, not demand: granted, and charged.
ROUND_OFF_J = 1e-12


@kernel
def fund(wanted: float, supply: float, available: float) -> float:
    """The share c <= wanted of an action supplying ``supply`` [J] that ``available`` [J]
    can pay for (an action that returns energy, supply <= 0, is always allowed).

    A request that overdraws by round-off only is granted in full (the ledger then
    goes below zero by as much, and keeps the account exact), so an empty ledger at
    rest does not switch its action off for noise.
    """
    if supply <= 0.0 or wanted * supply <= available + ROUND_OFF_J:
        return wanted
    return (0.0 if 0.0 > available else available) / supply  # noqa: FURB136 (max(available, 0))


@kernel
def euler_speed(x: float, torque: float, inertia: float, T: float) -> float:
    """One explicit-Euler step of Mf xdd = Tf: the literal, non-passive update."""
    return x + T * torque / inertia


@kernel
def pay(amount: float, first: float, second: float, third: float):
    """Take ``amount`` [J] from three ledgers in turn (each down to zero, the rest from the
    last one); a negative amount is credited to the first. Returns the three."""
    if amount <= 0.0:
        return first - amount, second, third
    take = first if amount > first else amount   # noqa: FURB136 (min, spelled out)
    take = 0.0 if 0.0 > take else take
    first, amount = first - take, amount - take
    take = second if amount > second else amount
    take = 0.0 if 0.0 > take else take
    return first, second - take, third - (amount - take)
