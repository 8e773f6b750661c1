"""The client side of a sweep: read the experiment once, build and check every point.

The experiment file is read once with its includes resolved, and its
``sweep:`` section (if any) is taken out. Each point is then built from a copy
of that document with the point's values as overrides, exactly as
``cosim.load(path, overrides)`` would (uses, overrides, schema and time
checks), and by default also planned once (FMUs loaded, ports, units and
events checked), so that every mistake is a located :class:`DiagramError`
before anything runs.

What travels to a worker is a :class:`~cosim.sweep.worker.Task`: the resolved
document of the point (``Diagram.doc``), with every ``fmu:`` and every file
parameter replaced by a reference to the *bytes* of the file (the built
``.fmu``), so a worker needs no shared file system, no gcc and no copy of the
diagrams: only the ``cosim`` package.
"""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.blocks.registry import block_type
from cosim.diagram.load import resolve_includes, load_doc
from cosim.diagram.located import LocatedDoc, read_yaml, relative_to_source
from cosim.errors import CosimError, DiagramError, Location, Problem, did_you_mean
from cosim.fmu.build import resolve_fmu
from cosim.energy.spec import build_spec
from cosim.pipeline import Simulation
from cosim.sweep.points import Point, check_range
from cosim.sweep.worker import Task

#: The keys of the ``sweep:`` section of an experiment.
SWEEP_KEYS = ("grid", "ranges", "random", "seed", "description")

#: The JSON-schema fragment of the ``sweep:`` section (for cosim/diagram/schema.py).
SWEEP_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "description": {"type": "string"},
        "grid": {"type": "object", "additionalProperties": {"type": "array", "minItems": 1}},
        "ranges": {"type": "object", "additionalProperties": {
            "type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}},
        "random": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
    },
}


@dataclass
class Experiment:
    """An experiment file read once: the document without ``sweep:``, and that section."""

    path: Path
    doc: LocatedDoc
    sweep: dict = field(default_factory=dict)


def read_experiment(path: str | Path) -> Experiment:
    """Read an experiment (includes resolved) and take out its ``sweep:`` section.

    The diagram itself is checked point by point (:func:`build_tasks`), with
    each point's values in place.

    Raises
    ------
    DiagramError
        For a missing file, bad YAML, a malformed ``sweep:`` section or an
        invalid base diagram.
    """
    path = Path(path).resolve()
    if not path.exists():
        raise DiagramError(Problem(f"experiment file not found: {path}", Location(str(path))))
    doc = resolve_includes(read_yaml(path), (path,))
    section: dict = {}
    if isinstance(doc.data, dict) and "sweep" in doc.data:
        section = _check_section(doc)
        doc = LocatedDoc({k: v for k, v in doc.data.items() if k != "sweep"},
                         {p: loc for p, loc in doc.locations.items() if p[:1] != ("sweep",)},
                         doc.file)
    return Experiment(path, doc, section)


def _check_section(doc: LocatedDoc) -> dict:
    """The ``sweep:`` section as plain data, every problem located."""
    data = doc.data["sweep"]
    problems = []

    def bad(message: str, where: tuple, hint: str | None = None) -> None:
        problems.append(Problem(message, doc.where(("sweep",) + where), ("sweep",) + where, hint))

    if not isinstance(data, dict):
        bad("the sweep section must be a mapping: {grid: {PATH: [values]}, ranges: "
            "{PATH: [lo, hi]}, random: N, seed: S}", ())
        raise DiagramError(problems)
    for key in data:
        if key not in SWEEP_KEYS:
            bad(f"unknown key '{key}' in the sweep section", (key,),
                did_you_mean(key, SWEEP_KEYS) or f"allowed keys: {', '.join(SWEEP_KEYS)}")
    grid = data.get("grid", {}) or {}
    if not isinstance(grid, dict):
        bad("sweep.grid must map override paths to lists of values", ("grid",))
        grid = {}
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            bad(f"sweep.grid.{key} must be a non-empty list of values", ("grid", key))
    ranges = data.get("ranges", {}) or {}
    if not isinstance(ranges, dict):
        bad("sweep.ranges must map override paths to [lo, hi]", ("ranges",))
        ranges = {}
    for key, bounds in ranges.items():
        ok = isinstance(bounds, list) and len(bounds) == 2 and all(
            isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)
        if not ok:
            bad(f"sweep.ranges.{key} must be [lo, hi] (two numbers)", ("ranges", key))
            continue
        try:
            check_range(key, bounds, "sweep")
        except DiagramError as exc:
            bad(exc.problems[0].message, ("ranges", key))
    for key, minimum in (("random", 1), ("seed", 0)):
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < minimum):
            bad(f"sweep.{key} must be an integer >= {minimum}, got {value!r}", (key,))
    if problems:
        raise DiagramError(problems)
    return {"grid": {k: list(v) for k, v in grid.items()},
            "ranges": {k: tuple(v) for k, v in ranges.items()},
            "random": data.get("random"), "seed": data.get("seed")}


# ============================================================================ points

@dataclass
class Blob:
    """The content of one file shipped to the workers, named by its sha256."""

    sha: str
    name: str
    data: bytes


