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

Files: :func:`run_ssp_ecos` and :func:`run_ssp_libcosim` run an SSP 1.0 system
(``.ssp`` archive or folder with ``SystemStructure.ssd``, FMUs anywhere the
``source`` paths say, e.g. ``resources/``), :func:`run_osp_libcosim` an OSP-IS
folder (``OspSystemStructure.xml``). What the peers accept, tried on the msd chain:

- SSD: the prefixes ``ssd:``, ``ssc:``, ``ssv:`` are required literally (both
  parse by prefixed name; a default namespace or other prefix is refused); root
  ``version="1.0"`` (ecos refuses anything else, libcosim requires the attribute)
  and ``name``; ``ssd:System name``. Each ``ssd:Connector`` needs ``kind`` and a
  type child ``<ssc:Real/>`` (libcosim: "A valid connector type was not found!");
  connectors are only checked for connections, every FMU variable can be recorded.
  ``ssd:Connection startElement/startConnector/endElement/endConnector``, with an
  optional ``<ssc:LinearTransformation factor= offset=/>``: always write both
  attributes (ecos defaults a missing factor to 0, libcosim to 1).
- Parameters: ``ssd:ParameterBinding`` with inline ``ssd:ParameterValues/
  ssv:ParameterSet name=`` or ``source=`` an ``.ssv`` file; ``ssv:Real``/
  ``ssv:Integer`` values. libcosim applies each component's first binding (the
  set needs a ``name``); ecos applies the one set named at initialization: give
  every component one binding with the same set name.
- Step: an argument for both; libcosim can also read it from a
  ``com.opensimulationplatform`` annotation of ``ssd:DefaultExperiment``
  (``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize``), ecos ignores that.
  ``ssd:DefaultExperiment startTime`` is libcosim's start time; ecos ignores
  it and only runs from 0. ``stopTime`` is ignored by both.
- Units: ``ssd:Units/ssc:Unit/ssc:BaseUnit`` and ``unit=`` attributes are
  accepted and ignored by both (no conversion, no check).
- OSP-IS: default namespace ``http://opensimulationplatform.com/MSMI/
  OSPSystemStructure`` (prefixed elements crash libcosim), ``version="0.1"``,
  the schema's element order (StartTime, EndTime, BaseStepSize, Algorithm,
  Simulators, Functions, Connections), and ``<Algorithm>fixedStep</Algorithm>``
  required in practice. The step is ``BaseStepSize`` (0.1 s if absent).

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
    lc = _libcosim("run_libcosimpy", log_level)
    CosimExecution, CosimLocalSlave = lc.CosimExecution, lc.CosimLocalSlave
    CosimVariableType, check = lc.CosimVariableType, lc.check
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
    observer = _libcosim_observe(lc, execution, observed, n_steps)
    setup = time.perf_counter() - t0

    stepping, threads, collect, result = _libcosim_run(lc, execution, observer, observed,
                                                       n_steps)
    del execution, keep
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "libcosimpy", "version": lc.version, "threads": threads,
                    "recording": "time-series observer" if observed else "none"})


class _Libcosim(NamedTuple):
    CosimExecution: type
    CosimLocalSlave: type
    CosimObserver: type
    CosimVariableType: type
    libcosimc: object
    last_error: object
    version: str

    def check(self, ok, what):
        if not ok:
            raise RuntimeError(f"libcosim: {what} failed: {self.last_error()}")


def _libcosim(caller: str, log_level: str) -> _Libcosim:
    """libcosimpy's pieces, its log level set; ImportError naming the package if missing."""
    try:
        from libcosimpy._internal import get_last_error_message, libcosimc
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError as exc:
        raise ImportError(f"{caller} needs libcosim's Python binding: "
                          "pip install libcosimpy") from exc
    from libcosimpy.__about__ import __version__
    log_output_level(CosimLogLevel[log_level.upper()])
    return _Libcosim(CosimExecution, CosimLocalSlave, CosimObserver, CosimVariableType,
                     libcosimc, get_last_error_message, __version__)


