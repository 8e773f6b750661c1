"""Which loop runs a plan: ``engine: auto | compiled | python``.

``auto`` (the default) runs the compiled loop when every block can be
compiled and says why not otherwise; ``compiled`` insists (an error names the
block in the way); ``python`` runs the Python loop. Both loops give
bit-identical results, so the choice changes only the speed.
"""

from __future__ import annotations

from numba.core.errors import NumbaError

from cosim.choices import ENGINES
from cosim.engine.compiled import prepare
from cosim.engine.loop import PythonLoop
from cosim.errors import DiagramError, NotCompilable, Problem

#: The most blocks a diagram may have for its loop to be compiled. numba's compile time
#: and memory grow with the generated loop: measured on a 2-core VM, a chain of 24
#: Gain blocks takes 12 s and 410 MB, 48 take 33 s and 850 MB, 150 exhaust numba's
#: recursion; the Python loop runs 500 blocks in seconds.
MAX_COMPILED_BLOCKS = 40


def choose_loop(plan, engine: str = "auto", profile: bool = False):
    """``(loop, note)``: the loop to run ``plan`` with, and why that one.

    The loop is a :class:`~cosim.engine.compiled.CompiledLoop` ready to run, or a
    :class:`~cosim.engine.loop.PythonLoop`. Compiling (or loading from the cache)
    happens here, so that a caller can keep it out of a run's time limit.
    """
    if engine not in ENGINES:
        raise DiagramError(_problem(plan, f"unknown engine {engine!r}",
                                    "use auto, compiled or python"))
    if engine == "python":
        return PythonLoop(), "asked for"
    return _compile(plan, engine, profile)


def run_chosen(plan, chosen, progress: bool = False):
    """Run ``plan`` with what :func:`choose_loop` returned; a :class:`Recording`."""
    loop, note = chosen
    recording = loop.run(plan, progress=progress)
    recording.set_engine(loop.name, note, loop.compile_time)
    return recording


def _compile(plan, engine: str, profile: bool):
    """(loop, note): the compiled loop, or the Python loop and why no compiled one."""
    try:
        if len(plan.blocks) > MAX_COMPILED_BLOCKS:
            raise NotCompilable(f"{len(plan.blocks)} blocks, more than the "
                                f"{MAX_COMPILED_BLOCKS} whose loop cosim compiles (its compile "
                                "would take minutes and gigabytes)")
        loop = prepare(plan, profile)
    except (NotCompilable, NumbaError, RecursionError) as exc:
        reason = str(exc) if isinstance(exc, NotCompilable) else \
            "numba could not compile the loop: " + (
                "the generated loop is too deep for it" if isinstance(exc, RecursionError)
                else str(exc).strip().splitlines()[0])
        if engine == "compiled":
            raise DiagramError(_problem(plan, f"engine: compiled is not possible: {reason}",
                                        "use engine: auto to fall back to the Python "
                                        "loop")) from None
        return PythonLoop(reason), reason
    return loop, f"{loop.origin}, {loop.compile_time:.2f} s"


def _problem(plan, message: str, suggestion: str) -> Problem:
    diagram = plan.diagram
    path = ("engine",) if "engine" in diagram.doc.data else ()
    return Problem(message, diagram.where(path) if path else None, path, suggestion)
