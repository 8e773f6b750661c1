"""A two-FMU chain run by cosim and by two C++ co-simulation engines (the runners).

The peers are ``libcosimpy`` (Open Simulation Platform's libcosim, pip package
``libcosimpy``) and ``ecospy`` (the Python binding of the Vico/ecos engine,
pip package ``ecospy``, which needs Debian's ``libtbb12``). Every runner does
the same work: two instances ``A`` and ``B`` of one FMI 2.0 co-simulation FMU
(by default our mass-spring-damper ``fmus/msd``, 10 RK4 substeps per step),
one connection ``A.x -> B.F``, a fixed step ``h`` for ``n_steps`` steps, and
optionally the outputs ``A.x, A.v, B.x, B.v`` recorded at every communication
point ``t_0 .. t_N``.

The connection feeds a position [m] into a force input [N]: msd has no force
output, so the chain reads it as a coupling of gain 1 N/m (cosim's diagram says
``check_units: false``). Both peers step every instance with the inputs of the
previous communication point (Jacobi); cosim matches them with
``algorithm: jacobi``.

Each ``run_*`` function returns a :class:`PeerRun`; its first two fields are
the stepping wall time [s] and the recorded trajectories, so
``seconds, outputs, *_ = run_libcosimpy(...)`` works. The peers are imported
lazily: a missing one raises ImportError naming what to install.

The benchmark that uses them is ``fmu_chain.py`` beside this file.

Threads: libcosim always starts one worker thread for its fixed-step
algorithm; ecos steps the instances in a TBB parallel loop whose pool has as
many threads as the process may use cores. On two cores both hand every step
to a second thread, which costs more than the two FMU steps themselves and
varies from run to run (libcosim 5.5 to 50 us/step here); ``--cpu 0`` (or
``taskset -c 0``) puts every thread on one core, like cosim's single-threaded
loop, and gives stable figures.
"""

from __future__ import annotations

import ctypes
import os
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MSD = ROOT / "fmus" / "msd"
#: Start values of the default chain: A swings from 0.1 m at 10 rad/s and drives B
#: (7.07 rad/s, at rest at first) through B's force input.
PARAMS_A = {"m": 1.0, "k": 100.0, "c": 0.5, "x0": 0.1, "v0": 0.0}
PARAMS_B = {"m": 1.0, "k": 50.0, "c": 0.2, "x0": 0.0, "v0": 0.0}
CONNECTION = ("A.x", "B.F")
OUTPUTS = ("A.x", "A.v", "B.x", "B.v")


class PeerRun(NamedTuple):
    """What one run measured.

    Attributes
    ----------
    step_seconds : float
        Wall time of the stepping alone [s] (for libcosim it includes the
        engine's lazy FMU initialization on the first step, well under 1 ms).
    outputs : dict of str to numpy.ndarray
        ``"time"`` [s] and each recorded output (``"A.x"`` [m], ...), float64
        arrays of ``n_steps + 1`` samples at ``t_0 .. t_N``; only ``"time"``
        is missing too when nothing was recorded (``{}``).
    setup_seconds : float
        Wall time of loading, instantiating, connecting and (ecos)
        initializing the FMUs [s].
    collect_seconds : float
        Wall time of copying the recording out of the engine [s].
    info : dict
        ``peer``, ``version``, ``recording`` mode and ``threads`` (OS threads
        of the process after stepping, Linux only).
    """

    step_seconds: float
    outputs: dict
    setup_seconds: float
    collect_seconds: float
    info: dict


def _split(ref: str) -> tuple[str, str]:
    instance, _, variable = ref.partition(".")
    if instance not in ("A", "B") or not variable:
        raise ValueError(f"{ref!r}: expected 'A.<variable>' or 'B.<variable>'")
    return instance, variable


def _threads() -> int | None:
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return None


def _variable_types(fmu: str) -> dict[str, str]:
    """``name -> "Real" | "Integer" | "Boolean" | "String"`` from the model description."""
    from fmpy import read_model_description
    return {v.name: v.type for v in read_model_description(fmu).modelVariables}


# --------------------------------------------------------------------- libcosim