def _with_point(p: Problem, point: Point) -> Problem:
    """``p`` saying which point showed it (the first one, when several do)."""
    shown = ", ".join(f"{k}={v!r}" for k, v in point.values.items())
    return Problem(f"{p.message} [sweep point {point.index}: {shown}]", p.location, p.path,
                   p.suggestion)


def _file_parameters(diagram) -> list[tuple[tuple, Path]]:
    """(YAML path, absolute file) of every native block parameter of kind ``path``."""
    out = []
    for spec in diagram.blocks:
        if spec.fmu is not None or not spec.type:
            continue
        try:
            cls = block_type(spec.type)
        except CosimError:   # an unknown type: reported by the plan
            continue
        for p in cls.parameters:
            value = spec.parameters.get(p.name)
            if p.kind == "path" and isinstance(value, str):
                where = spec.path + ("parameters", p.name)
                out.append((where, relative_to_source(diagram.doc, where, value)))
    return out


class _Checker:
    """Checks points as ``cosim validate`` would, with one plan renewed from point to
    point while the structure stays (see :meth:`cosim.engine.plan.Plan.renew`): a
    sweep of 200 points loads its FMUs once, not 200 times."""

    def __init__(self):
        self.plan = None

    def check(self, simulation: Simulation) -> None:
        """Raise what ``simulation.validate()`` raises."""
        if self.plan is not None:
            if self.plan.renew(simulation):
                build_spec(self.plan)
                return
            self.close()
        self.plan = simulation.plan()
        build_spec(self.plan)

    def close(self) -> None:
        if self.plan is not None:
            self.plan.close()
            self.plan = None


def build_tasks(experiment: Experiment, points: list[Point], overrides: Mapping[str, Any],
                timeout_s: float | None, keep_series: bool, validate: str = "all",
                reuse: bool = True) -> tuple[list[Task], dict[str, Blob]]:
    """Build, check and package every point.

    Parameters
    ----------
    experiment : Experiment
    points : list of Point
    overrides : mapping
        Fixed overrides applied to every point (the point's values win).
    timeout_s : float or None
        Wall-clock limit of each run, enforced on the worker.
    keep_series : bool
        Return each run's time series.
    validate : {"all", "first"}
        Plan (load the FMUs, check ports, units, events) every point, or only
        the first; the YAML-level checks run for every point in any case.
    reuse : bool
        Let each worker run a point on the plan of its previous point when their
        structure is the same (:attr:`cosim.sweep.worker.Task.reuse`).

    Returns
    -------
    tasks : list of Task
        One per point, in point order.
    blobs : dict
        sha256 -> :class:`Blob`, each file once however many points use it.

    Raises
    ------
    DiagramError
        With every problem of every point, each naming its point.
    """
    if validate not in ("all", "first"):
        raise ValueError(f"validate must be 'all' or 'first', got {validate!r}")
    blobs: dict[str, Blob] = {}
    by_path: dict[Path, str] = {}
    problems: list[Problem] = []
    seen: set[str] = set()
    tasks: list[Task] = []

    def blob_of(path: Path, resolve=None) -> str:
        """The sha256 of the file ``path`` names (``resolve(path)``: an FMU built from
        its sources), read and hashed once for all points."""
        if path not in by_path:
            built = resolve(path) if resolve is not None else path
            data = built.read_bytes()
            sha = hashlib.sha256(data).hexdigest()
            blobs.setdefault(sha, Blob(sha, built.name, data))
            by_path[path] = sha
        return by_path[path]

    checker = _Checker()
    try:
        for point in points:
            point_overrides = {**dict(overrides), **point.values}
            try:
                diagram = load_doc(copy.deepcopy(experiment.doc), experiment.path,
                                   point_overrides)
                if validate == "all" or point.index == points[0].index:
                    checker.check(Simulation.of(diagram))
                files = []
                for spec in diagram.blocks:
                    if spec.fmu is not None:
                        sha = blob_of(spec.fmu, resolve_fmu)
                        files.append((spec.path + ("fmu",), sha, blobs[sha].name))
                for where, path in _file_parameters(diagram):
                    if path.is_file():
                        sha = blob_of(path)
                        files.append((where, sha, blobs[sha].name))
            except Exception as exc:  # noqa: BLE001 - also an FMU unbuildable, a file unreadable
                found = exc.problems if isinstance(exc, DiagramError) else [
                    Problem(f"{type(exc).__name__}: {exc}", Location(str(experiment.path)))]
                for p in found:   # a problem of the experiment itself is shown once
                    if str(p) not in seen:
                        seen.add(str(p))
                        problems.append(_with_point(p, point))
                continue
            doc = diagram.doc
            for where, _sha, _name in files:   # the worker writes the real file name in
                _set(doc.data, where, f"<sweep file {_sha[:12]}>")
            tasks.append(Task(point.index, doc, str(experiment.path), point_overrides, files,
                              timeout_s, keep_series, reuse=reuse))
    finally:
        checker.close()
    if problems:
        raise DiagramError(problems)
    return tasks, blobs


def _set(data: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value
