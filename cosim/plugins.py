"""Applications that extend the generic library, found through Python entry points.

The generic library (blocks, engine, audit, report, sweep) never names an
application. An application, a package such as ``cosim.teleop``, adds what it
brings (block types, report sections and figures, sweep headline figures)
into the :class:`Registry` of each extension point, from one function it
declares as an entry point of the group :data:`GROUP`::

    [project.entry-points."cosim.plugins"]
    teleop = "cosim.teleop.plugin:register"

Plugins are loaded once, lazily: the first time any registry is asked for a
key it does not hold, or is listed. A plugin that fails to load (its package
was deleted, it raises) is recorded with its error, never raised: the rest of
the library works without it, and the errors that say "unknown" name it
(:meth:`Plugins.failure_note`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Iterator, MutableMapping
from importlib.metadata import EntryPoint, entry_points
from typing import TypeVar

#: The entry-point group every application declares its registering function in.
GROUP = "cosim.plugins"

V = TypeVar("V")


def _declared(group: str) -> Iterable[EntryPoint]:
    return entry_points(group=group)


class Plugins:
    """The plugins of one entry-point group, each loaded once, on first need.

    Parameters
    ----------
    group : str
        The entry-point group.
    declared : callable, optional
        ``declared(group)`` -> the entry points to load (default: those of the
        installed distributions); each names a function of no argument that
        registers the plugin's extensions.
    """

    def __init__(self, group: str = GROUP,
                 declared: Callable[[str], Iterable[EntryPoint]] = _declared):
        self.group = group
        self._declared = declared
        self._lock = threading.RLock()
        self._started = False
        self._done = False
        self._loaded: list[str] = []
        self._failed: dict[str, str] = {}

    def load(self) -> None:
        """Load every declared plugin unless done already; failures are recorded.

        Thread-safe: a thread asking while another loads waits for it; the
        loading thread asking again (a plugin looking something up while it
        registers) returns at once.
        """
        if self._done:
            return
        with self._lock:
            if self._started:
                return
            self._started = True
            try:
                for point in self._declared(self.group):
                    try:
                        point.load()()
                    except Exception as error:  # noqa: BLE001 - a broken plugin is reported
                        self._failed[f"{point.name} ({point.value})"] = \
                            f"{type(error).__name__}: {error}"
                    else:
                        self._loaded.append(point.name)
            finally:
                self._done = True

    @property
    def loaded(self) -> list[str]:
        """Names of the plugins that registered without error."""
        self.load()
        return list(self._loaded)

    @property
    def failed(self) -> dict[str, str]:
        """``"name (module:function)"`` -> the error of each plugin that failed to load."""
        self.load()
        return dict(self._failed)

    def failure_note(self) -> str | None:
        """One line naming every plugin that failed to load and why; None if none did."""
        failed = self.failed
        if not failed:
            return None
        return "; ".join(f"plugin {name} failed to load: {error}"
                         for name, error in failed.items())


#: The plugins of the installed distributions (group :data:`GROUP`).
PLUGINS = Plugins()


class Registry(MutableMapping[str, V]):
    """Named extensions of one kind (block types, report sections, ...), filled by plugins.

    A mapping: looking up a key it does not hold, iterating or taking its
    length first loads the plugins (once). :meth:`register` adds an entry and
    refuses a second, different value under the same key.

    Parameters
    ----------
    what : str
        What an entry is, for messages ("block type").
    plugins : Plugins, optional
        Where the entries come from (default :data:`PLUGINS`).
    """

    def __init__(self, what: str, plugins: Plugins = PLUGINS):
        self.what = what
        self.plugins = plugins
        self._entries: dict[str, V] = {}

    def register(self, key: str, value: V) -> V:
        """Add ``value`` under ``key``; registering the same value again is harmless.

        Raises
        ------
        ValueError
            If another value is registered under ``key``.
        """
        known = self._entries.get(key)
        if known is not None and known is not value:
            raise ValueError(f"{self.what} '{key}' is registered twice")
        self._entries[key] = value
        return value

    def __getitem__(self, key: str) -> V:
        if key not in self._entries:
            self.plugins.load()
        return self._entries[key]

    def __setitem__(self, key: str, value: V) -> None:
        self._entries[key] = value

    def __delitem__(self, key: str) -> None:
        del self._entries[key]

    def __iter__(self) -> Iterator[str]:
        self.plugins.load()
        return iter(list(self._entries))

    def __len__(self) -> int:
        self.plugins.load()
        return len(self._entries)

    def __repr__(self) -> str:
        return f"<Registry of {self.what}: {', '.join(self._entries) or '(empty)'}>"