def run_libcosimpy(fmu_a: str | os.PathLike, fmu_b: str | os.PathLike, h: float, n_steps: int,
                   params_a: Mapping | None = None, params_b: Mapping | None = None,
                   connection: tuple[str, str] = CONNECTION,
                   outputs: Sequence[str] = OUTPUTS, record: bool = True,
                   log_level: str = "FATAL") -> PeerRun:
    """Run the chain on libcosim (``libcosimpy``), fixed step, in one native call.

    Parameters
    ----------
    fmu_a, fmu_b : path
        The FMI 2.0 co-simulation ``.fmu`` files of instances ``A`` and ``B``.
    h : float
        Communication step [s]; libcosim counts time in integer nanoseconds,
        so ``h`` is rounded to 1 ns.
    n_steps : int
        Number of steps.
    params_a, params_b : mapping, optional
        Start values by variable name (SI units of the FMU, e.g. ``x0`` [m]),
        set as initial values before the first step.
    connection : (str, str)
        ``(output, input)``, e.g. ``("A.x", "B.F")``.
    outputs : sequence of str
        Variables to record (``"A.x"`` ...), Real only.
    record : bool
        Record ``outputs`` with libcosim's in-memory time-series observer
        (buffer of ``n_steps + 1`` samples per variable), at every step.
    log_level : str
        libcosim log level (``TRACE`` ... ``FATAL``). The default ``FATAL``
        hides the two harmless ``[FMI Library: FMI2XML] Start attribute is
        required ...`` messages libcosim's FMI Library prints per instance:
        it wants a start value on the ``time`` variable, which FMI 2.0 forbids
        for ``causality="independent"``.

    Returns
    -------
    PeerRun

    Raises
    ------
    ImportError
        If ``libcosimpy`` is not installed.
    RuntimeError
        If libcosim refuses a step of the setup or the run.
    """
    try:
        from libcosimpy._internal import get_last_error_message, libcosimc
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError as exc:
        raise ImportError("run_libcosimpy needs libcosim's Python binding: "
                          "pip install libcosimpy") from exc
    from libcosimpy.__about__ import __version__

    def check(ok, what):
        if not ok:
            raise RuntimeError(f"libcosim: {what} failed: {get_last_error_message()}")

    log_output_level(CosimLogLevel[log_level.upper()])
    step_ns = round(h * 1e9)
    t0 = time.perf_counter()
    execution = CosimExecution.from_step_size(step_ns)
    slaves, variables = {}, {}
    keep = []  # the local-slave objects must outlive the execution's use of them
    for name, fmu, params in (("A", fmu_a, params_a), ("B", fmu_b, params_b)):
        local = CosimLocalSlave(os.fspath(fmu), name)
        keep.append(local)
        index = execution.add_local_slave(local)
        check(index >= 0, f"loading {fmu}")
        slaves[name] = index
        variables[name] = {v.name.decode(): (v.reference, CosimVariableType(v.type))
                           for v in execution.slave_variables(index)}
        for var, value in (params or {}).items():
            vr, kind = variables[name][var]
            setter = {CosimVariableType.REAL: execution.real_initial_value,
                      CosimVariableType.INTEGER: execution.integer_initial_value,
                      CosimVariableType.BOOLEAN: execution.boolean_initial_value,
                      CosimVariableType.STRING: execution.string_initial_value}[kind]
            check(setter(index, vr, value), f"initial value {name}.{var} = {value!r}")
    (src_i, src_v), (dst_i, dst_v) = (_split(r) for r in connection)
    check(execution.connect_real_variables(slaves[src_i], variables[src_i][src_v][0],
                                           slaves[dst_i], variables[dst_i][dst_v][0]) == 0,
          f"connecting {connection}")
    observed = [(ref, slaves[i], variables[i][v][0]) for ref, (i, v)
                in ((ref, _split(ref)) for ref in outputs)] if record else []
    if observed:
        observer = CosimObserver.create_time_series(buffer_size=n_steps + 1)
        check(execution.add_observer(observer), "adding the time-series observer")
        for _, index, vr in observed:
            check(observer.start_time_series(index, vr, CosimVariableType.REAL),
                  f"observing {index}:{vr}")
    setup = time.perf_counter() - t0

    t0 = time.perf_counter()
    check(execution.step(n_steps), f"{n_steps} steps")
    stepping = time.perf_counter() - t0
    threads = _threads()

    t0 = time.perf_counter()
    result = {}
    if observed:
        # Called directly: libcosimpy's time_series_real_samples drops the last sample
        # (it trims by counting step numbers equal to 0, and step 0 is a real sample).
        get = libcosimc().cosim_observer_slave_get_real_samples
        get.restype = ctypes.c_int64
        get.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                        ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        n = n_steps + 1
        steps, times = np.empty(n, np.int64), np.empty(n, np.int64)
        ptr = ctypes.cast(observer.ptr(), ctypes.c_void_p)
        for ref, index, vr in observed:
            values = np.empty(n, np.float64)
            got = get(ptr, index, vr, 0, n, values.ctypes.data, steps.ctypes.data,
                      times.ctypes.data)
            check(got == n and steps[0] == 0 and steps[-1] == n_steps,
                  f"reading {n} samples of {ref} (got {got})")
            result[ref] = values
        result = {"time": times * 1e-9, **result}
    collect = time.perf_counter() - t0
    del execution, keep
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "libcosimpy", "version": __version__, "threads": threads,
                    "recording": "time-series observer" if observed else "none"})