def _libcosim_observe(lc: _Libcosim, execution, observed, n_steps: int):
    """A time-series observer of ``observed`` ``(ref, slave index, value reference)``
    with room for ``n_steps + 1`` samples each, or None if nothing is observed."""
    if not observed:
        return None
    observer = lc.CosimObserver.create_time_series(buffer_size=n_steps + 1)
    lc.check(execution.add_observer(observer), "adding the time-series observer")
    for ref, index, vr in observed:
        lc.check(observer.start_time_series(index, vr, lc.CosimVariableType.REAL),
                 f"observing {ref} ({index}:{vr})")
    return observer


def _libcosim_run(lc: _Libcosim, execution, observer, observed, n_steps: int):
    """Step ``n_steps`` in one native call and copy the recording out.

    Returns ``(step_seconds, threads, collect_seconds, outputs)``.
    """
    t0 = time.perf_counter()
    lc.check(execution.step(n_steps), f"{n_steps} steps")
    stepping = time.perf_counter() - t0
    threads = _threads()

    t0 = time.perf_counter()
    result = {}
    if observed:
        # Called directly: libcosimpy's time_series_real_samples drops the last sample
        # (it trims by counting step numbers equal to 0, and step 0 is a real sample).
        get = lc.libcosimc().cosim_observer_slave_get_real_samples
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
            lc.check(got == n and steps[0] == 0 and steps[-1] == n_steps,
                     f"reading {n} samples of {ref} (got {got})")
            result[ref] = values
        result = {"time": times * 1e-9, **result}
    return stepping, threads, time.perf_counter() - t0, result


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
    EcosLib, EcosSimulation, EcosSimulationStructure = _ecos("run_ecospy", log_level)
    mode = _ecos_mode(record)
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
    stepping, setup, collect, result, threads = _ecos_run(
        EcosLib, sim, {r: ident[r] for r in outputs}, n_steps, mode, 0.0,
        "start" if parameters else None, t0)
    structure.free()
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "ecospy", **_ecos_versions(EcosLib), "threads": threads,
                    "recording": mode})


def _ecos(caller: str, log_level: str):
    """``(EcosLib, EcosSimulation, EcosSimulationStructure)`` with the log level set;
    ImportError naming what to install if ecospy or its native library is missing."""
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except OSError as exc:  # the native library failed to load
        raise ImportError(f"ecospy's native library does not load ({exc}); it needs "
                          "oneTBB: apt-get install libtbb12") from exc
    except ImportError as exc:
        raise ImportError(f"{caller} needs the ecos Python binding: pip install ecospy "
                          "(and apt-get install libtbb12)") from exc
    EcosLib.set_log_level(log_level)
    return EcosLib, EcosSimulation, EcosSimulationStructure


def _ecos_versions(EcosLib) -> dict:
    from importlib.metadata import version
    return {"version": version("ecospy"), "engine": str(EcosLib.version())}


def _ecos_mode(record) -> str:
    mode = {True: "python", False: "none"}.get(record, record)
    if mode not in ("python", "csv", "none"):
        raise ValueError(f"record must be 'python', 'csv' or 'none', not {record!r}")
    return mode


def _ecos_run(EcosLib, sim, idents: Mapping[str, str], n_steps: int, mode: str,
              start_time: float, parameter_set: str | None, t_setup: float):
    """Initialize ``sim``, step it ``n_steps`` times recording ``idents``
    (output name -> ecos identifier ``"A::x"``) as ``mode`` says, and free it.

    ``t_setup`` is the ``perf_counter`` at which the setup began. Returns
    ``(step_seconds, setup_seconds, collect_seconds, outputs, threads)``.
    """
    outputs = list(idents)
    csv = None
    if mode == "csv":
        fd, csv = tempfile.mkstemp(suffix=".csv", prefix="ecos-")
        os.close(fd)
        sim.add_csv_writer(csv, identifiers=[idents[r] for r in outputs])
    if not sim.init(start_time, parameter_set):
        raise RuntimeError(f"ecos: initialization failed: {EcosLib.get_last_error()}")
    setup = time.perf_counter() - t_setup

    result = {}
    if mode == "python":
        names = [idents[r] for r in outputs]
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
                  **{r: table[:, header.index(idents[r])] for r in outputs}}
    return stepping, setup, time.perf_counter() - t0, result, threads


