"""Lumped mechanical elements with LinearMechanicalPorts.

Power is positive into the block. A :class:`Mass` takes force in and gives
velocity out (admittance); a :class:`SpringDamper` to ground takes velocity in
and gives out the force it applies to its neighbour (impedance). Both update
exactly for inputs held over the step.
"""

from __future__ import annotations

import numpy as np

from cosim.block import Block, BlockConfigError, PowerPortDecl
from cosim.blocks.registry import register_block
from cosim.kernel import kernel
from cosim.ports import Parameter, Signal


@register_block
class Mass(Block):
    """A point mass m on a line: m dv/dt = F.

    With F held over a step of h seconds the update is exact:
    x += v h + F h^2 / (2 m), v += F h / m.
    """

    parameters = (
        Parameter("m", 1.0, "kg", "mass"),
        Parameter("x0", 0.0, "m", "initial position"),
        Parameter("v0", 0.0, "m/s", "initial velocity"),
    )
    inputs = (Signal("F", unit="N", default=0.0, description="force acting on the mass"),)
    outputs = (
        Signal("v", unit="m/s"),
        Signal("x", unit="m"),
        Signal("E_kinetic", unit="J"),
    )
    power_ports = (PowerPortDecl("flange", "LinearMechanicalPort", effort="F", flow="v"),)
    stored_energy = "E_kinetic"
    passive_one_port = True

    def configure(self) -> None:
        if self.params["m"] <= 0:
            raise BlockConfigError("mass m must be > 0 kg", "m")

    def num_states(self) -> int:
        return 2

    def initial_state(self) -> np.ndarray:
        return np.array([self.params["x0"], self.params["v0"]])

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        y[0] = x[1]
        y[1] = x[0]
        y[2] = 0.5 * p[0] * x[1] * x[1]

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        a = u[0] / p[0]
        x[0] += x[1] * h + 0.5 * a * h * h
        x[1] += a * h


@register_block
class SpringDamper(Block):
    """A linear spring k and damper c between ground and the port.

    The elongation s integrates the port velocity; the block applies the force
    -(k s + c v) to its neighbour. Stored energy k s^2 / 2; dissipated energy
    integrates c v^2. The force depends directly on the velocity through the
    damper (feedthrough).
    """

    parameters = (
        Parameter("k", 100.0, "N/m", "stiffness"),
        Parameter("c", 0.0, "N.s/m", "damping"),
        Parameter("s0", 0.0, "m", "initial elongation"),
    )
    inputs = (Signal("v", unit="m/s", default=0.0, description="port velocity"),)
    outputs = (
        Signal("F", unit="N", feedthrough=("v",),
               description="force the block applies to its neighbour"),
        Signal("E_spring", unit="J"),
        Signal("E_damper", unit="J"),
    )
    power_ports = (PowerPortDecl("flange", "LinearMechanicalPort", effort="F", flow="v"),)
    stored_energy = "E_spring"
    dissipated_energy = "E_damper"
    passive_one_port = True

    def num_states(self) -> int:
        return 2  # elongation [m], dissipated energy [J]

    def initial_state(self) -> np.ndarray:
        return np.array([self.params["s0"], 0.0])

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        y[0] = -(p[0] * x[0] + p[1] * u[0])
        y[1] = 0.5 * p[0] * x[0] * x[0]
        y[2] = x[1]

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        x[0] += u[0] * h
        x[1] += p[1] * u[0] * u[0] * h
