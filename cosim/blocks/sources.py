"""Signal sources: constant, step and sine."""

from __future__ import annotations

import math

from cosim.block import Block
from cosim.blocks.registry import register_block
from cosim.kernel import kernel
from cosim.ports import Parameter, Signal


@register_block
class Constant(Block):
    """y = value (a scalar or a vector)."""

    parameters = (Parameter("value", 0.0, description="the output value (scalar or vector)",
                            size="any"),)
    outputs = (Signal("y", size="value"),)

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        y[:] = p

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        pass


@register_block
class Step(Block):
    """y = initial for t < time, final from t >= time."""

    parameters = (
        Parameter("initial", 0.0, description="value before the step"),
        Parameter("final", 1.0, description="value from the step on"),
        Parameter("time", 0.0, "s", "when the step happens"),
    )
    outputs = (Signal("y"),)

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        y[0] = p[1] if t >= p[2] else p[0]

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        pass


@register_block
class Sine(Block):
    """y = offset + amplitude sin(2 pi frequency t + phase)."""

    parameters = (
        Parameter("amplitude", 1.0),
        Parameter("frequency", 1.0, "Hz"),
        Parameter("phase", 0.0, "rad"),
        Parameter("offset", 0.0),
    )
    outputs = (Signal("y"),)

    @staticmethod
    @kernel
    def output(t, u, x, p, y):
        y[0] = p[3] + p[0] * math.sin(2.0 * math.pi * p[1] * t + p[2])

    @staticmethod
    @kernel
    def update(t, h, u, x, p):
        pass