# ------------------------------------------------------------ SSP and OSP-IS files
#
# What the peers accept (libcosimpy 0.0.6 = libcosim 0.11.2, ecospy 0.7.2) was found
# by running hand-written files; the module docstring sums it up.

SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


class SsdInfo(NamedTuple):
    """What the runners read from a ``SystemStructure.ssd`` themselves.

    Attributes
    ----------
    start_time : float
        ``ssd:DefaultExperiment/@startTime`` [s] (0 when absent).
    stop_time : float or None
        ``ssd:DefaultExperiment/@stopTime`` [s]; no peer uses it.
    components : dict of str to str
        Component name -> ``source``.
    parameter_sets : dict of str to list of str
        Component name -> names of its ``ssv:ParameterSet`` s, in binding order
        (inline ``ssd:ParameterValues`` or ``source=`` ``.ssv`` files).
    """

    start_time: float
    stop_time: float | None
    components: dict
    parameter_sets: dict


def _ssp_location(ssp_path) -> tuple[Path, Path | None]:
    """``(what to hand the peers, the .ssd file if it is on disk)``."""
    path = Path(ssp_path)
    if path.is_dir():
        return path, path / "SystemStructure.ssd"
    if path.suffix.lower() == ".ssd":
        return path.parent, path
    if path.is_file():
        return path, None
    raise FileNotFoundError(f"{path}: no such SSP archive or folder")


def read_ssd(ssp_path: str | os.PathLike) -> SsdInfo:
    """Read the parts of an SSP (``.ssp`` archive, unpacked folder, or the
    ``SystemStructure.ssd`` in one) that the runners need.

    Raises
    ------
    ValueError
        If the SSD does not spell its elements with the literal prefixes
        ``ssd:``, ``ssc:`` and ``ssv:``: both peers look elements up by
        prefixed name, not by namespace (a default namespace or another prefix
        fails with ``Unsupported SSP version: ''`` in ecos and ``No such node
        (ssd:SystemStructureDescription)`` in libcosim).
    """
    import re
    import xml.etree.ElementTree as ET
    import zipfile

    where, ssd = _ssp_location(ssp_path)
    if ssd is None:
        with zipfile.ZipFile(where) as z:
            text = z.read("SystemStructure.ssd")
            read_ssv = lambda name: z.read(name)  # noqa: E731
    else:
        text = ssd.read_bytes()
        read_ssv = lambda name: (ssd.parent / name).read_bytes()  # noqa: E731
    if not re.search(rb"<ssd:SystemStructureDescription\b", text):
        raise ValueError(f"{ssp_path}: the root must be <ssd:SystemStructureDescription> "
                         "with the literal prefix ssd: (the peers match prefixed names)")
    root = ET.fromstring(text)
    q = lambda tag: "{%s}%s" % (SSD_NS[tag.split(":")[0]], tag.split(":")[1])  # noqa: E731
    experiment = root.find(q("ssd:DefaultExperiment"))
    start = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
    stop = experiment.get("stopTime") if experiment is not None else None
    components, sets = {}, {}
    for comp in root.iterfind(f"{q('ssd:System')}/{q('ssd:Elements')}/{q('ssd:Component')}"):
        name = comp.get("name")
        components[name] = comp.get("source")
        names = []
        for binding in comp.iterfind(f"{q('ssd:ParameterBindings')}/{q('ssd:ParameterBinding')}"):
            if binding.get("source"):
                pset = ET.fromstring(read_ssv(binding.get("source")))
            else:
                pset = binding.find(f"{q('ssd:ParameterValues')}/{q('ssv:ParameterSet')}")
            if pset is not None:
                names.append(pset.get("name"))
        sets[name] = names
    return SsdInfo(start, None if stop is None else float(stop), components, sets)


