"""FMI 3.0 co-simulation instances, called like the FMI 2 ones (raw, preallocated)."""

from __future__ import annotations

import ctypes
import os
from ctypes import byref

import numpy as np
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3InstanceEnvironment,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)

from cosim.fmu.log import FmiCallError, FmuLog

#: FMI 3 types cosim can exchange, with the name of their get/set function.
SUPPORTED_TYPES = {"Float64": "Float64", "Int32": "Int32", "Boolean": "Boolean"}


class Fmi3CoSimulation:
    """One instance of an FMI 3.0 co-simulation FMU."""

    int_ctype = ctypes.c_int32
    bool_ctype = ctypes.c_bool
    int_dtype = np.int32
    bool_dtype = np.bool_

    def __init__(self, iface, unzip_dir: str, instance_name: str):
        self.log = FmuLog(instance_name)
        self.fmu = FMU3Slave(guid=iface.guid, unzipDirectory=unzip_dir,
                             modelIdentifier=iface.model_identifiers["CoSimulation"],
                             instanceName=instance_name)
        dll = self.fmu.dll
        self._log_cb = fmi3LogMessageCallback(self._on_log)
        self._no_update = fmi3IntermediateUpdateCallback()
        resources = os.path.join(unzip_dir, "resources") + os.path.sep
        self._c = dll.fmi3InstantiateCoSimulation(
            instance_name.encode(), iface.guid.encode(), resources.encode(),
            fmi3Boolean(False), fmi3Boolean(False), fmi3Boolean(False), fmi3Boolean(False),
            (ctypes.c_uint * 0)(), 0, fmi3InstanceEnvironment(), self._log_cb,
            self._no_update)
        if not self._c:
            raise FmiCallError("fmi3InstantiateCoSimulation", 3, self.log)
        self._set_real, self._get_real = dll.fmi3SetFloat64, dll.fmi3GetFloat64
        self._set_int, self._get_int = dll.fmi3SetInt32, dll.fmi3GetInt32
        self._set_bool, self._get_bool = dll.fmi3SetBoolean, dll.fmi3GetBoolean
        self._do_step = dll.fmi3DoStep
        self._event = fmi3Boolean()
        self._terminate = fmi3Boolean()
        self._early = fmi3Boolean()
        self._last_time = fmi3Float64()
        self._refs = (byref(self._event), byref(self._terminate), byref(self._early),
                      byref(self._last_time))
        self._initialized = False

    def _on_log(self, env, status, category, message):
        self.log.add(status, category, message)

    def check(self, status: int, function: str) -> None:
        if status > 1:
            raise FmiCallError(function, status, self.log)

    def setter(self, kind: str):
        """The set function for ``"Real"``, ``"Integer"`` or ``"Boolean"`` values."""
        return {"Real": self.set_real, "Integer": self.set_int, "Boolean": self.set_bool}[kind]

    def getter(self, kind: str):
        return {"Real": self.get_real, "Integer": self.get_int, "Boolean": self.get_bool}[kind]

    def set_real(self, vrs, n, ptr):
        s = self._set_real(self._c, vrs, n, ptr, n)
        if s > 1:
            self.check(s, "fmi3SetFloat64")

    def get_real(self, vrs, n, ptr):
        s = self._get_real(self._c, vrs, n, ptr, n)
        if s > 1:
            self.check(s, "fmi3GetFloat64")

    def set_int(self, vrs, n, ptr):
        self.check(self._set_int(self._c, vrs, n, ptr, n), "fmi3SetInt32")

    def get_int(self, vrs, n, ptr):
        self.check(self._get_int(self._c, vrs, n, ptr, n), "fmi3GetInt32")

    def set_bool(self, vrs, n, ptr):
        self.check(self._set_bool(self._c, vrs, n, ptr, n), "fmi3SetBoolean")

    def get_bool(self, vrs, n, ptr):
        self.check(self._get_bool(self._c, vrs, n, ptr, n), "fmi3GetBoolean")

    def enter_initialization(self, t0: float, t_stop: float) -> None:
        self.check(self.fmu.dll.fmi3EnterInitializationMode(
            self._c, fmi3Boolean(False), 0.0, t0, fmi3Boolean(True), t_stop),
            "fmi3EnterInitializationMode")

    def exit_initialization(self) -> None:
        self.check(self.fmu.dll.fmi3ExitInitializationMode(self._c), "fmi3ExitInitializationMode")
        self._initialized = True

    def do_step(self, t: float, h: float) -> None:
        s = self._do_step(self._c, t, h, True, *self._refs)
        if s > 1:
            self.check(s, "fmi3DoStep")
        if self._terminate.value:
            raise FmiCallError("fmi3DoStep (terminateSimulation)", 3, self.log)

    def free(self) -> None:
        if self._c is None:
            return
        dll = self.fmu.dll
        try:
            if self._initialized:
                dll.fmi3Terminate(self._c)
            dll.fmi3FreeInstance(self._c)
        finally:
            self._c = None
            self.fmu.freeLibrary()
