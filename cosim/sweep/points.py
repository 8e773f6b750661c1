"""The points of a parameter sweep: a full factorial grid, or N random draws.

An *axis* is an override path (anything ``--set`` accepts: ``time.stop``,
``events.0.value``, ``blocks.controller.parameters.eta``) with either a list
of values (``--grid PATH=v1,v2,...``, each value read as YAML) or, in random
mode only, an interval (``--range PATH=lo:hi``).

* Grid mode: every combination of the listed values, the last axis varying
  fastest (``itertools.product`` order); point ``i`` is the ``i``-th
  combination.
* Random mode (``random=N``): N points, each drawing every grid axis uniformly
  from its listed values and every range axis uniformly from [lo, hi], from
  ``numpy.random.default_rng(seed)`` point after point, so the first N points
  of a larger draw with the same seed are the same N points.

Every point carries a *run seed* derived from (sweep seed, point index) with
``numpy.random.SeedSequence``: deterministic, independent between points, and
recorded as the ``seed`` column. It is not applied to any block by itself;
sweep a block's ``seed`` parameter explicitly if a run should use it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from cosim.diagram.overrides import parse_value
from cosim.errors import DiagramError, Location, Problem


@dataclass(frozen=True)
class Point:
    """One point of a sweep.

    Attributes
    ----------
    index : int
        0-based position in the sweep (the row of the results).
    values : dict
        Override path -> value, one entry per axis, in axis order.
    seed : int
        The run seed of this point (see :func:`run_seed`).
    """

    index: int
    values: dict
    seed: int


def run_seed(seed: int, index: int) -> int:
    """The run seed of point ``index`` of a sweep with seed ``seed`` (a uint32)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def _bad(text: str, where: str, hint: str | None = None) -> DiagramError:
    return DiagramError(Problem(text, Location(where), (), hint))


def parse_grid_item(item: str) -> tuple[str, list]:
    """``"blocks.c.parameters.eta=0.6,1.0,1.5"`` -> ``("blocks.c.parameters.eta", [0.6, 1.0, 1.5])``.

    The values are read as one YAML flow sequence, so each one is a YAML scalar
    (``0.5``, ``true``, ``abc``) or a flow collection (``[1, 2],[3, 4]`` gives
    two lists).
    """
    where = f"--grid {item}"
    if "=" not in item:
        raise _bad(f"grid axis {item!r} has no '='", where,
                   "write it as PATH=V1,V2,..., e.g. blocks.controller.parameters.eta=0.6,1.0")
    path, _, text = item.partition("=")
    path, text = path.strip(), text.strip()
    if not path or not text:
        raise _bad(f"grid axis {item!r} needs a path and at least one value", where)
    try:
        values = YAML(typ="safe").load(f"[{text}]")
    except YAMLError:
        values = [parse_value(v.strip()) for v in text.split(",")]
    if not isinstance(values, list) or not values:
        raise _bad(f"grid axis {item!r} has no values", where)
    return path, values


def parse_range_item(item: str) -> tuple[str, tuple[float, float]]:
    """``"blocks.c.parameters.eta=0.5:2"`` -> ``("blocks.c.parameters.eta", (0.5, 2.0))``."""
    where = f"--range {item}"
    path, sep, text = item.partition("=")
    lo, colon, hi = text.partition(":")
    try:
        if not sep or not colon:
            raise ValueError
        bounds = (float(lo), float(hi))
    except ValueError:
        raise _bad(f"range axis {item!r} is not PATH=LO:HI", where,
                   "e.g. blocks.controller.parameters.eta=0.5:2.0") from None
    check_range(path.strip(), bounds, where)
    return path.strip(), bounds


def check_range(path: str, bounds: Sequence, where: str) -> tuple[float, float]:
    """(lo, hi) as floats, finite and lo <= hi; raises a located DiagramError."""
    if len(bounds) != 2:
        raise _bad(f"range of {path} must be [lo, hi], got {list(bounds)}", where)
    lo, hi = (float(b) for b in bounds)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise _bad(f"range of {path} must be finite with lo <= hi, got [{lo}, {hi}]", where)
    return lo, hi


def parse_grid(items: Sequence[str] | None) -> dict[str, list]:
    """Several ``--grid`` items -> ``{path: [values]}`` (a path given twice is an error)."""
    out: dict[str, list] = {}
    for item in items or []:
        path, values = parse_grid_item(item)
        if path in out:
            raise _bad(f"grid axis {path} is given twice", f"--grid {item}")
        out[path] = values
    return out


def parse_ranges(items: Sequence[str] | None) -> dict[str, tuple[float, float]]:
    """Several ``--range`` items -> ``{path: (lo, hi)}``."""
    out: dict[str, tuple[float, float]] = {}
    for item in items or []:
        path, bounds = parse_range_item(item)
        if path in out:
            raise _bad(f"range axis {path} is given twice", f"--range {item}")
        out[path] = bounds
    return out


def make_points(grid: Mapping[str, Sequence[Any]], ranges: Mapping[str, Sequence] | None = None,
                random: int | None = None, seed: int = 0) -> list[Point]:
    """The points of a sweep.

    Parameters
    ----------
    grid : mapping
        Override path -> list of values.
    ranges : mapping, optional
        Override path -> (lo, hi); random mode only.
    random : int, optional
        Draw this many points instead of the full factorial grid.
    seed : int
        Sweep seed (>= 0): the random draws and every point's run seed.

    Returns
    -------
    list of Point

    Raises
    ------
    DiagramError
        For an empty sweep, an axis without values, a range outside random
        mode, an axis given both as grid and range, or a bad seed.
    """
    ranges = dict(ranges or {})
    grid = {str(k): list(v) for k, v in (grid or {}).items()}
    where = "sweep"
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise _bad(f"sweep seed must be an integer >= 0, got {seed!r}", where)
    if not grid and not ranges:
        raise _bad("the sweep has no axis", where,
                   "give --grid PATH=V1,V2,... (or --range PATH=LO:HI with --random N)")
    for path, values in grid.items():
        if not values:
            raise _bad(f"grid axis {path} has no values", where)
    both = sorted(set(grid) & set(ranges))
    if both:
        raise _bad(f"axis {both[0]} is given both as a grid and as a range", where)
    bounds = {path: check_range(path, b, where) for path, b in ranges.items()}
    if random is None:
        if bounds:
            raise _bad(f"range axis {next(iter(bounds))} needs random mode", where,
                       "add --random N (or random: N in the sweep section), or list values "
                       "with --grid")
        combos = itertools.product(*grid.values())
        return [Point(i, dict(zip(grid, combo)), run_seed(seed, i))
                for i, combo in enumerate(combos)]
    if isinstance(random, bool) or not isinstance(random, (int, np.integer)) or random < 1:
        raise _bad(f"random must be a positive number of points, got {random!r}", where)
    rng = np.random.default_rng(int(seed))
    points = []
    for i in range(int(random)):
        values: dict = {}
        for path, listed in grid.items():
            values[path] = listed[int(rng.integers(len(listed)))]
        for path, (lo, hi) in bounds.items():
            values[path] = float(rng.uniform(lo, hi))
        points.append(Point(i, values, run_seed(seed, i)))
    return points
