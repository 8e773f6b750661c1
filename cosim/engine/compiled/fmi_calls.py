"""An FMU block lowered to FMI calls inside the compiled loop.

The compiled loop calls the FMU's shared library directly, through ctypes
function objects passed as *arguments*: numba reads the function address
from the argument on every call into the loop, so nothing
process-specific (library addresses, instance handles, array addresses) is
baked into the cached machine code. Pointer parameters are declared as
``size_t`` so the loop passes plain addresses (``array.ctypes.data``); on
every platform numba supports, a pointer and a ``size_t`` are passed alike.

Every status is checked as the Python loop checks it (Discard, Error and
Fatal stop the run); the loop then returns and the Python side raises the
same :class:`~cosim.fmu.log.FmiCallError`, located at the same block, time
and step.
"""

from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, c_bool, c_double, c_int, c_size_t

import numpy as np

from cosim.fmu.me_integrator import EXTRA_CODES as ME_EXTRA_CODES
from cosim.fmu.me_integrator import FUNCTIONS as ME_FUNCTIONS
from cosim.fmu.me_integrator import SETTINGS as ME_SETTINGS
from cosim.fmu.me_integrator import WORK as ME_WORK
from cosim.engine.views import offset_in

#: fmi2{Get,Set}{Real,Integer,Boolean}(c, vr*, n, values*)
FMI2_VALUES = CFUNCTYPE(c_int, c_size_t, c_size_t, c_size_t, c_size_t)
#: fmi2DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint)
FMI2_DO_STEP = CFUNCTYPE(c_int, c_size_t, c_double, c_double, c_int)
#: fmi3{Get,Set}{Float64,Int32,Boolean}(instance, vr*, nvr, values*, nValues)
FMI3_VALUES = CFUNCTYPE(c_int, c_size_t, c_size_t, c_size_t, c_size_t, c_size_t)
#: fmi3DoStep(instance, t, h, noSetFMUStatePriorToCurrentPoint, *eventHandlingNeeded,
#:            *terminateSimulation, *earlyReturn, *lastSuccessfulTime)
FMI3_DO_STEP = CFUNCTYPE(c_int, c_size_t, c_double, c_double, c_bool, c_size_t, c_size_t,
                         c_size_t, c_size_t)