def _component_split(ref: str, known) -> tuple[str, str]:
    component, _, variable = ref.partition(".")
    if component not in known or not variable:
        raise ValueError(f"{ref!r}: expected '<component>.<variable>' with a component "
                         f"among {sorted(known)}")
    return component, variable


def run_ssp_ecos(ssp_path: str | os.PathLike, step: float, n_steps: int,
                 outputs: Sequence[str] = OUTPUTS, parameter_set: str | None = None,
                 record: str | bool = "python", log_level: str = "warn") -> PeerRun:
    """Load an SSP 1.0 system in ecos (``ecospy``) and run it at a fixed step.

    Parameters
    ----------
    ssp_path : path
        A ``.ssp`` archive (any zip file: ecos unzips whatever is not a
        folder), a folder holding ``SystemStructure.ssd``, or that file.
    step : float
        Communication step [s]. ecos takes it as an argument only: it reads
        no step from the SSD (no annotation, ``ssd:DefaultExperiment`` ignored).
    n_steps : int
        Number of steps.
    outputs : sequence of str
        ``"Component.variable"`` names to record (Real only); any variable of
        the FMU, whether or not the SSD lists it as a connector.
    parameter_set : str, optional
        The ``ssv:ParameterSet`` name to apply at initialization. ecos merges
        the sets of all components by name and applies only the one named;
        with none named it applies nothing, and it accepts an unknown name
        silently, so this function checks the name against the SSD. Default:
        the one name the SSD's parameter sets share (ValueError if they use
        several; none if there are none).
    record : {"python", "csv", "none"} or bool
        As in :func:`run_ecospy`.
    log_level : str
        ecos log level (``trace`` ... ``off``); at ``warn`` ecos names each
        parameter of a set that the FMU lacks.

    Returns
    -------
    PeerRun
        ``outputs["time"]`` starts at 0 s.

    Raises
    ------
    ImportError
        If ``ecospy`` or its native library (``apt-get install libtbb12``) is missing.
    ValueError
        If the SSD's start time is not 0 (ecos 0.7.2 passes a start time to
        the FMUs but keeps its own clock at 0, so every ``fmi2DoStep`` is
        called at the wrong time and fails, and ecos ignores the failure), if
        ``parameter_set`` is not in the SSD, or if the SSD lacks the literal
        ``ssd:`` prefix (see :func:`read_ssd`).
    RuntimeError
        If ecos refuses to load, initialize or run the system.
    """
    EcosLib, EcosSimulation, _ = _ecos("run_ssp_ecos", log_level)
    mode = _ecos_mode(record)
    info = read_ssd(ssp_path)
    if info.start_time != 0.0:
        raise ValueError(f"{ssp_path}: ecos runs only from t = 0 s, the SSD starts at "
                         f"{info.start_time} s")
    names = {n for sets in info.parameter_sets.values() for n in sets}
    if parameter_set is None:
        if len(names) > 1:
            raise ValueError(f"{ssp_path}: parameter sets {sorted(names)}: name the one "
                             "to apply (ecos applies one name across all components)")
        parameter_set = next(iter(names), None)
    elif parameter_set not in names:
        raise ValueError(f"{ssp_path}: no parameter set {parameter_set!r} (has "
                         f"{sorted(names)}); ecos would apply nothing without a word")
    idents = {r: "::".join(_component_split(r, info.components)) for r in outputs}
    where, _ = _ssp_location(ssp_path)

    t0 = time.perf_counter()
    try:
        sim = EcosSimulation(step_size=step, ssp_path=os.fspath(where))
    except Exception as exc:  # ecospy raises a bare Exception with the engine's message
        raise RuntimeError(f"ecos: loading {ssp_path} failed: {exc}") from exc
    stepping, setup, collect, result, threads = _ecos_run(
        EcosLib, sim, idents, n_steps, mode, 0.0, parameter_set, t0)
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "ecospy", **_ecos_versions(EcosLib), "threads": threads,
                    "recording": mode, "source": os.fspath(ssp_path),
                    "parameter_set": parameter_set})


