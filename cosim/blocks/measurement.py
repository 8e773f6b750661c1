"""What a real sensor does to a signal: bias, Gaussian noise, saturation, quantization.

y = quantize(saturate(u + bias + noise)). The noise is reproducible by seed
and independent of everything else in the run: sample k of channel c is a
pure function of (seed, k, c) (a counter-based generator: splitmix64 and the
Box-Muller transform), so the same seed gives bit-identical noise whatever the
diagram around it.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.block import Block, BlockConfigError
from cosim.blocks.registry import register_block
from cosim.ports import Parameter, Signal

_MASK = (1 << 64) - 1


def splitmix64(z: int) -> int:
    """One step of the splitmix64 mixer: a well-distributed 64-bit hash of ``z``."""
    z = (z + 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def gaussian(seed: int, counter: int, channel: int) -> float:
    """A standard normal sample, a pure function of (seed, counter, channel)."""
    key = splitmix64(seed & _MASK) ^ (counter * 0x632BE59BD9B4E019 + channel * 0x9E3779B97F4A7C15)
    u1 = ((splitmix64(key & _MASK) >> 11) + 1) * 2.0 ** -53      # (0, 1]
    u2 = (splitmix64((key + 1) & _MASK) >> 11) * 2.0 ** -53      # [0, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@register_block
class Measurement(Block):
    """A sensor's corruption of ``channels`` signals (any unit)."""

    discrete_time = True
    parameters = (
        Parameter("channels", 1, kind="int", tunable=False),
        Parameter("bias", 0.0, description="added offset (scalar or one per channel)",
                  size="any"),
        Parameter("noise_std", 0.0, description="standard deviation of Gaussian noise"),
        Parameter("seed", 0, kind="int", tunable=False, description="noise seed"),
        Parameter("limit", 0.0, description="saturation: |y| <= limit (0: none)"),
        Parameter("quantum", 0.0, description="quantization step (0: none)"),
    )
    inputs = (Signal("u", size="channels", default=None),)
    outputs = (Signal("y", size="channels", feedthrough=True),)

    def configure(self) -> None:
        p = self.params
        n = p["channels"]
        if n < 1:
            raise BlockConfigError("channels must be at least 1", "channels")
        bias = np.atleast_1d(np.asarray(p["bias"], dtype=float))
        if bias.size not in (1, n):
            raise BlockConfigError(f"bias has {bias.size} values for {n} channels", "bias")
        for name in ("noise_std", "quantum"):
            if p[name] < 0:
                raise BlockConfigError(f"{name} must be >= 0", name)
        if p["limit"] < 0:
            raise BlockConfigError("limit must be >= 0 (0: no saturation)", "limit")
        self.bias = np.broadcast_to(bias, (n,)).copy()

    def num_states(self) -> int:
        return 1  # sample counter

    def parameter_vector(self) -> np.ndarray:
        p = self.params
        return np.concatenate([self.bias, [p["noise_std"], float(p["seed"]), p["limit"],
                                           p["quantum"]]])

    def parameter_slice(self, name: str) -> slice:
        n = self.params["channels"]
        tail = {"noise_std": n, "limit": n + 2, "quantum": n + 3}
        if name == "bias":
            return slice(0, n)
        return slice(tail[name], tail[name] + 1)

    def set_parameter(self, name, value, p) -> None:
        if name == "bias":
            value = np.broadcast_to(np.asarray(value, dtype=float),
                                    (self.params["channels"],)).copy()
            self.params["bias"] = value
            p[self.parameter_slice("bias")] = value
            return
        super().set_parameter(name, value, p)

    @staticmethod
    def output(t, u, x, p, y):
        n = u.shape[0]
        std, seed, limit, quantum = p[n], int(p[n + 1]), p[n + 2], p[n + 3]
        k = int(x[0])
        for c in range(n):
            v = u[c] + p[c]
            if std > 0.0:
                v += std * gaussian(seed, k, c)
            if limit > 0.0:
                v = min(max(v, -limit), limit)
            if quantum > 0.0:
                v = quantum * math.floor(v / quantum + 0.5)
            y[c] = v

    @staticmethod
    def update(t, h, u, x, p):
        x[0] += 1.0