# ------------------------------------------------------------------------- ecos

def run_ecospy(fmu_a: str | os.PathLike, fmu_b: str | os.PathLike, h: float, n_steps: int,
               params_a: Mapping | None = None, params_b: Mapping | None = None,
               connection: tuple[str, str] = CONNECTION,
               outputs: Sequence[str] = OUTPUTS, record: str | bool = "python",
               log_level: str = "warn") -> PeerRun:
    """Run the chain on ecos (``ecospy``), fixed step.

    Parameters
    ----------
    fmu_a, fmu_b : path
        The FMI 2.0 co-simulation ``.fmu`` files of instances ``A`` and ``B``.
    h : float
        Communication step [s].
    n_steps : int
        Number of steps.
    params_a, params_b : mapping, optional
        Start values by variable name (SI units of the FMU, e.g. ``x0`` [m]),
        passed as an ecos parameter set applied at initialization.
    connection : (str, str)
        ``(output, input)``, e.g. ``("A.x", "B.F")``.
    outputs : sequence of str
        Variables to record (``"A.x"`` ...), Real only.
    record : {"python", "csv", "none"} or bool
        ``"python"`` (or True): a Python loop of single steps that reads each
        output with ``get_real`` after every step, exact but slow (ecos has no
        in-memory recorder). ``"csv"``: ecos's native CSV writer, in the
        stepping loop, written to a temporary file and parsed afterwards; it
        prints 6 decimals only (values agree to 5e-7, not to round-off).
        ``"none"`` (or False): one native ``step(n_steps)`` call.
    log_level : str
        ecos log level (``trace``, ``debug``, ``info``, ``warn``, ``err``, ``off``).

    Returns
    -------
    PeerRun

    Raises
    ------
    ImportError
        If ``ecospy`` is not installed, or its native library cannot load
        (it links ``libtbb.so.12``: ``apt-get install libtbb12``).
    RuntimeError
        If ecos refuses a step of the setup or the run.
    """
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except OSError as exc:  # the native library failed to load
        raise ImportError(f"ecospy's native library does not load ({exc}); it needs "
                          "oneTBB: apt-get install libtbb12") from exc
    except ImportError as exc:
        raise ImportError("run_ecospy needs the ecos Python binding: pip install ecospy "
                          "(and apt-get install libtbb12)") from exc
    from importlib.metadata import version

    mode = {True: "python", False: "none"}.get(record, record)
    if mode not in ("python", "csv", "none"):
        raise ValueError(f"record must be 'python', 'csv' or 'none', not {record!r}")
    EcosLib.set_log_level(log_level)
    ident = {ref: "::".join(_split(ref)) for ref in (*outputs, *connection)}

    t0 = time.perf_counter()
    structure = EcosSimulationStructure()
    parameters = {}
    for name, fmu, params in (("A", fmu_a, params_a), ("B", fmu_b, params_b)):
        structure.add_model(name, os.fspath(fmu))
        types = _variable_types(os.fspath(fmu))
        for var, value in (params or {}).items():
            kind = types[var]
            parameters[f"{name}::{var}"] = (float(value) if kind == "Real" else
                                            int(value) if kind in ("Integer", "Enumeration")
                                            else bool(value) if kind == "Boolean" else str(value))
    structure.make_real_connection(ident[connection[0]], ident[connection[1]])
    if parameters and not structure.add_parameter_set("start", parameters):
        raise RuntimeError(f"ecos: parameter set refused: {EcosLib.get_last_error()}")
    sim = EcosSimulation(step_size=h, structure=structure)
    csv = None
    if mode == "csv":
        fd, csv = tempfile.mkstemp(suffix=".csv", prefix="ecos-")
        os.close(fd)
        sim.add_csv_writer(csv, identifiers=[ident[r] for r in outputs])
    if not sim.init(0.0, "start" if parameters else None):
        raise RuntimeError(f"ecos: initialization failed: {EcosLib.get_last_error()}")
    setup = time.perf_counter() - t0

    result = {}
    if mode == "python":
        names = [ident[r] for r in outputs]
        data = np.empty((n_steps + 1, len(names)))
        times = np.empty(n_steps + 1)
        get, step = sim.get_real, sim.step
        times[0] = sim.get_time()
        data[0] = [get(i) for i in names]
        t0 = time.perf_counter()
        for n in range(1, n_steps + 1):
            times[n] = step(1)
            data[n] = [get(i) for i in names]
        stepping = time.perf_counter() - t0
        result = {"time": times, **{r: data[:, j].copy() for j, r in enumerate(outputs)}}
    else:
        t0 = time.perf_counter()
        sim.step(n_steps)
        stepping = time.perf_counter() - t0
    threads = _threads()
    sim.terminate()  # the CSV writer flushes here
    sim.free()
    structure.free()

    t0 = time.perf_counter()
    if csv is not None:
        try:
            table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
            with open(csv) as f:
                header = [c.strip().split("[")[0] for c in f.readline().split(",")]
        finally:
            os.unlink(csv)
        if len(table) != n_steps + 1:
            raise RuntimeError(f"ecos CSV has {len(table)} rows, expected {n_steps + 1}")
        result = {"time": table[:, header.index("time")],
                  **{r: table[:, header.index(ident[r])] for r in outputs}}
    collect = time.perf_counter() - t0
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "ecospy", "version": version("ecospy"),
                    "engine": str(EcosLib.version()), "threads": threads, "recording": mode})


