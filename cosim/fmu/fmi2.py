"""FMI 2.0 instances driven through raw ctypes calls on preallocated arrays.

fmpy loads the library and declares every function's argument types; the
loop then calls the raw functions with value-reference arrays and pointers
into plan-owned numpy arrays resolved once, so no Python list or ctypes array
is built per step.
"""

from __future__ import annotations

import ctypes
from ctypes import byref, c_double
from pathlib import Path

import numpy as np
from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2EventInfo,
    fmi2False,
    fmi2True,
)

from cosim.fmu.log import FmiCallError, FmuLog
from cosim.fmu.me_integrator import (SOLVERS, MeWork, me_event_iteration, me_failure,
                                     me_functions, me_integrate)

try:  # formats the printf-style arguments of FMI 2 log messages natively
    from fmpy.logging import addLoggerProxy
except Exception:  # pragma: no cover - the proxy library is missing on some platforms
    addLoggerProxy = None


def vr_array(vrs) -> ctypes.Array:
    """A C array of value references."""
    return (ctypes.c_uint * len(vrs))(*vrs)


def pointer(array: np.ndarray, ctype=c_double):
    """A ctypes pointer to the first element of a contiguous numpy array (or view)."""
    assert array.flags["C_CONTIGUOUS"]
    return array.ctypes.data_as(ctypes.POINTER(ctype))


class Fmi2Instance:
    """One instance of an FMI 2.0 FMU (co-simulation or model exchange).

    Parameters
    ----------
    iface : FmuInterface
    unzip_dir : str
        Where the FMU was extracted.
    instance_name : str
    interface : {"CoSimulation", "ModelExchange"}
    """

    int_ctype = ctypes.c_int
    bool_ctype = ctypes.c_int
    int_dtype = np.int32
    bool_dtype = np.int32

    def __init__(self, iface, unzip_dir: str, instance_name: str, interface: str):
        self.interface = interface
        self.log = FmuLog(instance_name)
        cls = FMU2Slave if interface == "CoSimulation" else FMU2Model
        self.fmu = cls(guid=iface.guid, unzipDirectory=unzip_dir,
                       modelIdentifier=iface.model_identifiers[interface],
                       instanceName=instance_name)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        if addLoggerProxy is not None:
            addLoggerProxy(byref(self._callbacks))
        dll = self.fmu.dll
        self._instantiate(dll, instance_name, unzip_dir)
        c = self.component
        self._c = c
        self._set_real, self._get_real = dll.fmi2SetReal, dll.fmi2GetReal
        self._set_int, self._get_int = dll.fmi2SetInteger, dll.fmi2GetInteger
        self._set_bool, self._get_bool = dll.fmi2SetBoolean, dll.fmi2GetBoolean
        self._initialized = False

    def _instantiate(self, dll, instance_name: str, unzip_dir: str) -> None:
        kind = 1 if self.interface == "CoSimulation" else 0  # fmi2CoSimulation / fmi2ModelExchange
        resources = Path(unzip_dir, "resources").as_uri()
        self.component = dll.fmi2Instantiate(instance_name.encode(), kind,
                                             self.fmu.guid.encode(), resources.encode(),
                                             byref(self._callbacks), fmi2False, fmi2False)
        if not self.component:
            raise FmiCallError("fmi2Instantiate", 3, self.log)

    def _on_log(self, env, instance, status, category, message):
        self.log.add(status, category, message)

    def check(self, status: int, function: str) -> None:
        """Raise FmiCallError if ``status`` is Discard, Error or Fatal."""
        if status > 1:
            raise FmiCallError(function, status, self.log)

    # ----------------------------------------------------------------- values
    def setter(self, kind: str):
        """The set function for ``"Real"``, ``"Integer"`` or ``"Boolean"`` values."""
        return {"Real": self.set_real, "Integer": self.set_int, "Boolean": self.set_bool}[kind]

    def getter(self, kind: str):
        return {"Real": self.get_real, "Integer": self.get_int, "Boolean": self.get_bool}[kind]

    def set_real(self, vrs, n: int, ptr) -> None:
        s = self._set_real(self._c, vrs, n, ptr)
        if s > 1:
            self.check(s, "fmi2SetReal")

    def get_real(self, vrs, n: int, ptr) -> None:
        s = self._get_real(self._c, vrs, n, ptr)
        if s > 1:
            self.check(s, "fmi2GetReal")

    def set_int(self, vrs, n: int, ptr) -> None:
        self.check(self._set_int(self._c, vrs, n, ptr), "fmi2SetInteger")

    def get_int(self, vrs, n: int, ptr) -> None:
        self.check(self._get_int(self._c, vrs, n, ptr), "fmi2GetInteger")

    def set_bool(self, vrs, n: int, ptr) -> None:
        self.check(self._set_bool(self._c, vrs, n, ptr), "fmi2SetBoolean")

    def get_bool(self, vrs, n: int, ptr) -> None:
        self.check(self._get_bool(self._c, vrs, n, ptr), "fmi2GetBoolean")

    # ----------------------------------------------------------------- life cycle
    def enter_initialization(self, t0: float, t_stop: float) -> None:
        dll = self.fmu.dll
        self.check(dll.fmi2SetupExperiment(self._c, fmi2False, 0.0, t0, fmi2True, t_stop),
                   "fmi2SetupExperiment")
        self.check(dll.fmi2EnterInitializationMode(self._c), "fmi2EnterInitializationMode")

    def exit_initialization(self) -> None:
        self.check(self.fmu.dll.fmi2ExitInitializationMode(self._c), "fmi2ExitInitializationMode")
        self._initialized = True

    def free(self) -> None:
        """Terminate and free the instance, then unload the library."""
        if self._c is None:
            return
        dll = self.fmu.dll
        try:
            if self._initialized:
                dll.fmi2Terminate(self._c)
            dll.fmi2FreeInstance(self._c)
        finally:
            self._c = None
            self.fmu.freeLibrary()


