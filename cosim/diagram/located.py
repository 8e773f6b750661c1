"""YAML documents that remember where every value came from.

A :class:`LocatedDoc` is plain Python data (dicts, lists, scalars) plus a map
from YAML path to :class:`~cosim.errors.Location`. Merging two documents (an
``include:`` or a ``use:``) and applying command-line overrides keep the
location of whichever source supplied each value, so an error can always name
the file and line the user has to edit.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from cosim.errors import DiagramError, Location, Problem
from cosim.files import read_bounded

Path_ = tuple  # a YAML path: tuple of str keys and int indices


@dataclass
class LocatedDoc:
    """Plain data with the location of every node.

    Attributes
    ----------
    data : Any
        The document as dicts, lists and scalars.
    locations : dict
        YAML path (tuple) -> Location of the key or item at that path.
    file : str
        The file the document was read from.
    """

    data: Any
    locations: dict = field(default_factory=dict)
    file: str = "<string>"

    def __deepcopy__(self, memo: dict) -> LocatedDoc:
        # Paths are tuples and locations are frozen: only the data needs copying.
        return LocatedDoc(copy.deepcopy(self.data, memo), dict(self.locations), self.file)

    def where(self, path: Path_) -> Location:
        """Location of ``path``, or of its nearest located ancestor."""
        path = tuple(path)
        while path:
            if path in self.locations:
                return self.locations[path]
            path = path[:-1]
        return self.locations.get((), Location(self.file))


#: The most values (mappings, lists, scalars) a document may expand to. YAML aliases
#: repeat a node each time they are used, so nine nested aliases of nine items each
#: expand a short file to 387 million values: an alias bomb stops here.
MAX_VALUES = 1_000_000


#: The most characters the strings of a document may expand to: an alias of a long
#: string repeats it too (a 10 MB string aliased 1000 times is 10 GB).
MAX_TEXT = 64 * 2**20

#: The most values a document may hold as written (before aliases expand): checked
#: before the round-trip parse, which keeps a line and column for every value and
#: needs minutes and gigabytes for millions of them (a 2e6-element vector in a 10 MB
#: file: 400 s and 3.4 GB before MAX_VALUES refused it). A diagram is tens to
#: thousands of values; data belongs in a file a block reads.
MAX_WRITTEN = 200_000
#: Characters that precede every value of a YAML text: with fewer of them than
#: MAX_WRITTEN, a text cannot hold more values, and is not scanned.
_SEPARATORS = ",\n:-[{?"


def _check_written_size(text: str, file: str) -> None:
    """Refuse a text that holds more than :data:`MAX_WRITTEN` values, cheaply: a count
    of separators first, then, only for a text that might, libyaml's event scanner
    (PyYAML's C parser), stopped at the value past the limit.

    Raises
    ------
    DiagramError
        At the line of that value.
    """
    if sum(text.count(c) for c in _SEPARATORS) < MAX_WRITTEN:
        return
    import yaml
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    counted = (yaml.ScalarEvent, yaml.AliasEvent, yaml.SequenceStartEvent,
               yaml.MappingStartEvent)
    n = 0
    try:
        for event in yaml.parse(text, Loader=loader):
            if isinstance(event, counted):
                n += 1
                if n > MAX_WRITTEN:
                    mark = event.start_mark
                    raise DiagramError(Problem(
                        f"the document holds more than {MAX_WRITTEN:,} values as written "
                        f"(value {MAX_WRITTEN + 1:,} is at line {mark.line + 1})",
                        Location(file, mark.line + 1, mark.column + 1),
                        suggestion="keep large data (a long vector, a table) in a data file "
                        "a block reads (RecordedForce's file:, a CSV)"))
    except yaml.YAMLError:
        return                          # malformed: the round-trip parse says where


class _Budget:
    """Counts the values and string characters converted so far; refuses the value past
    :data:`MAX_VALUES` or the string past :data:`MAX_TEXT`."""

    def __init__(self, file: str):
        self.file, self.left, self.text_left = file, MAX_VALUES, MAX_TEXT

    def take(self, path: Path_, locations: dict, text: int = 0) -> None:
        self.left -= 1
        self.text_left -= text
        if self.left < 0 or self.text_left < 0:
            # the top-level key that expands: an alias's own line is its anchor's
            top = path[:1]
            where = locations.get(top) or Location(self.file)
            what = (f"more than {MAX_VALUES:,} values" if self.left < 0 else
                    f"more than {MAX_TEXT // 2**20} MiB of text")
            raise DiagramError(Problem(
                f"the document expands to {what} (YAML aliases repeat the node they name "
                "each time they are used)", where, top,
                "use fewer or less deeply nested aliases (*name), or split the data into "
                "files"))


def _plain(node: Any, path: Path_, file: str, locations: dict, budget: _Budget) -> Any:
    """Convert ruamel's round-trip nodes to plain data, recording locations."""
    budget.take(path, locations, len(node) if isinstance(node, str) else 0)
    if isinstance(node, CommentedMap):
        out = {}
        for key, value in node.items():
            key_path = path + (str(key),)
            try:
                line, col = node.lc.key(key)
                locations[key_path] = Location(file, line + 1, col + 1)
            except (KeyError, TypeError):
                locations[key_path] = locations.get(path, Location(file))
            out[str(key)] = _plain(value, key_path, file, locations, budget)
        return out
    if isinstance(node, CommentedSeq):
        out = []
        for index, value in enumerate(node):
            item_path = path + (index,)
            try:
                line, col = node.lc.item(index)
                locations[item_path] = Location(file, line + 1, col + 1)
            except (KeyError, TypeError, IndexError):
                locations[item_path] = locations.get(path, Location(file))
            out.append(_plain(value, item_path, file, locations, budget))
        return out
    if isinstance(node, str):
        return str(node)
    if isinstance(node, bool):
        return bool(node)
    if isinstance(node, int):
        return int(node)
    if isinstance(node, float):
        return float(node)
    return node


def load_value(text: str, file: str) -> Any:
    """One YAML value (an override's ``VALUE``) as plain data, within a document's budget.

    Raises
    ------
    ruamel.yaml.error.YAMLError
        If the text is not valid YAML.
    DiagramError
        If its aliases expand past :data:`MAX_VALUES` values or :data:`MAX_TEXT`.
    """
    node = YAML(typ="rt").load(text)
    return _plain(node, (), file, {(): Location(file)}, _Budget(file))


#: Parsed documents kept per (text, file): a sweep or a test reads the same parts
#: hundreds of times, and ruamel's round-trip parser costs about 10 ms per part file.
_PARSED: dict[tuple[str, str], LocatedDoc] = {}

#: Documents kept in :data:`_PARSED` at most (the oldest is dropped).
PARSED_KEPT = 256


def parse_yaml(text: str, file: str = "<string>") -> LocatedDoc:
    """Parse YAML text into a :class:`LocatedDoc`.

    The same text of the same file is parsed once per process; each call gets
    its own copy, free to be edited.

    Raises
    ------
    DiagramError
        If the text is not valid YAML; names the line and column.
    """
    key = (text, file)
    parsed = _PARSED.get(key)
    if parsed is None:
        parsed = _parse(text, file)
        if len(_PARSED) >= PARSED_KEPT:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[key] = parsed
    return copy.deepcopy(parsed)


def _parse(text: str, file: str) -> LocatedDoc:
    _check_written_size(text, file)
    yaml = YAML(typ="rt")
    yaml.allow_duplicate_keys = False
    try:
        node = yaml.load(text)
    except RecursionError:
        raise DiagramError(Problem("the document nests lists or mappings deeper than "
                                   "Python's recursion limit lets cosim read", Location(file),
                                   suggestion="flatten the data, or keep it in a data file")
                           ) from None
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        loc = Location(file, mark.line + 1, mark.column + 1) if mark else Location(file)
        what = exc.problem or exc.context or "invalid YAML"
        opened = exc.context_mark
        if exc.context and opened is not None and opened is not mark and (
                opened.line, opened.column) != (mark.line, mark.column):
            what += f" ({exc.context} at line {opened.line + 1}, column {opened.column + 1})"
        hint = "check indentation, colons after keys and matching quotes/brackets"
        if "got '['" in what and "flow mapping" in what:
            hint = ('inside { } a reference with brackets must be quoted: to: "arm.q[0]"')
        raise DiagramError(Problem(f"malformed YAML: {what}", loc, suggestion=hint)) from None
    except YAMLError as exc:  # pragma: no cover - ruamel raises marked errors for syntax
        raise DiagramError(Problem(f"malformed YAML: {exc}", Location(file))) from None
    locations = {(): Location(file, 1, 1)}
    try:
        data = _plain(node, (), file, locations, _Budget(file))
    except RecursionError:
        raise DiagramError(Problem("the document nests lists or mappings deeper than "
                                   "Python's recursion limit lets cosim read", Location(file),
                                   suggestion="flatten the data, or keep it in a data file")
                           ) from None
    return LocatedDoc(data if data is not None else {}, locations, file)


def read_yaml(path: str | Path) -> LocatedDoc:
    """Read and parse a YAML file.

    Raises
    ------
    DiagramError
        If the file does not exist or is not valid YAML.
    """
    path = Path(path)
    try:
        text = read_bounded(path).decode("utf-8")
    except FileNotFoundError:
        raise DiagramError(Problem(f"file not found: {path}", Location(str(path)))) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DiagramError(Problem(f"cannot read {path}: {exc}", Location(str(path)))) from None
    return parse_yaml(text, str(path))


def relative_to_source(doc: LocatedDoc, path: Path_, text: str) -> Path:
    """Resolve a file path written at ``path`` relative to the file that wrote it.

    Values from overrides or strings resolve against the working directory.
    """
    p = Path(text).expanduser()
    if p.is_absolute():
        return p
    file = doc.where(path).file
    base = Path(file).parent if file and not file.startswith(("<", "--set")) else Path.cwd()
    return (base / p).resolve()


def subdoc(doc: LocatedDoc, path: Path_) -> LocatedDoc:
    """The part of ``doc`` at ``path`` as a document of its own (locations re-rooted)."""
    value = doc.data
    for key in path:
        value = value[key]
    n = len(path)
    locations = {p[n:]: loc for p, loc in doc.locations.items() if p[:n] == tuple(path)}
    locations.setdefault((), doc.where(path))
    return LocatedDoc(copy.deepcopy(value), locations, doc.file)


def merge(base: LocatedDoc, top: LocatedDoc, append: tuple = ()) -> LocatedDoc:
    """Deep-merge ``top`` over ``base``: mappings merge, anything else is replaced.

    Parameters
    ----------
    base : LocatedDoc
        The included (lower priority) document.
    top : LocatedDoc
        The including document; its values win.
    append : tuple of paths
        Lists at these paths are concatenated (base items first) instead of
        replaced: a diagram's connections add to those of the file it includes.

    Returns
    -------
    LocatedDoc
        A new document carrying, for every value, the location of its source;
        neither input is modified.
    """
    locations = dict(base.locations)

    def take(value: Any, path: Path_) -> Any:
        for p in [p for p in locations if len(p) > len(path) and p[:len(path)] == path]:
            del locations[p]
        for p, loc in top.locations.items():
            if p[:len(path)] == path:
                locations[p] = loc
        return copy.deepcopy(value)

    def extend(b: list, t: list, path: Path_) -> list:
        offset = len(b)
        for p, loc in top.locations.items():
            if len(p) > len(path) and p[:len(path)] == path and isinstance(p[len(path)], int):
                locations[path + (p[len(path)] + offset,) + p[len(path) + 1:]] = loc
        return b + copy.deepcopy(t)

    def walk(b: Any, t: Any, path: Path_) -> Any:
        if path in append and isinstance(b, list) and isinstance(t, list):
            return extend(b, t, path)
        if isinstance(b, dict) and isinstance(t, dict):
            out = dict(b)
            for key, value in t.items():
                sub = path + (key,)
                out[key] = walk(b[key], value, sub) if key in b else take(value, sub)
                locations[sub] = top.where(sub)
            return out
        return take(t, path)

    data = walk(copy.deepcopy(base.data), top.data, ())
    return LocatedDoc(data, locations, top.file)


def splice(doc: LocatedDoc, path: Path_, part: LocatedDoc) -> None:
    """Replace the value at ``path`` in ``doc`` by ``part`` (in place), with its locations."""
    path = tuple(path)
    parent = doc.data
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = part.data
    for p in [p for p in doc.locations if len(p) > len(path) and p[:len(path)] == path]:
        del doc.locations[p]
    for p, loc in part.locations.items():
        if p:
            doc.locations[path + p] = loc