def _libcosim_outputs(lc: _Libcosim, execution, outputs: Sequence[str]):
    """``[(ref, slave index, value reference)]`` of the outputs, looked up by name."""
    slaves = {s.name.decode(): s.index for s in execution.slave_infos()}
    variables = {}
    observed = []
    for ref in outputs:
        component, var = _component_split(ref, slaves)
        if component not in variables:
            variables[component] = {v.name.decode(): (v.reference, lc.CosimVariableType(v.type))
                                    for v in execution.slave_variables(slaves[component])}
        if var not in variables[component]:
            raise ValueError(f"{ref!r}: {component} has no variable {var!r}")
        vr, kind = variables[component][var]
        if kind != lc.CosimVariableType.REAL:
            raise ValueError(f"{ref!r} is {kind.name}, only Real outputs are recorded")
        observed.append((ref, slaves[component], vr))
    return observed


def run_ssp_libcosim(ssp_path: str | os.PathLike, step: float, n_steps: int,
                     outputs: Sequence[str] = OUTPUTS, record: bool = True,
                     log_level: str = "FATAL") -> PeerRun:
    """Load an SSP 1.0 system in libcosim (``libcosimpy``) and run it at a fixed step.

    Parameters
    ----------
    ssp_path : path
        A ``.ssp`` archive (libcosim unzips a path only if it ends in
        ``.ssp``), a folder holding ``SystemStructure.ssd``, or an ``.ssd`` file.
    step : float
        Communication step [s], rounded to 1 ns; it overrides an
        ``osp:FixedStepAlgorithm baseStepSize`` annotation of the SSD.
    n_steps : int
        Number of steps.
    outputs : sequence of str
        ``"Component.variable"`` names to record (Real only), any variable of the FMU.
    record : bool
        Record with the time-series observer, as :func:`run_libcosimpy`.
    log_level : str
        libcosim log level. At ``WARNING`` libcosim names each parameter it
        skips (one the FMU lacks, or whose causality is not parameter or input).

    Returns
    -------
    PeerRun
        ``outputs["time"]`` starts at the SSD's ``ssd:DefaultExperiment/@startTime``.

    Notes
    -----
    libcosim applies the first ``ssd:ParameterBinding`` of each component, whatever
    its name; the ``ssv:ParameterSet`` must have a ``name``.

    Raises
    ------
    ImportError
        If ``libcosimpy`` is not installed.
    ValueError
        If the SSD lacks the literal ``ssd:`` prefix (see :func:`read_ssd`) or
        an output is unknown or not Real.
    RuntimeError
        If libcosim refuses to load or run the system (its message included).
    """
    lc = _libcosim("run_ssp_libcosim", log_level)
    read_ssd(ssp_path)  # the prefix check; libcosim reads the rest itself
    path = Path(ssp_path)
    step_ns = round(step * 1e9)
    if step_ns <= 0:
        raise ValueError(f"step {step!r} s rounds to {step_ns} ns")

    return _run_loaded_libcosim(
        lc, lambda: lc.CosimExecution.from_ssp_file(os.fspath(path), step_size=step_ns),
        ssp_path, outputs, record, n_steps)