class Fmi2CoSimulation(Fmi2Instance):
    """FMI 2.0 co-simulation: the FMU integrates itself in ``fmi2DoStep``."""

    def __init__(self, iface, unzip_dir, instance_name):
        super().__init__(iface, unzip_dir, instance_name, "CoSimulation")
        self._do_step = self.fmu.dll.fmi2DoStep

    def do_step(self, t: float, h: float) -> None:
        s = self._do_step(self._c, t, h, fmi2True)
        if s > 1:
            self.check(s, "fmi2DoStep")


class Fmi2ModelExchange(Fmi2Instance):
    """FMI 2.0 model exchange, integrated by cosim (:mod:`cosim.fmu.me_integrator`).

    Parameters
    ----------
    substeps : int
        RK4 steps per communication step (``solver: rk4``).
    solver : {"rk4", "rk45"}
        Fixed-step classical RK4, or Dormand-Prince 5(4) with error control.
    rtol, atol : float
        Tolerances of ``rk45``.

    Notes
    -----
    State events are located inside the step (Illinois on re-integrations of
    the step), time events end a step at their time, step events are taken
    where the FMU asks for them; the Python and the compiled loop call the
    same compiled integrator, so they give the same bits.
    """

    def __init__(self, iface, unzip_dir, instance_name, substeps: int = 1,
                 solver: str = "rk4", rtol: float = 1e-6, atol: float = 1e-8):
        super().__init__(iface, unzip_dir, instance_name, "ModelExchange")
        dll = self.fmu.dll
        self.nx = iface.n_states
        self.nz = iface.n_event_indicators
        self.substeps = substeps
        self.solver = solver
        self._set_time = dll.fmi2SetTime
        self._set_states = dll.fmi2SetContinuousStates
        self._event_info = fmi2EventInfo()
        self.work = MeWork(self.nx, self.nz, self._event_info, substeps, SOLVERS[solver],
                           rtol, atol)
        self.functions = me_functions(dll)
        self._work_args = self.work.arguments()
        self._c_int = ctypes.cast(self._c, ctypes.c_void_p).value

    def exit_initialization(self) -> None:
        super().exit_initialization()
        self._event_iteration()
        self.check(self.fmu.dll.fmi2EnterContinuousTimeMode(self._c),
                   "fmi2EnterContinuousTimeMode")
        if self.nz:
            self.check(self.fmu.dll.fmi2GetEventIndicators(
                self._c, pointer(self.work.z_old), self.nz), "fmi2GetEventIndicators")

    def _event_iteration(self) -> None:
        code, status = me_event_iteration(self.functions, self._c_int, self.work.info)
        if code >= 0:
            raise FmiCallError(me_failure(code), status, self.log)

    def read_states(self, x: np.ndarray) -> None:
        """Copy the FMU's continuous states into ``x``."""
        self.check(self.fmu.dll.fmi2GetContinuousStates(self._c, pointer(x), self.nx),
                   "fmi2GetContinuousStates")

    def prepare_output(self, t: float, x_ptr) -> None:
        """Make the FMU's outputs reflect time ``t`` and states ``x``."""
        self.check(self._set_time(self._c, t), "fmi2SetTime")
        if self.nx:
            self.check(self._set_states(self._c, x_ptr, self.nx), "fmi2SetContinuousStates")

    def integrate(self, t: float, h: float, x: np.ndarray, x_ptr=None) -> None:
        """Advance the states ``x`` (in place) from ``t`` to ``t + h`` [s], events included."""
        code, status = me_integrate(self.functions, self._c_int, t, h, x, *self._work_args)
        if code >= 0:
            raise FmiCallError(me_failure(code), status, self.log)

    def solver_stats(self) -> dict:
        """Accepted steps, events and rejected steps so far."""
        steps, events, rejected = (int(v) for v in self.work.stats)
        return {"solver": self.solver, "steps": steps, "events": events, "rejected": rejected}
