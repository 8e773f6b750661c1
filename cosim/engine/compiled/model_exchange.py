"""A model-exchange FMU integrated inside the compiled loop.

:func:`me_prepare` and :func:`me_integrate` do what
:class:`cosim.fmu.fmi2.Fmi2ModelExchange` does in ``prepare_output`` and
``integrate`` - classical RK4 over ``substeps`` per communication step, then
the completed-step, time-event and state-event checks and the event
iteration - with the same floating-point operations in the same order, so
both loops give the same bits. They share the Python instance's work arrays
and its ``fmi2EventInfo``, so the two sides see one state.

The FMI functions arrive as ctypes function objects in a tuple ``f`` (see
``FUNCTIONS``); each returns ``(code, status)``: ``(-1, 0)`` when every call
succeeded, else the index in :data:`cosim.engine.compiled.fmi_calls.FUNCTIONS`
of the function that failed and its status.
"""

from __future__ import annotations

import ctypes
import math
from ctypes import CFUNCTYPE, c_double, c_int, c_size_t

import numpy as np
from numba import njit

#: fmi2SetTime(c, t)
SET_TIME = CFUNCTYPE(c_int, c_size_t, c_double)
#: fmi2{Set,Get}ContinuousStates, fmi2GetDerivatives, fmi2GetEventIndicators(c, values*, n)
ARRAY = CFUNCTYPE(c_int, c_size_t, c_size_t, c_size_t)
#: fmi2CompletedIntegratorStep(c, noSetFMUStatePriorToCurrentPoint, *enterEventMode, *terminate)
COMPLETED = CFUNCTYPE(c_int, c_size_t, c_int, c_size_t, c_size_t)
#: fmi2EnterEventMode(c), fmi2EnterContinuousTimeMode(c)
MODE = CFUNCTYPE(c_int, c_size_t)
#: fmi2NewDiscreteStates(c, fmi2EventInfo*)
NEW_STATES = CFUNCTYPE(c_int, c_size_t, c_size_t)

#: (name, prototype) of the entries of the tuple ``f``, in order.
FUNCTIONS = (("fmi2SetTime", SET_TIME), ("fmi2SetContinuousStates", ARRAY),
             ("fmi2GetDerivatives", ARRAY), ("fmi2GetEventIndicators", ARRAY),
             ("fmi2GetContinuousStates", ARRAY), ("fmi2CompletedIntegratorStep", COMPLETED),
             ("fmi2EnterEventMode", MODE), ("fmi2EnterContinuousTimeMode", MODE),
             ("fmi2NewDiscreteStates", NEW_STATES))


def me_arguments(inst) -> dict:
    """The function tuple and shared arrays of one ``Fmi2ModelExchange`` instance."""
    dll = inst.fmu.dll
    f = tuple(proto(ctypes.cast(getattr(dll, name), ctypes.c_void_p).value)
              for name, proto in FUNCTIONS)
    info = inst._event_info
    base = ctypes.addressof(info)
    ints = np.ctypeslib.as_array((ctypes.c_int * 5).from_address(base))
    when = np.ctypeslib.as_array(
        (ctypes.c_double * 1).from_address(base + type(info).nextEventTime.offset))
    flags = np.zeros(2, dtype=np.int32)  # enterEventMode, terminateSimulation
    return {"f": f, "k": inst._k, "xs": inst._xs, "z": inst._z, "z_old": inst._z_old,
            "info": ints, "next_event": when, "flags": flags, "substeps": inst.substeps}


@njit(cache=True)
def _derivatives(f, c, t, x, k):
    st = f[0](c, t)
    if st > 1:
        return 0, st
    st = f[1](c, x.ctypes.data, x.size)
    if st > 1:
        return 1, st
    st = f[2](c, k.ctypes.data, k.size)
    if st > 1:
        return 2, st
    return -1, 0


@njit(cache=True)
def me_prepare(f, c, t, x):
    """fmi2SetTime, then fmi2SetContinuousStates if the FMU has states."""
    st = f[0](c, t)
    if st > 1:
        return 0, st
    if x.size:
        st = f[1](c, x.ctypes.data, x.size)
        if st > 1:
            return 1, st
    return -1, 0


@njit(cache=True)
def _event_iteration(f, c, info):
    info[0] = 1  # newDiscreteStatesNeeded
    addr = info.ctypes.data
    while info[0] == 1:
        st = f[8](c, addr)
        if st > 1:
            return 8, st
        if info[1] == 1:  # terminateSimulation
            return 9, 3
    return -1, 0


@njit(cache=True)
def me_integrate(f, c, t, h, x, k, xs, z, z_old, info, next_event, flags, substeps):
    """Advance the states ``x`` from ``t`` over ``h`` [s], then handle events."""
    m = substeps
    dt = h / m
    nx = x.size
    for i in range(m):
        ti = t + i * dt
        t_next = t + h if i + 1 == m else ti + dt
        if nx:
            code, st = _derivatives(f, c, ti, x, k[0])
            if code >= 0:
                return code, st
            for j in range(nx):
                xs[j] = k[0, j] * (0.5 * dt) + x[j]
            code, st = _derivatives(f, c, ti + 0.5 * dt, xs, k[1])
            if code >= 0:
                return code, st
            for j in range(nx):
                xs[j] = k[1, j] * (0.5 * dt) + x[j]
            code, st = _derivatives(f, c, ti + 0.5 * dt, xs, k[2])
            if code >= 0:
                return code, st
            for j in range(nx):
                xs[j] = k[2, j] * dt + x[j]
            code, st = _derivatives(f, c, ti + dt, xs, k[3])
            if code >= 0:
                return code, st
            for j in range(nx):
                x[j] += (dt / 6.0) * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
        code, st = me_prepare(f, c, t_next, x)
        if code >= 0:
            return code, st
        st = f[5](c, 1, flags.ctypes.data, flags.ctypes.data + 4)
        if st > 1:
            return 5, st
        event = flags[0] == 1
        if info[4] == 1 and t_next >= next_event[0]:
            event = True
        if z.size:
            st = f[3](c, z.ctypes.data, z.size)
            if st > 1:
                return 3, st
            for j in range(z.size):
                if (math.copysign(1.0, z[j]) < 0.0) != (math.copysign(1.0, z_old[j]) < 0.0):
                    event = True
            for j in range(z.size):
                z_old[j] = z[j]
        if event:
            st = f[6](c)
            if st > 1:
                return 6, st
            code, st = _event_iteration(f, c, info)
            if code >= 0:
                return code, st
            st = f[7](c)
            if st > 1:
                return 7, st
            if info[3] == 1 and nx:  # valuesOfContinuousStatesChanged
                st = f[4](c, x.ctypes.data, nx)
                if st > 1:
                    return 4, st
    return -1, 0