def read_osp(osp_path: str | os.PathLike) -> dict:
    """``StartTime`` and ``BaseStepSize`` [s] of an ``OspSystemStructure.xml``
    (or of the folder holding it), with libcosim's defaults 0 and 0.1 s.

    Raises
    ------
    ValueError
        If the elements are prefixed (``<osp:OspSystemStructure>``): libcosim
        0.11.2 validates the file but then looks elements up by unprefixed name
        and crashes the process (segmentation fault). The default namespace
        ``xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure"``
        is required (without it the validation fails). The same check is made
        on the ``*_OspModelDescription.xml`` files beside it, which crash
        libcosim the same way when prefixed.
    """
    import re
    import xml.etree.ElementTree as ET

    path = Path(osp_path)
    file = path / "OspSystemStructure.xml" if path.is_dir() else path
    text = file.read_bytes()
    for f in (file, *file.parent.glob("*_OspModelDescription.xml")):
        body = text if f == file else f.read_bytes()
        body = re.sub(rb"<\?.*?\?>|<!--.*?-->", b"", body, flags=re.S)
        tag = re.search(rb"<\s*([\w.:-]+)", body)
        if tag and b":" in tag.group(1):
            raise ValueError(f"{f}: root <{tag.group(1).decode()}> is prefixed; libcosim "
                             "crashes on prefixed OSP elements: use a default namespace")
    root = ET.fromstring(text)
    get = lambda tag, default: float(root.findtext(f"{{{OSP_NS}}}{tag}", default))  # noqa: E731
    return {"start_time": get("StartTime", 0.0), "base_step": get("BaseStepSize", 0.1),
            "file": file}


def run_osp_libcosim(osp_folder: str | os.PathLike, step: float, n_steps: int,
                     outputs: Sequence[str] = OUTPUTS, record: bool = True,
                     log_level: str = "FATAL") -> PeerRun:
    """Load an OSP-IS system (``OspSystemStructure.xml``) in libcosim and run it.

    Parameters
    ----------
    osp_folder : path
        The folder holding ``OspSystemStructure.xml`` (or that file). Simulator
        ``source`` paths are relative to it; a VariableGroupConnection needs
        ``<modelName>_OspModelDescription.xml`` (``modelName`` from the FMU's
        modelDescription.xml) beside the FMU or in this folder.
    step : float
        Communication step [s]. libcosim takes the step from the file's
        ``BaseStepSize`` (0.1 s when absent) and offers no override, so this
        must equal it to 1 ns: it is a check.
    n_steps : int
        Number of steps.
    outputs : sequence of str
        ``"Simulator.variable"`` names to record (Real only).
    record : bool
        Record with the time-series observer, as :func:`run_libcosimpy`.
    log_level : str
        libcosim log level.

    Returns
    -------
    PeerRun
        ``outputs["time"]`` starts at the file's ``StartTime``.

    Raises
    ------
    ImportError
        If ``libcosimpy`` is not installed.
    ValueError
        If ``step`` differs from ``BaseStepSize``, the OSP elements are
        prefixed (see :func:`read_osp`), or an output is unknown or not Real.
    RuntimeError
        If libcosim refuses the file (e.g. schema validation, a missing
        ``<Algorithm>``, an unknown variable or group), with its message.
    """
    lc = _libcosim("run_osp_libcosim", log_level)
    info = read_osp(osp_folder)
    if round(step * 1e9) != round(info["base_step"] * 1e9):
        raise ValueError(f"{info['file']}: BaseStepSize is {info['base_step']} s, not "
                         f"{step} s (libcosim takes the step from the file)")

    return _run_loaded_libcosim(
        lc, lambda: lc.CosimExecution.from_osp_config_file(os.fspath(osp_folder)),
        osp_folder, outputs, record, n_steps)


def _run_loaded_libcosim(lc, load, source, outputs, record: bool, n_steps: int) -> PeerRun:
    """Load an execution with ``load()`` (an SSP or an OSP-IS configuration), observe
    ``outputs`` and run ``n_steps`` fixed steps."""
    t0 = time.perf_counter()
    try:
        execution = load()
    except AssertionError:  # libcosimpy asserts on a null execution
        raise RuntimeError(f"libcosim: loading {source} failed: {lc.last_error()}") from None
    observed = _libcosim_outputs(lc, execution, outputs) if record else []
    observer = _libcosim_observe(lc, execution, observed, n_steps)
    setup = time.perf_counter() - t0

    stepping, threads, collect, result = _libcosim_run(lc, execution, observer, observed,
                                                       n_steps)
    del execution
    return PeerRun(stepping, result, setup, collect,
                   {"peer": "libcosimpy", "version": lc.version, "threads": threads,
                    "recording": "time-series observer" if observed else "none",
                    "source": os.fspath(source)})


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
