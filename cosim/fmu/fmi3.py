"""FMI 3.0 co-simulation instances.

What every instance shares is in :mod:`cosim.fmu.instance`; here is what FMI 3
does its own way: ``fmi3InstantiateCoSimulation``, the arguments of
``fmi3EnterInitializationMode``, the value count the value functions take,
and the results ``fmi3DoStep`` writes through pointers.
"""

from __future__ import annotations

import ctypes
import os
from ctypes import CFUNCTYPE, c_bool, c_double, c_int, c_size_t

import numpy as np

from cosim.fmu.instance import CoSimulationInstance, pointer


class Fmi3CoSimulation(CoSimulationInstance):
    """One instance of an FMI 3.0 co-simulation FMU.

    Parameters
    ----------
    iface : FmuInterface
    unzip_dir : str
        Where the FMU was extracted.
    instance_name : str

    Attributes
    ----------
    step_flags : ndarray of bool, shape (3,)
        What the last ``fmi3DoStep`` wrote to eventHandlingNeeded, terminateSimulation
        and earlyReturn.
    last_successful_time : ndarray, shape (1,)
        Its lastSuccessfulTime [s].
    """

    PREFIX = "fmi3"
    TYPE_NAMES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    EXCHANGED_TYPES = tuple(TYPE_NAMES.values())
    PASSES_VALUE_COUNT = True
    #: fmi3{Get,Set}{Float64,Int32,Boolean}(instance, vr*, nvr, values*, nValues)
    VALUES_PROTOTYPE = CFUNCTYPE(c_int, c_size_t, c_size_t, c_size_t, c_size_t, c_size_t)
    int_ctype = ctypes.c_int32
    bool_ctype = ctypes.c_bool
    int_dtype = np.int32
    bool_dtype = np.bool_
    DO_STEP = "fmi3DoStep"
    #: fmi3DoStep(instance, t, h, noSetFMUStatePriorToCurrentPoint, *eventHandlingNeeded,
    #:            *terminateSimulation, *earlyReturn, *lastSuccessfulTime)
    DO_STEP_PROTOTYPE = CFUNCTYPE(c_int, c_size_t, c_double, c_double, c_bool, c_size_t,
                                  c_size_t, c_size_t, c_size_t)
    NO_SET_PRIOR_STATE = True
    TERMINATED = "fmi3DoStep (terminateSimulation)"

    def __init__(self, iface, unzip_dir: str, instance_name: str):
        # fmpy is imported when an FMU is first instantiated: it takes about 0.5 s.
        from fmpy.fmi3 import (FMU3Slave, fmi3InstanceEnvironment,
                               fmi3IntermediateUpdateCallback, fmi3LogMessageCallback)
        super().__init__(instance_name, FMU3Slave(
            guid=iface.guid, unzipDirectory=unzip_dir,
            modelIdentifier=iface.model_identifiers["CoSimulation"],
            instanceName=instance_name))
        self._log_callback = fmi3LogMessageCallback(self._on_log)
        self._no_update = fmi3IntermediateUpdateCallback()
        resources = os.path.join(unzip_dir, "resources") + os.path.sep
        handle = self.fmu.dll.fmi3InstantiateCoSimulation(
            instance_name.encode(), iface.guid.encode(), resources.encode(),
            c_bool(False), c_bool(False), c_bool(False), c_bool(False),
            (ctypes.c_uint * 0)(), 0, fmi3InstanceEnvironment(), self._log_callback,
            self._no_update)
        self._attach(handle, "fmi3InstantiateCoSimulation")
        self.step_flags = np.zeros(3, dtype=np.bool_)
        self.last_successful_time = np.zeros(1)
        self.terminate_flag = self.step_flags[1:2]
        self.step_out_pointers = tuple(pointer(self.step_flags[k:k + 1], c_bool)
                                       for k in range(3)) + (
            pointer(self.last_successful_time),)
        self.step_out_addresses = tuple(self.step_flags.ctypes.data + k for k in range(3)) + (
            self.last_successful_time.ctypes.data,)

    def _on_log(self, env, status, category, message):
        self.log.add(status, category, message)

    def enter_initialization(self, t0: float, t_stop: float) -> None:
        """``fmi3EnterInitializationMode`` (no tolerance) from ``t0`` to ``t_stop`` [s]."""
        self.call("fmi3EnterInitializationMode", c_bool(False), 0.0, t0, c_bool(True), t_stop)