# ------------------------------------------------------------------------ cosim

def chain_yaml(fmu_a, fmu_b, h: float, n_steps: int, params_a: Mapping | None = None,
               params_b: Mapping | None = None, connection: tuple[str, str] = CONNECTION,
               outputs: Sequence[str] = OUTPUTS, algorithm: str = "jacobi") -> str:
    """The chain as a cosim diagram (YAML text; absolute FMU paths).

    ``h`` [s] is the base step, the stop time is ``n_steps * h`` [s]; an empty
    ``outputs`` records nothing.
    """
    def block(fmu, params):
        p = ", ".join(f"{k}: {v!r}" for k, v in (params or {}).items())
        return f"    fmu: {Path(fmu).resolve()}\n    parameters: {{{p}}}\n"
    return (f"time: {{start: 0.0, stop: {n_steps * h!r}, step: {h!r}}}\n"
            f"algorithm: {algorithm}\n"
            f"blocks:\n  A:\n{block(fmu_a, params_a)}  B:\n{block(fmu_b, params_b)}"
            f"connections:\n  - {{from: {connection[0]}, to: {connection[1]}, "
            f"check_units: false}}\n"
            f"record: [{', '.join(outputs)}]\n")


def run_cosim(fmu_a, fmu_b, h: float, n_steps: int, params_a: Mapping | None = None,
              params_b: Mapping | None = None, connection: tuple[str, str] = CONNECTION,
              outputs: Sequence[str] = OUTPUTS, record: bool = True,
              algorithm: str = "jacobi", engine: str = "compiled") -> PeerRun:
    """Run the chain on one of cosim's loops (same signature as the peers).

    ``step_seconds`` is :attr:`cosim.result.Result.wall_time` (the loop,
    including leaving FMU initialization mode); ``setup_seconds`` is the
    diagram load and plan (FMU loading and instantiation). ``algorithm`` is
    ``"jacobi"`` (the peers') or ``"gauss-seidel"``; ``engine`` ``"compiled"`` or
    ``"python"`` (the compile time is not in either figure).
    """
    import cosim
    t0 = time.perf_counter()
    diagram = cosim.loads(chain_yaml(fmu_a, fmu_b, h, n_steps, params_a, params_b, connection,
                                     outputs if record else (), algorithm))
    total0 = time.perf_counter()
    result = diagram.run(engine=engine)
    total = time.perf_counter() - total0 - result.compile_time
    if not result.ok or result.steps != n_steps:
        raise RuntimeError(f"cosim run failed: {result.error}")
    load = total0 - t0
    out = {"time": np.asarray(result.times, float), **{r: result[r].copy() for r in
                                                       result.columns}} if record else {}
    return PeerRun(result.wall_time, out, load + total - result.wall_time, 0.0,
                   {"peer": "cosim", "version": cosim.__version__, "threads": _threads(),
                    "recording": "recorder" if record else "none", "algorithm": algorithm,
                    "engine": result.engine})


def max_difference(a: dict, b: dict, names: Sequence[str] = OUTPUTS) -> dict[str, float]:
    """Largest ``|a[name] - b[name]|`` over the samples, per output (units of the output)."""
    return {n: float(np.max(np.abs(a[n] - b[n]))) for n in names}
