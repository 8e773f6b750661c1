"""Observers: they see the signal vector during every base step and never change it.

A sample n holds the outputs at t_n and the inputs each block *applied* over
[t_n, t_n+1] (under Gauss-Seidel a block re-gathers its inputs just before its
update, so these can differ from the sources' values at t_n). Observers
therefore take outputs after the output pass and inputs after the update pass.

The :class:`Recorder` copies chosen elements of ``s`` into a preallocated
array; the :class:`PowerMeter` accumulates the sampled energy of every power
port. Both do only array work per step: no allocation, no dicts, no pandas.
"""

from __future__ import annotations

import numpy as np


class SplitTake:
    """Copies chosen elements of ``s`` in two phases: outputs, then inputs.

    Parameters
    ----------
    index : ndarray of int
        Elements of ``s`` in the order they are stored.
    n_outputs : int
        Elements of ``s`` below this index are outputs, the rest inputs.
    """

    def __init__(self, index: np.ndarray, n_outputs: int):
        index = np.asarray(index, dtype=np.intp)
        self.out_cols = np.flatnonzero(index < n_outputs)
        self.in_cols = np.flatnonzero(index >= n_outputs)
        self.out_index = index[self.out_cols]
        self.in_index = index[self.in_cols]
        # Contiguous column ranges take the fast path of a slice copy.
        self._out_slice = _as_slice(self.out_cols)
        self._in_slice = _as_slice(self.in_cols)

    def outputs(self, s: np.ndarray, row: np.ndarray) -> None:
        if self._out_slice is not None:
            s.take(self.out_index, out=row[self._out_slice])
        else:
            row[self.out_cols] = s[self.out_index]

    def inputs(self, s: np.ndarray, row: np.ndarray) -> None:
        if self._in_slice is not None:
            s.take(self.in_index, out=row[self._in_slice])
        else:
            row[self.in_cols] = s[self.in_index]


def _as_slice(cols: np.ndarray) -> slice | None:
    if cols.size == 0:
        return slice(0, 0)
    if np.array_equal(cols, np.arange(cols[0], cols[0] + cols.size)):
        return slice(int(cols[0]), int(cols[0]) + cols.size)
    return None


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

    def __init__(self, index: np.ndarray, n_outputs: int, n_steps: int, every: int = 1):
        self.index = np.asarray(index, dtype=np.intp)
        self.every = every
        self.steps = np.arange(0, n_steps + 1, every)
        self.data = np.empty((self.steps.size, self.index.size))
        self.rows = 0  # complete rows
        self._take = SplitTake(self.index, n_outputs)

    def sample_outputs(self, n: int, s: np.ndarray) -> None:
        if n % self.every == 0:
            self._take.outputs(s, self.data[self.rows])

    def sample_inputs(self, n: int, s: np.ndarray) -> None:
        if n % self.every == 0:
            self._take.inputs(s, self.data[self.rows])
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
    """Sampled energy through every power port, by one rule for all ports.

    Over a base step [t_n, t_n+1] a block holds its *input* (zero-order hold)
    and its *output* moves, so the energy that entered is taken as

        E += sign * input(t_n) . (output(t_n) + output(t_n+1)) / 2 * h

    (the held input against the trapezoid of the output), with ``sign`` making
    it positive into the block. For an admittance port the input is the effort,
    for an impedance port the flow. On a bond the two sides therefore differ by
    h/2 (e_n f_n+1 - f_n e_n+1) per step: the energy that sampling the coupling
    creates or destroys, which the audit reports as the bond residual.

    Per step the meter only copies the port signals into a chunk buffer; the
    products are summed a chunk at a time, vectorised.

    Parameters
    ----------
    ports : list of MeteredPort
    h : float
        Base step [s].
    chunk : int
        Samples buffered between two summations.
    """

    def __init__(self, ports, n_outputs: int, h: float, chunk: int = 1024):
        self.h = h
        self.names = [p.name for p in ports]
        held = [p.effort if p.sign > 0 else p.flow for p in ports]
        moving = [p.flow if p.sign > 0 else p.effort for p in ports]
        self.index = np.concatenate(held + moving).astype(np.intp) if ports \
            else np.zeros(0, np.intp)
        self.n_elements = sum(e.size for e in held)
        # Summing matrix: row k adds the signed element products of port k, times h / 2.
        self._sum = np.zeros((len(ports), self.n_elements))
        col = 0
        for k, p in enumerate(ports):
            self._sum[k, col:col + p.effort.size] = p.sign * h * 0.5
            col += p.effort.size
        self.energy = np.zeros(len(ports))  # [J]
        self._buffer = np.empty((chunk, self.index.size))
        self._rows = 0
        self._frozen = False
        self._take = SplitTake(self.index, n_outputs)

    @property
    def active(self) -> bool:
        return self.index.size > 0

    def sample_outputs(self, n: int, s: np.ndarray) -> None:
        self._take.outputs(s, self._buffer[self._rows])

    def sample_inputs(self, n: int, s: np.ndarray) -> None:
        if self._frozen:
            return
        self._take.inputs(s, self._buffer[self._rows])
        self._rows += 1
        if self._rows == self._buffer.shape[0]:
            self.flush()

    def flush(self) -> None:
        """Add the buffered steps to :attr:`energy`; the last sample starts the next chunk."""
        r = self._rows
        if r < 2:
            return
        m = self.n_elements
        buf = self._buffer
        finite = np.isfinite(buf[:r]).all(axis=1)
        if not finite.all():  # integrate up to the fault, then stop metering
            r = int(np.argmin(finite))
            self._frozen = True
            if r < 2:
                self._rows = 0
                return
        products = buf[:r - 1, :m] * (buf[:r - 1, m:] + buf[1:r, m:])
        self.energy += self._sum @ products.sum(axis=0)
        buf[0] = buf[r - 1]
        self._rows = 1
