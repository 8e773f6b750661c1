"""Blocks that only the tests need, registered once for every test module."""

from __future__ import annotations

import math

import numpy as np

import cosim
from cosim import Block, Parameter, PowerPortDecl, Signal


class Mass2D(Block):
    """m dv/dt = F + F_ext - b v in the plane, exact for forces held over the step."""

    type_name = "test.Mass2D"
    parameters = (Parameter("m", 1.0, "kg"), Parameter("b", 0.0, "N.s/m"),
                  Parameter("p0", (0.0, 0.0), "m"), Parameter("v0", (0.0, 0.0), "m/s"))
    inputs = (Signal("F", 2, "N", default=0.0), Signal("F_ext", 2, "N", default=0.0))
    outputs = (Signal("v", 2, "m/s"), Signal("p", 2, "m"), Signal("E_kinetic", 1, "J"))
    power_ports = (PowerPortDecl("flange", "LinearMechanicalPort", effort="F", flow="v"),)
    stored_energy = "E_kinetic"

    def num_states(self):
        return 4

    def initial_state(self):
        return np.concatenate([self.params["p0"], self.params["v0"]]).astype(float)

    @staticmethod
    def output(t, u, x, p, y):
        y[0], y[1] = x[2], x[3]
        y[2], y[3] = x[0], x[1]
        y[4] = 0.5 * p[0] * (x[2] * x[2] + x[3] * x[3])

    @staticmethod
    def update(t, h, u, x, p):
        m, b = p[0], p[1]
        for i in range(2):
            force = u[i] + u[2 + i]
            if b == 0.0:
                a = force / m
                x[i] += x[2 + i] * h + 0.5 * a * h * h
                x[2 + i] += a * h
            else:  # v -> v_inf exponentially with time constant m / b
                v_inf = force / b
                decay = math.exp(-b * h / m)
                x[i] += v_inf * h + (x[2 + i] - v_inf) * (1.0 - decay) * m / b
                x[2 + i] = v_inf + (x[2 + i] - v_inf) * decay



cosim.register_block(Mass2D)


def without_energy_annotation(source_fmu, into) -> "Path":
    """A copy of a source FMU folder without its ``cosim`` energy annotation.

    For tests of what the audit does with an FMU that carries no energy metadata
    (cosim/fmu/energy_annotation.py): the copy builds into its own cached binary.

    Parameters
    ----------
    source_fmu : Path
        A source FMU folder (``modelDescription.xml`` and ``sources/``).
    into : Path
        An empty folder of the test's; the copy is ``into / source_fmu.name``.
    """
    import re
    import shutil
    from pathlib import Path
    copy = Path(into) / Path(source_fmu).name
    shutil.copytree(source_fmu, copy)
    description = copy / "modelDescription.xml"
    text = description.read_text()
    bare = re.sub(r"\s*<VendorAnnotations>.*?</VendorAnnotations>", "", text, flags=re.S)
    if bare == text:
        raise ValueError(f"{description} has no VendorAnnotations to remove")
    description.write_text(bare)
    return copy
