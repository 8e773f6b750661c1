"""Observers: they see the signal vector after every base step and never change it.

The :class:`Recorder` copies chosen elements of ``s`` into a preallocated
array; the :class:`PowerMeter` accumulates the sampled energy of every power
port. Both do only array work per step: no allocation, no dicts, no pandas.
"""

from __future__ import annotations

import numpy as np


class Recorder:
    """Keeps the chosen signals at every ``every``-th base step.

    Parameters
    ----------
    index : ndarray of int
        Elements of ``s`` to keep.
    n_steps : int
        Base steps in the run (samples are taken at steps 0..n_steps).
    every : int
        Decimation: keep steps 0, every, 2 every, ...
    """

    def __init__(self, index: np.ndarray, n_steps: int, every: int = 1):
        self.index = np.asarray(index, dtype=np.intp)
        self.every = every
        self.steps = np.arange(0, n_steps + 1, every)
        self.data = np.empty((self.steps.size, self.index.size))
        self.rows = 0
        self._all = bool(self.index.size) and np.array_equal(
            self.index, np.arange(self.index.size))

    def sample(self, n: int, s: np.ndarray) -> None:
        if n % self.every:
            return
        if self._all and self.index.size == s.size:
            self.data[self.rows] = s
        else:
            s.take(self.index, out=self.data[self.rows])
        self.rows += 1

    def first_non_finite(self, begin: int) -> tuple[int, int] | None:
        """(row, column) of the first NaN/Inf at or after row ``begin``, or None."""
        block = self.data[begin:self.rows]
        bad = ~np.isfinite(block)
        if not bad.any():
            return None
        row, col = np.argwhere(bad)[0]
        return begin + int(row), int(col)

    def truncate(self, rows: int) -> None:
        self.rows = min(self.rows, rows)


class PowerMeter:
    """Sampled energy through every power port.

    The energy of a port over a base step of h seconds is the power at the
    start of the step times h, P(t_n) h, with P = sign * effort . flow as the
    block sees its port values (held inputs included). The same quadrature
    serves every port.

    Per step the meter only copies the port signals into a chunk buffer; the
    products are summed a chunk at a time, vectorised.

    Parameters
    ----------
    ports : list of MeteredPort
    h : float
        Base step [s].
    n_steps : int
        Base steps in the run.
    chunk : int
        Steps buffered between two summations.
    """

    def __init__(self, ports, h: float, n_steps: int, chunk: int = 1024):
        self.h = h
        self.n_steps = n_steps
        self.names = [p.name for p in ports]
        effort = [p.effort for p in ports]
        flow = [p.flow for p in ports]
        self.index = np.concatenate(effort + flow).astype(np.intp) if ports \
            else np.zeros(0, np.intp)
        self.n_elements = sum(e.size for e in effort)
        # Summing matrix: row k adds the signed element products of port k, times h.
        self._sum = np.zeros((len(ports), self.n_elements))
        col = 0
        for k, p in enumerate(ports):
            self._sum[k, col:col + p.effort.size] = p.sign * h
            col += p.effort.size
        self.energy = np.zeros(len(ports))  # [J]
        self._buffer = np.empty((chunk, self.index.size))
        self._rows = 0

    @property
    def active(self) -> bool:
        return self.index.size > 0

    def sample(self, n: int, s: np.ndarray) -> None:
        if n >= self.n_steps:
            return
        s.take(self.index, out=self._buffer[self._rows])
        self._rows += 1
        if self._rows == self._buffer.shape[0]:
            self.flush()

    def flush(self) -> None:
        """Add the buffered steps to :attr:`energy`."""
        rows = self._buffer[:self._rows]
        m = self.n_elements
        products = rows[:, :m] * rows[:, m:]
        self.energy += self._sum @ products.sum(axis=0)
        self._rows = 0
