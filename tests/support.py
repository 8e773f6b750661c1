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



class LineWall(Block):
    """A memoryless one-sided wall at x = 0 on a line: in contact while x > 0.

    The force on the body is F = -(k x + c v) while the position input x [m] is
    > 0, else 0 (feedthrough on x and v). E_stored = k x^2 / 2 [J] in contact;
    E_dissipated [J] integrates c v^2 h with the velocity held over the update, in
    contact only. No state but the dissipation, so its only storage is what its
    input x says: a passive one-port. A stiff wall held half a step late by the
    body acts as a negative damping k h / 2 [N s/m]: the coupling creates about
    (k h / 2) integral v^2 dt (tests/energy/test_audit_truth.py,
    tests/energy/audit_harness.py).
    """

    type_name = "test.LineWall"
    parameters = (Parameter("k", 3.3e4, "N/m", "stiffness"),
                  Parameter("c", 60.0, "N.s/m", "damping"))
    inputs = (Signal("x", 1, "m", default=0.0, description="penetration, > 0 in contact"),
              Signal("v", 1, "m/s", default=0.0, description="velocity of the body"))
    outputs = (Signal("F", 1, "N", feedthrough=("x", "v"),
                      description="force the wall applies to the body"),
               Signal("E_stored", 1, "J", feedthrough=("x",)),
               Signal("E_dissipated", 1, "J"))
    power_ports = (PowerPortDecl("contact", "LinearMechanicalPort", effort="F", flow="v"),)
    stored_energy = "E_stored"
    dissipated_energy = "E_dissipated"
    passive_one_port = True

    def num_states(self):
        return 1  # dissipated energy [J]

    @staticmethod
    def output(t, u, x, p, y):
        if u[0] > 0.0:
            y[0] = -(p[0] * u[0] + p[1] * u[1])
            y[1] = 0.5 * p[0] * u[0] * u[0]
        else:
            y[0] = 0.0
            y[1] = 0.0
        y[2] = x[0]

    @staticmethod
    def update(t, h, u, x, p):
        if u[0] > 0.0:
            x[0] += p[1] * u[1] * u[1] * h


for _cls in (Mass2D, LineWall):
    cosim.register_block(_cls)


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


#: C functions for :class:`ForeignCall`: one that never returns (deaf to signals, as an
#: FMU's step stuck in an endless loop), one that segfaults.
SPIN_C = "void spin(void) { for (;;) { __asm__ volatile(\"\"); } }\n"
CRASH_C = "void crash(void) { *(volatile int *)0 = 1; }\n"


def shared_library(folder, name: str, source: str):
    """``folder/lib<name>.so`` built with gcc from the C ``source``; its path."""
    import subprocess
    from pathlib import Path
    c_file, library = Path(folder) / f"{name}.c", Path(folder) / f"lib{name}.so"
    c_file.write_text(source)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O0", "-o", str(library), str(c_file)],
                   check=True)
    return library


class ForeignCall(Block):
    """Calls ``function()`` (``spin`` by default) of the shared library ``library`` once
    its time reaches ``stuck_at`` [s]: a C loop that never returns (an FMU whose step
    hangs, deaf to signals), or a function that segfaults. Before that its output is
    the time."""

    type_name = "test.ForeignCall"
    parameters = (Parameter("library", "", kind="any", tunable=False),
                  Parameter("function", "spin", kind="any", tunable=False),
                  Parameter("stuck_at", 0.5, "s", tunable=False))
    outputs = (Signal("y", 1, "s"),)

    def configure(self) -> None:
        import ctypes
        self.spin = getattr(ctypes.CDLL(self.params["library"]), self.params["function"]) \
            if self.params["library"] else None

    def output(self, t, u, x, p, y):
        y[0] = t
        if self.spin is not None and t >= self.params["stuck_at"]:
            self.spin()

    def update(self, t, h, u, x, p):
        pass
