"""A block that kills its own process with SIGSEGV at a given time: a worker's death."""

from __future__ import annotations

import os
import signal

from cosim.block import Block
from cosim.ports import Parameter, Signal


class SegfaultAt(Block):
    """Outputs 0 until ``at`` [s], then kills the process it runs in (SIGSEGV)."""

    type_name = "SegfaultAt"
    parameters = (Parameter("at", 1e9, "s", "when to crash"),)
    outputs = (Signal("y", 1, ""),)

    @staticmethod
    def output(t, u, x, p, y):
        if t >= p[0]:
            os.kill(os.getpid(), signal.SIGSEGV)
        y[0] = 0.0

    @staticmethod
    def update(t, h, u, x, p):
        pass
