"""Command-line overrides: ``--set blocks.human.parameters.stiffness=300``.

An override names a path in the diagram and a value written as YAML. The path
must name something that exists, or a parameter of an existing block, or an
optional key that the schema allows (``time.start``); anything else is an error
with a did-you-mean.
"""

from __future__ import annotations

import re
from typing import Any, Mapping

from ruamel.yaml.error import YAMLError

from cosim.diagram.located import LocatedDoc, load_value
from cosim.diagram.schema import allowed_keys
from cosim.errors import DiagramError, Location, Problem, choices, did_you_mean

_INDEX = re.compile(r"^(.*?)\[(\d+)\]$")


def parse_path(text: str) -> tuple:
    """Split ``blocks.plant.parameters.k`` into a YAML path.

    Everything after ``parameters.`` is one parameter name (FMU parameters may
    contain dots); ``connections.0.gain`` and ``connections[0].gain`` both index
    a list.
    """
    parts = text.split(".")
    path: list = []
    i = 0
    while i < len(parts):
        part = parts[i]
        m = _INDEX.match(part)
        if m:
            if m.group(1):
                path.append(m.group(1))
            path.append(int(m.group(2)))
        elif part.isdigit():
            path.append(int(part))
        else:
            path.append(part)
        if part == "parameters" and i + 1 < len(parts):
            path.append(".".join(parts[i + 1:]))
            break
        i += 1
    return tuple(path)


def parse_value(text: str) -> Any:
    """Read the value of an override as YAML (``300``, ``[1, 2]``, ``true``, ``abc``)."""
    try:
        value = load_value(text, "--set")
    except YAMLError:
        return text
    return text if value is None and text.strip() not in ("null", "~") else value


def split_override(item: str) -> tuple[str, Any]:
    """``"a.b=3"`` -> ``("a.b", 3)``."""
    if "=" not in item:
        raise DiagramError(Problem(f"override {item!r} has no '='", Location("--set"),
                                   suggestion="write it as PATH=VALUE, e.g. "
                                              "blocks.human.parameters.stiffness=300"))
    key, _, value = item.partition("=")
    try:
        return key.strip(), parse_value(value.strip())
    except DiagramError as exc:     # the value expands past the budget: name the override
        first = exc.problems[0]
        what = first.message.removeprefix("the document ")
        raise DiagramError(Problem(f"the value of {key.strip()} {what}", Location("--set"),
                                   suggestion=first.suggestion)) from None


def apply_overrides(doc: LocatedDoc, overrides: Mapping[str, Any]) -> None:
    """Apply overrides to ``doc`` in place, recording ``--set`` as their location.

    Raises
    ------
    DiagramError
        Listing every override that names nothing in the diagram.
    """
    problems = []
    for key, value in overrides.items():
        path = parse_path(key)
        location = Location(f"--set {key}={value}")
        problem = _assign(doc, path, value, location)
        if problem:
            problems.append(problem)
        else:
            doc.locations[path] = location
            for p in [p for p in doc.locations if len(p) > len(path) and p[:len(path)] == path]:
                doc.locations[p] = location
    if problems:
        raise DiagramError(problems)


def _assign(doc: LocatedDoc, path: tuple, value: Any, location: Location) -> Problem | None:
    if not path:
        return Problem("an override needs a path", location)
    node = doc.data
    for depth, key in enumerate(path[:-1]):
        where = path[:depth]
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node):
            node = node[key]
        elif isinstance(node, dict) and key == "parameters" and where[:1] == ("blocks",) \
                and len(where) == 2:
            node = node.setdefault("parameters", {})
        else:
            return _names_nothing(node, path, depth, location)
    last = path[-1]
    parent_path = path[:-1]
    if isinstance(node, list):
        if isinstance(last, int) and 0 <= last < len(node):
            node[last] = value
            return None
        return _names_nothing(node, path, len(path) - 1, location)
    if not isinstance(node, dict):
        return _names_nothing(node, path, len(path) - 1, location)
    is_parameter = len(parent_path) == 3 and parent_path[0] == "blocks" \
        and parent_path[2] == "parameters"
    if last in node or is_parameter or last in allowed_keys(parent_path):
        node[last] = value
        return None
    return _names_nothing(node, path, len(path) - 1, location)


def _names_nothing(node: Any, path: tuple, depth: int, location: Location) -> Problem:
    key = path[depth]
    shown = ".".join(str(p) for p in path)
    if isinstance(node, dict):
        candidates = list(node) + allowed_keys(path[:depth])
        hint = did_you_mean(str(key), candidates) or f"existing keys: {choices(set(candidates))}"
    elif isinstance(node, list):
        hint = f"the list has {len(node)} items (indices 0..{len(node) - 1})"
    else:
        hint = f"{'.'.join(map(str, path[:depth]))} is a value, not a mapping"
    return Problem(f"override {shown} names nothing in the diagram: no '{key}'", location,
                   path, hint)