_TYPE_NAMES = {2: {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"},
               3: {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}}

#: Names of the FMI functions the loop can report as failed; the loop reports the index.
FUNCTIONS = tuple(f"fmi{v}{verb}{t}" for v in (2, 3) for t in _TYPE_NAMES[v].values()
                  for verb in ("Set", "Get")) + (
    "fmi2DoStep", "fmi3DoStep", "fmi3DoStep (terminateSimulation)") + tuple(
    name for name, _ in ME_FUNCTIONS) + ME_EXTRA_CODES
#: Where the codes of the model-exchange helpers (0, 1, ...) start in FUNCTIONS.
ME_BASE = FUNCTIONS.index(ME_FUNCTIONS[0][0])


def function_code(name: str) -> int:
    """The integer standing for FMI function ``name`` in the loop's report."""
    return FUNCTIONS.index(name)


def _address(function) -> int:
    return ctypes.cast(function, ctypes.c_void_p).value


class FmuLowering:
    """Code and arguments that drive one FMU (co-simulation or model exchange) from the loop.

    Parameters
    ----------
    i : int
        Slot index (names in the generated code carry it).
    slot : Slot
        The FMU block's slot, after ``bind``.
    s, x : ndarray
        The plan's signal and state vectors (for offsets).
    """

    def __init__(self, i: int, slot, s: np.ndarray, x: np.ndarray):
        block = slot.block
        self.i = i
        inst = block.instance
        self.version = 3 if block.iface.fmi_version.startswith("3") else 2
        dll = inst.fmu.dll
        values = FMI3_VALUES if self.version == 3 else FMI2_VALUES
        prefix = f"fmi{self.version}"
        names = _TYPE_NAMES[self.version]
        self.args: dict[str, object] = {f"c{i}": ctypes.cast(inst._c, ctypes.c_void_p).value}
        self.functions: dict[str, str] = {}
        for kind in ("Real", "Integer", "Boolean"):
            for verb in ("Set", "Get"):
                name = f"{prefix}{verb}{names[kind]}"
                arg = f"F{i}_{verb.lower()}{kind}"
                self.args[arg] = values(_address(getattr(dll, name)))
                self.functions[arg] = name
        self.model_exchange = block.model_exchange
        if self.model_exchange:  # cosim's integrator, the one the Python loop calls
            work = inst.work
            self.args[f"M{i}_f"] = inst.functions
            # the settings travel as arguments: a new tolerance compiles nothing new
            self.args.update({f"M{i}_{name}": getattr(work, name)
                              for name in ME_WORK + ME_SETTINGS})
            at = offset_in(slot.x, x)
            self.views = [f"x{i} = x[{at}:{at + slot.x.size}]"]
        else:
            self.views = []
            step = FMI3_DO_STEP if self.version == 3 else FMI2_DO_STEP
            self.args[f"F{i}_doStep"] = step(_address(getattr(dll, f"{prefix}DoStep")))
            self.functions[f"F{i}_doStep"] = f"{prefix}DoStep"
        if self.version == 3:  # eventHandlingNeeded, terminateSimulation, earlyReturn
            self.args[f"B{i}"] = np.zeros(3, dtype=np.bool_)
            self.args[f"T{i}"] = np.zeros(1)  # lastSuccessfulTime
        u_at = offset_in(block.bound_inputs, s)
        y_at = offset_in(block.bound_outputs, s)
        self.writes = [self._channel(f"W{i}_{j}", ch, u_at)
                       for j, ch in enumerate(block.input_channels)]
        self.reads = [self._read_channel(f"R{i}_{j}", ch, y_at, block.live_outputs)
                      for j, ch in enumerate(block.output_channels)]
        self.reads = [ch for ch in self.reads if ch is not None]
        self.inputs_change = block.inputs_change
        self.inputs_feed_outputs = block.inputs_feed_outputs

    def _channel(self, name: str, ch, at: int) -> tuple:
        self.args[name + "_vr"] = np.frombuffer(ch.vrs, dtype=np.uint32).copy()
        if ch.buffer is not None:
            self.args[name + "_buf"] = ch.buffer
        return name, ch.kind, ch.n, at + ch.start, ch.buffer is not None, None

    def _read_channel(self, name: str, ch, at: int, live) -> tuple | None:
        """Like ``_channel``, reading only the outputs that something reads.

        The Python loop reads a whole Real channel straight into plan memory; here
        the unread values (which nobody sees) are skipped and the read ones
        scattered to their places.
        """
        keep = [k for k, sig in enumerate(ch.elements) if sig in live]
        if ch.kind != "Real" or len(keep) == ch.n:
            return self._channel(name, ch, at)
        if not keep:  # nobody reads this block's Real outputs
            return None
        vrs = np.frombuffer(ch.vrs, dtype=np.uint32)[keep].copy()
        self.args[name + "_vr"] = vrs
        self.args[name + "_buf"] = np.zeros(len(keep))
        self.args[name + "_to"] = np.array([at + ch.start + k for k in keep], dtype=np.int64)
        return name, ch.kind, len(keep), at + ch.start, True, name + "_to"

    # ----------------------------------------------------------------- code
    def setup(self) -> list[str]:
        """The state view of a model-exchange FMU."""
        return self.views

    def _me_call(self, call: str) -> list[str]:
        return [f"code, st = {call}",
                "if code >= 0:",
                f"    cursor[2] = {ME_BASE} + code",
                "    cursor[3] = st",
                "    return 1"]

    def _call(self, function: str, *args: str) -> list[str]:
        i = self.i
        code = function_code(self.functions[function])
        return [f"st = {function}(c{i}, {', '.join(args)})",
                f"if st > 1:",
                f"    cursor[2] = {code}",
                f"    cursor[3] = st",
                f"    return 1"]

    def _values(self, verb: str, channel: tuple) -> list[str]:
        name, kind, n, at, buffered, scatter = channel
        fn = f"F{self.i}_{verb}{kind}"
        lines = []
        if buffered and verb == "set":
            convert = "s[{a} + q] != 0.0" if kind == "Boolean" and self.version == 3 \
                else "s[{a} + q]"
            lines += [f"for q in range({n}):",
                      f"    {name}_buf[q] = " + convert.format(a=at)]
        values = f"{name}_buf.ctypes.data" if buffered else f"sa + {8 * at}"
        extra = (f", {n}",) if self.version == 3 else ()
        lines += self._call(fn, f"{name}_vr.ctypes.data", str(n), values + "".join(extra))
        if buffered and verb == "get":
            where = f"{scatter}[q]" if scatter else f"{at} + q"
            lines += [f"for q in range({n}):",
                      f"    s[{where}] = {name}_buf[q]"]
        return lines

    def output(self, t: str) -> list[str]:
        """Set the inputs the outputs depend on (if driven), then read the outputs.

        A co-simulation FMU's outputs are those of its last step: ``t`` is not passed.
        """
        i = self.i
        lines = self._me_call(f"me_prepare(M{i}_f, c{i}, {t}, x{i})") \
            if self.model_exchange else []
        if self.inputs_feed_outputs:
            for ch in self.writes:
                lines += self._values("set", ch)
        for ch in self.reads:
            lines += self._values("get", ch)
        return lines

    def update(self, t: str, h: str) -> list[str]:
        """Set the inputs, then ``DoStep`` from t over h."""
        i = self.i
        lines = []
        if self.inputs_change:
            for ch in self.writes:
                lines += self._values("set", ch)
        if self.model_exchange:
            work = ", ".join(f"M{i}_{name}" for name in ME_WORK + ME_SETTINGS)
            lines += self._me_call(f"me_integrate(M{i}_f, c{i}, {t}, {h}, x{i}, {work})")
        elif self.version == 3:
            lines += self._call(f"F{i}_doStep", t, h, "True", f"B{i}.ctypes.data",
                                f"B{i}.ctypes.data + 1", f"B{i}.ctypes.data + 2",
                                f"T{i}.ctypes.data")
            code = function_code("fmi3DoStep (terminateSimulation)")
            lines += [f"if B{i}[1]:", f"    cursor[2] = {code}", "    cursor[3] = 3",
                      "    return 1"]
        else:
            lines += self._call(f"F{i}_doStep", t, h, "1")
        return lines

    def key(self) -> str:
        """What of this FMU shapes the generated code (not its addresses)."""
        me = "me" if self.model_exchange else "cs"
        return (f"fmi{self.version}:{me}:{self.inputs_change}:{self.inputs_feed_outputs}:"
                f"{self.writes}:{self.reads}")

